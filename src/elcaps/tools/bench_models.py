"""The models ``elcaps bench`` times: one capsule per link (the headline and MuJoCo rows) and the
models users get by default (issue 16), each with the speed-up over coal it should reach."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING, NamedTuple

from ..body import BodyModel
from ..errors import ElcapsError

if TYPE_CHECKING:
    from ..robot.model import Robot

#: coal / elcaps targets of issue 16 (batched distances, batched in_collision) per default model.
DEFAULT_TARGETS = {"capsule fit": (15.0, 50.0), "auto, one shape per link": (15.0, 50.0), "shipped": (30.0, 50.0)}
#: µs per single call that issue 16 asks for (besides being faster than coal), on one capsule per link.
SINGLE_CALL_TARGETS_US = {"panda": {"in_collision": 1.5, "distances": 1.2}}


class BenchModel(NamedTuple):
    """A model and what its rows are held to.

    label : short name shown in the rows (``[label]``) and used in the check keys.
    body : the BodyModel (its pairs are the benchmark's active pairs).
    targets : ``(distances, in_collision)`` coal / elcaps speed-ups to reach, or None.
    """

    label: str
    body: BodyModel
    targets: tuple[float, float] | None = None


def one_capsule_per_link(robot: Robot) -> BodyModel:
    """``fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1)``: circular capsules only."""
    from ..fitting import fit

    return fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1)


def default_models(robot: Robot, pairs: Sequence[tuple[str, str]] | None = None,
                   log: Callable[[str], None] | None = None) -> list[BenchModel]:
    """The models users get by default, with their issue-16 targets.

    ``fit(robot, shapes="capsule")`` (several capsules per link where one would overshoot), the
    auto fit with one shape per link, and the shipped refined model when elcaps ships one for
    ``robot.name`` and it matches the robot's URDF. With ``pairs``, every model checks those pairs.
    """
    from ..fitting import fit
    from ..robot.files import SHIPPED_MODELS, shipped_model_path

    say = log or (lambda _msg: None)
    say(f"fitting {robot.name} (shapes=capsule, the default fit)")
    models = [BenchModel("capsule fit", fit(robot, shapes="capsule"), DEFAULT_TARGETS["capsule fit"])]
    say(f"fitting {robot.name} (shapes=auto, one shape per link)")
    models.append(BenchModel("auto, one shape per link", fit(robot, shapes="auto", max_overshoot=None, max_shapes=1),
                             DEFAULT_TARGETS["auto, one shape per link"]))
    if robot.name in SHIPPED_MODELS:
        try:
            shipped = BodyModel.load(shipped_model_path(robot.name), robot=robot)
        except ElcapsError as exc:  # another URDF under the same name: no shipped row
            say(f"no shipped-model rows: {exc}")
        else:
            models.append(BenchModel("shipped", shipped, DEFAULT_TARGETS["shipped"]))
    if pairs is not None:
        models = [with_pairs(m, pairs) for m in models]
    return models


def with_pairs(model: BenchModel, pairs: Sequence[tuple[str, str]]) -> BenchModel:
    """``model`` checking exactly ``pairs`` (unchanged if it already does)."""
    if sorted(map(tuple, model.body.pairs)) == sorted(map(tuple, pairs)):
        return model
    return model._replace(body=model.body.with_pairs(pairs))
