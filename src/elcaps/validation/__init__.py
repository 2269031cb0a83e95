"""Validation of a body model against coal on the robot's meshes: the front (:mod:`.validate`), the run
cut into slices (:mod:`.engine`), its measures, results and switched-off pairs, and the report (:mod:`.report`)."""
