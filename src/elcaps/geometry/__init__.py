"""Shapes (:mod:`.shapes`, the one kind registry and the packed slots) and the narrow phase (:mod:`.narrowphase`)."""
