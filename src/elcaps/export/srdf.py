"""An SRDF whose ``<disable_collisions>`` switch off every link pair a model does not check."""

from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

from ..body import BodyModel
from ..robot.srdf import srdf_text

if TYPE_CHECKING:
    from ..robot.model import Robot


def inactive_pairs(robot: Robot, body: BodyModel) -> dict[tuple[str, str], str]:
    """Every pair of the robot's collision links that ``body`` does not check, with a reason:
    ``Adjacent`` (joined by a joint), ``NoShape`` (a link without a fitted shape) or ``NotActive``."""
    from ..robot.structure import adjacent_pairs, all_pairs

    active = {frozenset(p) for p in body.pairs}
    adjacent = {frozenset(p) for p in adjacent_pairs(robot)}
    with_shapes = set(body.links)
    out = {}
    for a, b in all_pairs(robot):
        key = frozenset((a, b))
        if key in active:
            continue
        out[(a, b)] = ("Adjacent" if key in adjacent else
                       "NoShape" if a not in with_shapes or b not in with_shapes else "NotActive")
    return out


def export_srdf(robot: Robot, body: BodyModel, path: str | os.PathLike) -> Path:
    """Write the SRDF of :func:`inactive_pairs` atomically; loading it back gives ``body.pairs``."""
    from .._io import atomic_write_text

    return atomic_write_text(path, srdf_text(robot.name, inactive_pairs(robot, body)))
