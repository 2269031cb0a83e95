"""``fit(robot)``: a :class:`~elcaps.body.BodyModel` with certified-enclosing shapes for every link."""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

from .._progress import check_count, progress_bar
from ..body import BodyModel, LinkShape
from ..errors import InvalidValueError, UnknownLinkError
from ..geometry.shapes import Shape, shape_from_dict
from ..robot.structure import default_pairs
from .clearance import clearance_planes, reference_configurations
from .cover import Pieces, certify_pieces, check_cover, cover_score, fit_mesh_cover, link_pieces
from .mesh_refine import mesh_sampled_planes, reduce_mesh_planes
from .multi import MAX_SHAPES, certify_union, fit_link_shapes
from .refine import REFERENCE_WEIGHT, merge_raw, reduce_planes, sampled_planes
from .refine import SAMPLES as REFINE_SAMPLES
from .refine import SEED as REFINE_SEED
from .single import KINDS
from .swept import overlapping_separated, sweep_grids, swept_separators

FIT_VERSION = 1
DEFAULT_MAX_OVERSHOOT = 0.05  # metres (Hausdorff distance from a shape to its link hull)
ROUNDING_MARGIN = 1e-9  # metres every fitted shape is grown by against rounding in the model file
MODES = ("auto", *KINDS)
SEPARATE_ROUNDS = 2  # refits adding the separators of pairs whose shapes still touch


def _kinds_for(mode: str) -> tuple[str, ...]:
    return KINDS if mode == "auto" else (mode,)


def _check_mode(value: object, what: str = "shapes") -> str:
    if not isinstance(value, str) or value not in MODES:
        raise InvalidValueError(what, value, "one of " + ", ".join(MODES) + " (or a dict link -> kind)")
    return value


def _check_length(name: str, value: object, allow_none: bool = False) -> float | None:
    if value is None and allow_none:
        return None
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise InvalidValueError(name, value, "a finite number >= 0" + (" or None" if allow_none else "")) from None
    if not math.isfinite(v) or v < 0:
        raise InvalidValueError(name, value, "a finite number >= 0" + (" or None" if allow_none else ""))
    return v


def _body(robot: Any, links: Sequence[str], results: Mapping[str, list[Shape]],
          pairs: list[tuple[str, str]]) -> BodyModel:
    entries = [LinkShape(link, shape) for link in links for shape in results[link]]
    return BodyModel(robot=robot.name, urdf="", shapes=entries, pairs=pairs, fit={})


def link_modes(robot: Any, shapes: str | Mapping[str, str]) -> dict[str, str]:
    """The fitting mode (``auto`` or a kind) of each link of ``robot.links``."""
    if isinstance(shapes, Mapping):
        out = dict.fromkeys(robot.links, "auto")
        for link, mode in shapes.items():
            if link not in out:
                raise UnknownLinkError(link, robot.links)
            out[link] = _check_mode(mode, f"shape kind for {link}")
        return out
    mode = _check_mode(shapes)
    return dict.fromkeys(robot.links, mode)


def _check_pairs(robot: Any, pairs: Sequence[Sequence[str]]) -> list[tuple[str, str]]:
    known = set(robot.links)
    out = []
    for p in pairs:
        if isinstance(p, str) or len(p) != 2:
            raise InvalidValueError("pair", p, "a pair of link names")
        for link in p:
            if link not in known:
                raise UnknownLinkError(link, robot.links)
        out.append((str(p[0]), str(p[1])))
    return out


def urdf_reference(robot: Any) -> str:
    """The robot's URDF path relative to example-robot-data's robots folder (or elcaps' own), else absolute."""
    path = Path(robot.urdf_path).resolve()
    roots = []
    try:
        from ..robot.files import example_robot_data_robots, shipped_robots_dir

        roots = [example_robot_data_robots(), shipped_robots_dir()]
    except Exception:  # the reference is informational only
        pass
    for root in roots:
        try:
            return str(path.relative_to(Path(root).resolve()))
        except ValueError:
            continue
    return str(path)


def _keep_clear_configurations(robot: Any, keep_clear: object) -> dict[str, np.ndarray]:
    if keep_clear is None:
        return {}
    if isinstance(keep_clear, str):
        if keep_clear != "reference":
            raise InvalidValueError("keep_clear", keep_clear, "'reference', a list of configurations or None")
        return reference_configurations(robot)
    out = {}
    for i, q in enumerate(keep_clear):  # type: ignore[arg-type,var-annotated]
        arr, _ = robot.check_configurations(q)
        if arr.shape[0] != 1:
            raise InvalidValueError("keep_clear configuration", np.shape(q), f"({robot.nq},)")
        out[f"q{i}"] = arr[0]
    return out


def fit_link(robot: Any, link: str, mode: str = "auto", margin: float = 0.0,
             max_overshoot: float | None = DEFAULT_MAX_OVERSHOOT, max_shapes: int = MAX_SHAPES,
             planes: np.ndarray | None = None, pieces: Pieces | None = None) -> list[Shape]:
    """The shapes of one link (see :func:`fit`); ``planes`` (P, 4) clearance half-spaces in the link
    frame. With ``pieces`` (:func:`.cover.link_pieces`) the shapes cover the mesh (every triangle in
    one shape, ``cover="mesh"``) instead of the convex hull."""
    vertices = robot.vertices(link)
    if pieces is not None:
        shapes = fit_mesh_cover(pieces, _kinds_for(mode), max_shapes, planes)
        # the hull fit (on the half-spaces that contain the hull) where it does better
        every = None if planes is None else planes[np.isnan(planes[:, 4])][:, :4] if planes.shape[1] > 4 else planes
        hull_fit = certify_pieces(fit_link_shapes(vertices, _kinds_for(mode), max_overshoot, max_shapes, every),
                                  pieces)
        if cover_score(hull_fit, pieces, planes) < cover_score(shapes, pieces, planes):
            shapes = hull_fit
    else:
        shapes = fit_link_shapes(vertices, _kinds_for(mode), max_overshoot, max_shapes, planes)
    # a vertex exactly on a surface must stay inside after the model file's round trip (each
    # construction re-orthonormalises the rotation, moving the surface by ~1e-17 m): grow by a
    # nanometre, then certify the shapes as they come back from their dict form
    shapes = [shape_from_dict(s.inflated(margin + ROUNDING_MARGIN).to_dict()) for s in shapes]
    if pieces is not None:
        return certify_pieces(shapes, pieces)
    return certify_union(shapes, np.asarray(vertices, dtype=np.float64))


def fit(robot: Any, shapes: str | Mapping[str, str] = "auto", margin: float = 0.0,
        max_overshoot: float | None = DEFAULT_MAX_OVERSHOOT, pairs: Sequence[Sequence[str]] | None = None,
        progress: bool = False, max_shapes: int = MAX_SHAPES,
        keep_clear: str | Sequence[np.ndarray] | None = "reference", refine: int = 0,
        refine_samples: int = REFINE_SAMPLES, separate: bool = True, cover: str = "hull") -> BodyModel:
    """Fit certified-enclosing, least-volume shapes to every link of ``robot`` with collision geometry.

    Parameters
    ----------
    robot : :class:`elcaps.robot.model.Robot`
        Its ``vertices(link)`` (K, 3) are enclosed, each link in its own frame.
    shapes : ``"auto"`` (the least-volume kind per link), a kind (``"sphere"``, ``"capsule"``,
        ``"ellipsoid"``, ``"elliptical_capsule"``) for every link, or a dict ``{link: kind}``
        overriding ``"auto"`` for some links (``"auto"`` allowed as a value).
    margin : metres every shape is inflated by after fitting (``shape.inflated``).
    max_overshoot : metres a shape may stand outside its link's convex hull before the link is
        split into several shapes (at most ``max_shapes``); ``None`` keeps one shape per link.
    pairs : the active link pairs; default ``elcaps.robot.structure.default_pairs(robot)``.
    progress : show a progress bar on stderr.
    max_shapes : the most shapes one link may get.
    keep_clear : configurations in which active pairs that are apart on the convex hulls must stay
        apart: ``"reference"`` (default) for the SRDF's named reference configurations (Talos's
        ``half_sitting``), a list of (nq,) configurations, or None. Each such pair closer than
        10 cm gives both links a half-space (the hulls' maximum-margin separating plane) their
        shapes are fitted to keep to, splitting a link where one shape cannot
        (:mod:`elcaps.fitting.clearance`).
    refine : rounds of pair-aware refinement (:mod:`elcaps.fitting.refine`), default 0. Each
        round samples ``refine_samples`` seeded configurations, finds the active pairs whose
        shapes collide while their convex hulls are apart, gives both links the hulls'
        separating half-space (a few per link after clustering) and refits those links. Fewer
        false positives for more shapes and fitting time; enclosure is unchanged. The last
        round's model is sampled once more on configurations of its own, and the model returned
        is the one (after 0 … ``refine`` rounds) with the fewest such pairs on its own sample
        (``fit["refine"]["pairs_separated"]``, one count per model; ``"kept_round"``): a round's
        half-spaces can make the refitted shapes collide elsewhere.
    refine_samples : configurations per refinement round (default 300).
    separate : give the active pairs that one or two joints move relative to each other the
        separating half-spaces that hold in every configuration
        (:func:`elcaps.fitting.swept.swept_planes`), default True: such a pair's shapes stay
        apart wherever its swept hulls are apart, instead of overlapping in every configuration.
    cover : ``"hull"`` (default): the union of a link's shapes contains the link's convex hull (the
        exact ``"hulls"`` tier relies on it). ``"mesh"``: it contains the collision geometry only —
        every mesh triangle and every primitive inside one shape (:mod:`elcaps.fitting.cover`) —
        so several shapes may follow a non-convex link; recorded as ``fit["cover"]``.

    Returns
    -------
    BodyModel
        Every vertex of every link lies inside at least one of its link's shapes (verified with
        the shapes' exact inside tests); the shapes of a link cover the link's whole convex hull
        (``cover="hull"``) or every triangle and primitive of its geometry (``cover="mesh"``).

    Raises
    ------
    InvalidValueError : bad ``shapes``, ``margin``, ``max_overshoot``, ``max_shapes``, ``refine``,
        ``refine_samples``, ``cover`` or pair.
    UnknownLinkError : a link of the ``shapes`` dict or of ``pairs`` the robot does not have.
    """
    modes = link_modes(robot, shapes)
    margin_v = float(_check_length("margin", margin) or 0.0)
    overshoot_v = _check_length("max_overshoot", max_overshoot, allow_none=True)
    if overshoot_v == 0:
        raise InvalidValueError("max_overshoot", max_overshoot, "a number > 0 or None")
    if not isinstance(max_shapes, (int, np.integer)) or isinstance(max_shapes, bool) or max_shapes < 1:
        raise InvalidValueError("max_shapes", max_shapes, "an integer >= 1")
    refine_v = check_count("refine", refine, 0)
    samples_v = check_count("refine_samples", refine_samples, 1)
    cover_v = check_cover(cover)
    active = _check_pairs(robot, pairs) if pairs is not None else default_pairs(robot)
    configurations = _keep_clear_configurations(robot, keep_clear)
    planes = clearance_planes(robot, active, configurations) if configurations else {}
    # the pairs a swept separator could serve, with their joint grids; separators themselves (hulls
    # swept over the grid, coal) are computed only for the pairs whose shapes touch on their grid
    grids = sweep_grids(robot, active) if separate else {}
    separators: dict[tuple[str, str], tuple[np.ndarray, dict[str, np.ndarray]]] = {}
    swept: set[tuple[str, str]] = set()

    links = list(robot.links)
    pieces = {link: link_pieces(robot, link) for link in links} if cover_v == "mesh" else {}
    bar: Any = None
    if progress:
        bar = progress_bar(len(links), f"fit {robot.name}", True, unit="link")

    def fit_links(todo: Sequence[str], link_planes: Mapping[str, np.ndarray]) -> list[list[Shape]]:
        def one(link: str) -> list[Shape]:
            shapes_ = fit_link(robot, link, modes[link], margin_v, overshoot_v, int(max_shapes),
                               link_planes.get(link), pieces.get(link))
            if bar is not None:
                bar.update(1)
            return shapes_

        # the compiled kernels release the GIL: links are fitted on all cores
        workers = max(1, min(os.cpu_count() or 1, len(todo)))
        if workers > 1:
            with ThreadPoolExecutor(max_workers=workers) as pool:
                return list(pool.map(one, todo))
        return [one(link) for link in todo]

    results = dict(zip(links, fit_links(links, planes), strict=True))
    used: set[tuple[str, str]] = set()

    def separate_overlapping() -> None:
        # pairs moved by one or two joints whose shapes touch although their swept hulls are
        # apart: give both links the separator that holds in every configuration, refit them
        for _ in range(SEPARATE_ROUNDS):
            touching = [p for p in overlapping_separated(robot, _body(robot, links, results, active), grids)
                        if p not in used]
            separators.update(swept_separators(robot, [p for p in touching if p not in swept]))
            swept.update(touching)
            new = [p for p in touching if p in separators]
            if not new:
                return
            used.update(new)
            for pair in new:
                for link, rows in separators[pair][1].items():
                    planes[link] = np.vstack([planes[link], rows]) if link in planes else rows
            todo = [link for link in links if any(link in p for p in new)]
            if bar is not None:
                bar.total += len(todo)
                bar.refresh()
            current = link_planes_now()
            results.update(zip(todo, fit_links(todo, current), strict=True))

    raw: dict[str, np.ndarray] = {}
    raw_mesh: dict[str, np.ndarray] = {}

    def link_planes_now() -> dict[str, np.ndarray]:
        if not raw and not raw_mesh:
            return planes
        if cover_v == "mesh":  # rows (n, o, contact, gap); NaN contact: a half-space for every piece
            out = {link: np.column_stack([REFERENCE_WEIGHT * pl, np.full((len(pl), 4), np.nan)])
                   for link, pl in planes.items()}
            for link, rows in raw.items():
                hull_rows = reduce_planes(robot.vertices(link), rows)
                extra = np.column_stack([hull_rows, np.full((len(hull_rows), 4), np.nan)])
                out[link] = extra if link not in out else np.vstack([out[link], extra])
            for link, rows in raw_mesh.items():
                extra = reduce_mesh_planes(rows)
                out[link] = extra if link not in out else np.vstack([out[link], extra])
            return out
        # the reference postures' and separators' half-spaces keep precedence over the sampled ones
        out = {link: REFERENCE_WEIGHT * pl for link, pl in planes.items()}
        for link, rows in raw.items():
            extra = reduce_planes(robot.vertices(link), rows)
            out[link] = extra if link not in planes else np.vstack([out[link], extra])
        return out

    separate_overlapping()
    rounds: list[int] = []  # [r]: false positives of the model after r rounds, on configurations of seed + r
    states: list[tuple[dict[str, list[Shape]], set[tuple[str, str]]]] = []  # (shapes, separated pairs)

    def sampled(r: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
        body = _body(robot, links, results, active)
        Q = robot.random_configurations(samples_v, seed=REFINE_SEED + r)
        new = sampled_planes(robot, body, active, Q)
        # cover="mesh": and half-spaces between the meshes where the hulls overlap
        new_mesh = mesh_sampled_planes(robot, body, active, Q) if cover_v == "mesh" else {}
        states.append((dict(results), set(used)))
        rounds.append(int(sum(len(v) for v in new.values()) + sum(len(v) for v in new_mesh.values())) // 2)
        return new, new_mesh

    for r in range(refine_v):
        new, new_mesh = sampled(r)
        if not new and not new_mesh:
            break
        raw.update(merge_raw(raw, new))
        raw_mesh.update(merge_raw(raw_mesh, new_mesh))
        link_planes = link_planes_now()
        todo = [link for link in links if link in new or link in new_mesh]
        if bar is not None:
            bar.total += len(todo)
            bar.refresh()
        results.update(zip(todo, fit_links(todo, link_planes), strict=True))
        separate_overlapping()
    kept = len(rounds) - 1  # rounds applied to the model returned (a round that found nothing ends them)
    if refine_v and rounds[-1] > 0:
        # the last refit on configurations of its own, then the round that separates least: a round's
        # half-spaces can make the refitted shapes collide elsewhere (docs/fitting.md)
        sampled(len(rounds))
        kept = int(np.argmin(rounds))
        results.update(states[kept][0])
        used.clear()
        used.update(states[kept][1])
    if bar is not None:
        bar.close()
    entries = [LinkShape(link, shape) for link in links for shape in results[link]]
    method = shapes if isinstance(shapes, str) else {"default": "auto", "overrides": dict(shapes)}
    settings: dict[str, Any] = {"method": method, "margin": margin_v, "max_overshoot": overshoot_v,
                "max_shapes": int(max_shapes), "keep_clear": sorted(configurations) if configurations else [],
                "separate": bool(separate), "separated_pairs": sorted([list(p) for p in used]),
                "cover": cover_v, "version": FIT_VERSION}
    if refine_v:
        settings["refine"] = {"rounds": refine_v, "samples": samples_v, "seed": REFINE_SEED,
                              "pairs_separated": rounds, "kept_round": kept}
    body = BodyModel(robot=robot.name, urdf=urdf_reference(robot), shapes=entries, pairs=active, fit=settings)
    return body.stamped(robot) if hasattr(robot, "geometry_identity") else body
