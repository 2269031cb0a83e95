"""The generated collision matrix (:func:`generate_pairs`, :class:`PairMatrix`) and its comparison
with an SRDF (:func:`compare_with_srdf`)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from .._progress import progress_bar
from ..errors import InvalidValueError
from ..robot.structure import (
    BY_DESIGN_FRACTION,
    Pair,
    adjacent_pairs,
    all_pairs,
    default_configuration,
    direct_adjacent_pairs,
    ordered_pair,
    reference_contacts,
    rigid_pairs,
    srdf_disabled_pairs,
)
from ..scale.shards import DEFAULT_SHARD_SIZE, make_shards
from .sampling import (
    check_body,
    check_sampling_args,
    link_pair,
    mesh_collisions,
    shape_collisions,
    upper_bound,
)
from .sharded import is_sharded, sharded_counts

if TYPE_CHECKING:
    from ..body import BodyModel
    from ..robot.model import Robot

#: Reasons, in the order they are decided (an earlier reason wins).
REASONS = ("User", "Adjacent", "Default", "Rigid", "Always", "Never")
#: elcaps' threshold for ``Always``: a pair colliding in at least 99.9 % of the samples is in contact by
#: design ("nearly every sample"; MoveIt's is 95 %, ``moveit_default``).
ALWAYS_FRACTION = BY_DESIGN_FRACTION

#: Warning carried by every output of the shapes oracle.
SHAPES_WARNING = ("oracle 'shapes': the fitted shapes are larger than the meshes, so they can disable a pair "
                  "whose meshes collide (e.g. as Default); use the meshes oracle for a pair list to rely on")


@dataclass(frozen=True)
class PairMatrix:
    """A generated collision matrix: active pairs and a reason for every disabled one.

    Attributes
    ----------
    robot : str
    active : list[(a, b)]
        Pairs to test, in ``robot.links`` order (``Never`` pairs included unless dropped).
    disabled : dict[(a, b), str]
        Disabled pair -> reason (one of :data:`REASONS`), in ``robot.links`` order.
    reasons : dict[str, int]
        Number of disabled pairs per reason (every reason listed, zeros included).
    never : list[(a, b)]
        Pairs that did not collide in any sample (active unless ``drop_never``).
    collision_rate : dict[(a, b), float]
        Fraction of samples in collision, for every sampled pair (disabled ones included).
    samples, seed : int
    oracle : str
        ``"meshes"`` (default) or ``"shapes"``.
    always_fraction : float
    drop_never : bool
    moveit_default : bool
        MoveIt's rules (``Default`` and adjacency switch a pair off by themselves).
    kept : dict[(a, b), str]
        Active pairs a MoveIt rule would have switched off, with why they were kept.
    warnings : list[str]
        E.g. :data:`SHAPES_WARNING` for the shapes oracle.
    source_srdf : str | None
        The robot's SRDF when the matrix was generated; :meth:`write_srdf` carries its postures over.
    sharding : dict
        Sharded sampling (:mod:`.sharded`): ``shard_size``, ``shards``, ``computed``, ``resumed``; empty if not.
    """

    robot: str
    active: list[Pair]
    disabled: dict[Pair, str]
    reasons: dict[str, int]
    never: list[Pair] = field(default_factory=list)
    collision_rate: dict[Pair, float] = field(default_factory=dict)
    samples: int = 0
    seed: int = 0
    oracle: str = "meshes"
    always_fraction: float = 0.999
    drop_never: bool = False
    moveit_default: bool = False
    kept: dict[Pair, str] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    source_srdf: str | None = None
    sharding: dict[str, Any] = field(default_factory=dict)

    @property
    def n_pairs(self) -> int:
        """Active + disabled."""
        return len(self.active) + len(self.disabled)

    def collisions(self, pair: Pair) -> int:
        """Samples in which ``pair`` collided."""
        return round(self.collision_rate.get(pair, 0.0) * self.samples)

    def confidence(self, pair: Pair) -> dict[str, Any]:
        """The evidence behind a pair's verdict: ``k`` collisions in ``n`` samples, 95 % bounds.

        ``collision_upper95`` bounds the collision rate (≈ 3/n when k = 0); ``free_upper95``
        bounds the rate of configurations where the pair does not collide (≈ 3/n for ``Always``).
        """
        n, k = self.samples, self.collisions(pair)
        return {"samples": n, "collisions": k, "collision_upper95": upper_bound(k, n),
                "free_upper95": upper_bound(n - k, n)}

    def write_srdf(self, path: str, robot_name: str | None = None):
        """Write the disabled pairs as an SRDF (see :func:`elcaps.robot.srdf.write_srdf`), with the
        robot's own SRDF postures (``<group>`` / ``<group_state>``) carried over: they decide which
        pairs touch by design when the written file is loaded in place of the original."""
        from ..robot.srdf import postures_xml, write_srdf

        return write_srdf(path, robot_name or self.robot, self.disabled, postures_xml(self.source_srdf))

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready summary: counts, the active list, the disabled list with reasons and evidence."""
        def evidence(p: Pair) -> dict[str, Any]:
            c = self.confidence(p)
            return {"collisions": c["collisions"], "rate": self.collision_rate.get(p),
                    "collision_upper95": c["collision_upper95"], "free_upper95": c["free_upper95"]}

        return {
            "robot": self.robot,
            "active": len(self.active),
            "disabled": {r: n for r, n in self.reasons.items()},
            "disabled_total": len(self.disabled),
            "never": len(self.never),
            "never_dropped": self.drop_never,
            "never_collision_upper95": upper_bound(0, self.samples),
            "total": self.n_pairs,
            "samples": self.samples,
            "seed": self.seed,
            "oracle": self.oracle,
            "always_fraction": self.always_fraction,
            "moveit_default": self.moveit_default,
            "warnings": list(self.warnings),
            "pairs": [list(p) for p in self.active],
            "disabled_pairs": [[a, b, r] for (a, b), r in self.disabled.items()],
            "disabled_evidence": [{"pair": list(p), "reason": r, **evidence(p)}
                                  for p, r in self.disabled.items() if p in self.collision_rate],
            "kept_active": [{"pair": list(p), "why": why, **evidence(p)} for p, why in self.kept.items()],
            **({"sharding": dict(self.sharding)} if self.sharding else {}),
        }


def _default_q(robot: Robot, default_q: np.ndarray | str | None) -> np.ndarray:
    if default_q is None:
        return default_configuration(robot)
    if isinstance(default_q, str):
        refs = robot.model.referenceConfigurations
        if default_q not in refs:
            names = ", ".join(str(item.key()) for item in refs) or "(none)"
            raise InvalidValueError("default_q", default_q, f"a reference configuration of the SRDF: {names}")
        return robot.reference_configuration(default_q)
    q_arr, single = robot.check_configurations(default_q)
    if not single:
        raise InvalidValueError("default_q shape", np.shape(default_q), f"one configuration ({robot.nq},)")
    return q_arr[0]


def _where(at_default: bool, k: int, n: int) -> str:
    """E.g. "at the default pose and in 6.7 % of samples (267 of 4000)"."""
    sampled = f"in {100.0 * k / n:.1f} % of samples ({k} of {n})" if n else "(no samples drawn)"
    return f"at the default pose and {sampled}" if at_default else sampled


def generate_pairs(
    robot: Robot,
    body: BodyModel | None = None,
    samples: int = 10_000,
    seed: int = 0,
    oracle: str = "meshes",
    always_fraction: float | None = None,
    drop_never: bool = False,
    progress: bool = True,
    user_disabled: Iterable[Sequence[str]] | Mapping[Any, Any] | None = None,
    default_q: np.ndarray | str | None = None,
    moveit_default: bool = False,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    checkpoint: str | None = None,
    resume: bool = False,
    shard_size: int | None = None,
    package_dirs: Sequence[str] | None = None,
) -> PairMatrix:
    """Generate a collision matrix with MoveIt's reasons, switching off only pairs that cannot hide a collision.

    Every candidate pair (all but ``User``) is checked at ``default_q`` and in ``samples`` random
    configurations, drawn in shards of 500 (shard ``i``: ``robot.random_configurations(size,
    seed=shard_seed(seed, i))``, :mod:`elcaps.scale.shards`), the same as a sharded run's; with ``k`` collisions in
    ``n`` samples a pair is switched off only as:

    1. ``User``: the pairs in ``user_disabled``;
    2. ``Adjacent``: a direct parent–child pair (MoveIt's rule; still sampled, its rate is
       reported); a pair adjacent only through links without geometry only when ``k = 0``;
    3. ``Default``: colliding at one of the robot's own reference postures (the SRDF's group
       states, :func:`elcaps.robot.structure.reference_contacts`: the robot is designed to hold
       them, so the meshes overlap there by construction), or at the default configuration *and*
       in at least ``always_fraction`` of the samples (default 99.9 %) — the meshes touch by design;
    4. ``Rigid``: same joint (:func:`rigid_pairs`), not colliding at the default configuration
       and ``k = 0`` (constant relative pose; with ``samples = 0`` the default pose decides);
    5. ``Always``: ``k ≥ always_fraction · n`` (default :data:`ALWAYS_FRACTION`, 99.9 %);
    6. ``Never``: ``k = 0`` — reported in ``never`` and kept active unless ``drop_never``.

    Any other pair stays active; the ones a MoveIt rule would have switched off are listed in
    ``kept`` with why (e.g. "collides at the default pose and in 6.7 % of samples — kept active").
    ``moveit_default=True`` gives MoveIt's rules instead: ``Default`` and every adjacency switch a
    pair off by themselves, rigid pairs are off, and ``always_fraction`` defaults to 0.95.

    Parameters
    ----------
    robot : the robot.
    body : fitted shapes for ``oracle="shapes"`` (``elcaps.fitting.fit(robot)`` if None).
    samples : number of random configurations (0: only the structural and default-pose rules).
    seed : the random configurations' seed; the same seed gives the same matrix.
    oracle : ``"meshes"`` (default: coal on the collision meshes, as MoveIt) or ``"shapes"``
        (the fitted shapes: quicker, but it can disable pairs whose meshes collide; the matrix
        then carries :data:`SHAPES_WARNING`).
    always_fraction : threshold for ``Always`` / ``Default``, in (0, 1] (default 0.999; 0.95 with
        ``moveit_default``).
    drop_never : disable ``Never`` pairs too.
    progress : a tqdm progress bar on stderr.
    user_disabled : pairs to disable with reason ``User``.
    default_q : (nq,) values, the name of an SRDF reference configuration, or None for
        :func:`default_configuration`.
    moveit_default : MoveIt's rules, for a matrix identical to MoveIt's setup assistant's.
    workers, scheduler, checkpoint, resume, shard_size : sample in shards (:mod:`elcaps.scale`, any one
        given): in this process (``shard_size`` alone), on N worker processes, or on the Dask cluster at
        ``scheduler``, checkpointed and resumable; the same matrix whatever runs the shards, and the
        unsharded run's when ``shard_size`` is the default (500).
    package_dirs : ``package://`` folders the workers need to load ``robot`` from its URDF path.

    Returns
    -------
    PairMatrix
    """
    if always_fraction is None:
        always_fraction = 0.95 if moveit_default else ALWAYS_FRACTION
    check_sampling_args(samples, seed, oracle, always_fraction)
    check_body(robot, body)
    q_default = _default_q(robot, default_q)
    samples, seed = int(samples), int(seed)
    user = [ordered_pair(robot, *link_pair(p)) for p in (user_disabled or ())]

    checker_body = body
    if oracle == "shapes" and body is None:
        from ..fitting import fit

        checker_body = fit(robot)

    def run(cands: list[Pair], q: np.ndarray, desc: str, shown: bool = progress) -> np.ndarray:
        if oracle == "meshes":
            return mesh_collisions(robot, cands, q, progress=shown, desc=desc)
        return shape_collisions(robot, checker_body, cands, q, progress=shown, desc=desc)

    pairs = all_pairs(robot)
    reason: dict[Pair, str] = {}
    for p in user:
        reason.setdefault(p, "User")
    cands = [p for p in pairs if p not in reason]
    at_default = dict(zip(cands, run(cands, q_default[None, :], "default configuration")[0], strict=True)) \
        if cands else {}
    count: dict[Pair, int] = {}
    scale = {"workers": workers, "scheduler": scheduler, "checkpoint": checkpoint, "resume": resume,
             "shard_size": shard_size}
    sharding: dict[str, Any] = {}
    if cands and samples > 0 and is_sharded(scale):
        count, sharding = sharded_counts(robot, cands, samples, seed, oracle, checker_body, scale, package_dirs,
                                         progress)
    elif cands and samples > 0:  # the same shards as a sharded run, one after the other
        totals = np.zeros(len(cands), dtype=np.int64)
        with progress_bar(samples, f"{robot.name} pairs ({oracle})", progress) as bar:
            for shard in make_shards(samples, DEFAULT_SHARD_SIZE, seed):
                totals += run(cands, shard.configurations(robot), "", shown=False).sum(axis=0)
                bar.update(shard.size)
        count = {p: int(c) for p, c in zip(cands, totals, strict=True)}
    rate = {p: k / samples for p, k in count.items()}
    decide = _moveit_rules if moveit_default else _safe_rules
    kept = decide(robot, cands, at_default, count, samples, float(always_fraction), reason)

    never = [p for p in cands if p not in reason and samples > 0 and count[p] == 0]
    if drop_never:
        for p in never:
            reason[p] = "Never"
    disabled = {p: reason[p] for p in pairs if p in reason}
    counts_by_reason = {r: 0 for r in REASONS}
    for r in disabled.values():
        counts_by_reason[r] += 1
    return PairMatrix(
        robot=robot.name, active=[p for p in pairs if p not in reason], disabled=disabled,
        reasons=counts_by_reason, never=never, collision_rate=rate, samples=samples, seed=seed,
        oracle=oracle, always_fraction=float(always_fraction), drop_never=bool(drop_never),
        moveit_default=bool(moveit_default), kept={p: kept[p] for p in pairs if p in kept},
        warnings=[SHAPES_WARNING] if oracle == "shapes" else [],
        source_srdf=str(robot.srdf_path) if robot.srdf_path is not None else None, sharding=sharding,
    )


def _moveit_rules(robot: Robot, cands: list[Pair], at_default: Mapping[Pair, bool], count: Mapping[Pair, int],
                  n: int, always_fraction: float, reason: dict[Pair, str]) -> dict[Pair, str]:
    """MoveIt's setup assistant: adjacency, then Default, Rigid, Always; fills ``reason``."""
    adjacent = set(adjacent_pairs(robot))
    rigid = set(rigid_pairs(robot))
    for p in cands:
        if p in adjacent:
            reason[p] = "Adjacent"
        elif at_default[p]:
            reason[p] = "Default"
        elif p in rigid:
            reason[p] = "Rigid"
        elif n > 0 and count[p] >= always_fraction * n:
            reason[p] = "Always"
    return {}


def _safe_rules(robot: Robot, cands: list[Pair], at_default: Mapping[Pair, bool], count: Mapping[Pair, int],
                n: int, always_fraction: float, reason: dict[Pair, str]) -> dict[Pair, str]:
    """The rules of :func:`generate_pairs`; fills ``reason``, returns the kept pairs with why."""
    direct = set(direct_adjacent_pairs(robot))
    through_gap = set(adjacent_pairs(robot)) - direct
    rigid = set(rigid_pairs(robot))
    posture = reference_contacts(robot, [p for p in cands if p not in direct])
    kept: dict[Pair, str] = {}
    for p in cands:
        k = count.get(p, 0)
        always = n > 0 and k >= always_fraction * n
        if p in direct:
            reason[p] = "Adjacent"
        elif p in posture:  # the meshes overlap at a posture the robot holds (SRDF group state): by design
            reason[p] = "Default"
        elif always:
            reason[p] = "Default" if at_default[p] else "Always"
        elif p in through_gap or p in rigid:
            what = "adjacent only through links without geometry" if p in through_gap else "rigid pair"
            if not at_default[p] and k == 0 and (n > 0 or p not in through_gap):
                reason[p] = "Adjacent" if p in through_gap else "Rigid"
            elif n == 0 and p in rigid and p not in through_gap:
                reason[p] = "Default"  # constant relative pose: in contact at the default pose is in contact always
            else:
                kept[p] = f"{what}, collides {_where(at_default[p], k, n)} — kept active"
        elif at_default[p]:
            kept[p] = (f"collides {_where(True, k, n)} — kept active; the default pose is itself in collision")
    return kept


def compare_with_srdf(robot: Robot, matrix: PairMatrix, srdf_path: str | None = None,
                      count_never: bool = False) -> dict[str, Any]:
    """Agreement between a generated matrix and an SRDF's ``<disable_collisions>`` (default: the robot's).

    Parameters
    ----------
    count_never : count the matrix's ``Never`` pairs as disabled (what MoveIt's SRDFs do) even
        when the matrix kept them active.

    Returns
    -------
    dict with ``both``, ``only_ours``, ``only_theirs`` (counts), ``only_ours_by_reason`` (our
    reason -> count), ``only_theirs_by_reason`` (their reason -> count) and the pair lists
    ``only_ours_pairs``, ``only_theirs_pairs``.
    """
    theirs = srdf_disabled_pairs(robot, srdf_path)
    ours = dict(matrix.disabled)
    if count_never:
        for p in matrix.never:
            ours.setdefault(p, "Never")
    both = [p for p in ours if p in theirs]
    only_ours = [p for p in ours if p not in theirs]
    only_theirs = [p for p in theirs if p not in ours]
    by_ours: dict[str, int] = {}
    for p in only_ours:
        by_ours[ours[p]] = by_ours.get(ours[p], 0) + 1
    by_theirs: dict[str, int] = {}
    for p in only_theirs:
        by_theirs[theirs[p] or "(none)"] = by_theirs.get(theirs[p] or "(none)", 0) + 1
    return {
        "both": len(both), "only_ours": len(only_ours), "only_theirs": len(only_theirs),
        "only_ours_by_reason": by_ours, "only_theirs_by_reason": by_theirs,
        "only_ours_pairs": only_ours, "only_theirs_pairs": only_theirs,
    }
