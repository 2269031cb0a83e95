"""Validation of a body model against the robot's meshes (:mod:`.validate`) and its report (:mod:`.report`)."""
