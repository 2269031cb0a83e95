"""Throughput of elcaps against coal (through Pinocchio) and MuJoCo, measured side by side.

One run, the same configurations and the same active pairs for every row:

(a) coal on the robot's original collision meshes through Pinocchio (``computeCollisions`` on the
    sample, ``computeDistances`` on a few configurations: it costs ~0.2 s each on Talos);
(b) coal on the same fitted shapes through Pinocchio (capsules, spheres and ellipsoids natively, an
    elliptical capsule as a ``coal.Convex`` hull of points on its surface);
(c) MuJoCo on the same circular capsules: an MJCF of the kinematic tree with one capsule geom per
    shape, ``contype = conaffinity = 0`` and one explicit ``<contact><pair>`` per shape pair, timed
    as ``mj_kinematics`` + ``mj_collision`` per configuration;
(d) elcaps: single-configuration calls and batches.

Every row gives µs per configuration and its ratio to the matching elcaps batched row
(distances rows to elcaps batched distances, collision rows to elcaps batched ``in_collision``).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from typing import Any

import numba
import numpy as np
import pinocchio as pin

from ..body import BodyModel
from ..check.checker import Checker
from ..errors import InvalidValueError
from ..geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Shape, Sphere, frame_from_axis
from ..robot.kinematics import FREE_FLYER, PRISMATIC_UNALIGNED, REVOLUTE_UNBOUNDED_UNALIGNED, RUBX
from ..robot.model import Robot


def _best_time(fn: Callable[[], Any], repeat: int = 3) -> tuple[float, float]:
    """Smallest wall time of ``repeat`` runs of ``fn`` and the process CPU time of that run
    (seconds, all threads); one untimed warm-up run first."""
    fn()
    best = (np.inf, np.inf)
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        if wall < best[0]:
            best = (wall, cpu)
    return best


# -- coal through Pinocchio -------------------------------------------------------------------------
def _elliptical_capsule_points(shape: EllipticalCapsule, n_theta: int = 24, n_phi: int = 12) -> np.ndarray:
    """(K, 3) points on the surface, in the shape's own frame (centre at 0, axis z)."""
    theta = np.linspace(0, 2 * np.pi, n_theta, endpoint=False)
    phi = np.linspace(0, np.pi, n_phi + 1)
    t, p = np.meshgrid(theta, phi)
    x = shape.a * np.cos(t) * np.sin(p)
    y = shape.b * np.sin(t) * np.sin(p)
    z = shape.c * np.cos(p)
    top = np.column_stack([x[p <= np.pi / 2], y[p <= np.pi / 2], z[p <= np.pi / 2] + shape.length / 2])
    bottom = np.column_stack([x[p >= np.pi / 2], y[p >= np.pi / 2], z[p >= np.pi / 2] - shape.length / 2])
    return np.vstack([top, bottom])


def coal_geometry(shape: Shape, support_directions: int | None = None):
    """``(coal geometry, rotation (3, 3), translation (3,))`` of ``shape`` in its link frame.

    An elliptical capsule becomes a coal Convex that lies inside it: the hull of a 24 × 12 grid of
    surface points, or with ``support_directions`` the hull of its support points in that many
    seeded random directions (denser, for distance references).
    """
    import coal

    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius), np.eye(3), shape.center
    if isinstance(shape, Capsule):
        return (coal.Capsule(shape.radius, shape.length), frame_from_axis(shape.p1 - shape.p0),
                (shape.p0 + shape.p1) / 2)
    if isinstance(shape, Ellipsoid):
        return coal.Ellipsoid(*shape.radii), shape.rotation, shape.center
    if isinstance(shape, EllipticalCapsule):
        if support_directions is None:
            local = _elliptical_capsule_points(shape)
        else:
            d = np.random.default_rng(0).normal(size=(support_directions, 3))
            d /= np.linalg.norm(d, axis=1, keepdims=True)
            world = np.array([shape.support(v) for v in d])
            local = (world - shape.center) @ shape.rotation
        points = coal.StdVec_Vec3s()
        for p in local:
            points.append(p)
        hull = coal.Convex.convexHull(points, False, "")
        return hull, shape.rotation, shape.center
    raise InvalidValueError("shape", type(shape).__name__, "sphere, capsule, ellipsoid or elliptical capsule")


def coal_pair_distances(robot: Robot, body: BodyModel, q: np.ndarray,
                        support_directions: int | None = 4000) -> dict[tuple[str, str], float]:
    """coal's distance between the shapes of each active pair of ``body`` at one configuration (nq,).

    The smallest over the two links' shapes; a reference independent of elcaps' kernels.
    """
    import coal

    poses = robot.link_placements(q)
    geoms = {link: [coal_geometry(s, support_directions) for s in body.shapes_of(link)] for link in body.links}
    out = {}
    for a, b in body.pairs:
        best = np.inf
        for ga, ra, ca in geoms.get(a, []):
            for gb, rb, cb in geoms.get(b, []):
                pa, pb = poses[a], poses[b]
                ta = coal.Transform3s(pa.rotation @ ra, pa.rotation @ ca + pa.translation)
                tb = coal.Transform3s(pb.rotation @ rb, pb.rotation @ cb + pb.translation)
                best = min(best, coal.distance(ga, ta, gb, tb, coal.DistanceRequest(), coal.DistanceResult()))
        out[(a, b)] = best
    return out


def shapes_geometry_model(robot: Robot, body: BodyModel) -> pin.GeometryModel:
    """A Pinocchio GeometryModel of the body's shapes with one collision pair per shape pair."""
    model = robot.model
    gm = pin.GeometryModel()
    ids: dict[str, list[int]] = {}
    for i, ls in enumerate(body.shapes):
        fid = robot.frame_ids[ls.link]
        frame = model.frames[fid]
        geom, rot, trans = coal_geometry(ls.shape)
        placement = frame.placement * pin.SE3(np.asarray(rot), np.asarray(trans))
        obj = pin.GeometryObject(f"{ls.link}_{i}", int(frame.parentJoint), int(fid), placement, geom)
        ids.setdefault(ls.link, []).append(gm.addGeometryObject(obj))
    for a, b in body.pairs:
        for i in ids[a]:
            for j in ids[b]:
                gm.addCollisionPair(pin.CollisionPair(i, j))
    return gm


def mesh_geometry_model(robot: Robot, pairs: Sequence[tuple[str, str]]) -> pin.GeometryModel:
    """The robot's collision meshes with one collision pair per geometry pair of each link pair."""
    gm = robot.collision_model.copy()
    gm.removeAllCollisionPairs()
    for a, b in pairs:
        for i in robot.geometry_ids(a):
            for j in robot.geometry_ids(b):
                gm.addCollisionPair(pin.CollisionPair(i, j))
    return gm


def _pin_loop(robot: Robot, gm: pin.GeometryModel, q: np.ndarray, distances: bool):
    model = robot.model
    data = model.createData()
    gd = pin.GeometryData(gm)

    def run():
        for qk in q:
            if distances:
                pin.computeDistances(model, data, gm, gd, qk)
            else:
                pin.computeCollisions(model, data, gm, gd, qk, True)

    return run, gd


def coal_min_distances(robot: Robot, gm: pin.GeometryModel, q: np.ndarray) -> np.ndarray:
    """(N, pairs of ``gm``) coal distances through Pinocchio (for the agreement check)."""
    model, data, gd = robot.model, robot.model.createData(), pin.GeometryData(gm)
    out = np.empty((len(q), len(gm.collisionPairs)))
    for k, qk in enumerate(q):
        pin.computeDistances(model, data, gm, gd, qk)
        out[k] = [r.min_distance for r in gd.distanceResults]
    return out


# -- MuJoCo ------------------------------------------------------------------------------------------
def _quat_wxyz(rot: np.ndarray) -> np.ndarray:
    x, y, z, w = pin.Quaternion(np.asarray(rot)).coeffs()
    return np.array([w, x, y, z])


def mujoco_model(checker: Checker):
    """``(mujoco.MjModel, qpos_of(q))``: the checker's kinematic tree with one capsule geom per
    shape (all shapes must be spheres or circular capsules) and one contact pair per shape pair.

    ``qpos_of(q (N, nq)) -> (N, nq_mujoco)`` converts Pinocchio configurations.
    """
    import mujoco

    kin = checker.kinematics
    shape_joint, shape_kind, _, seg_local, _ = checker._shapes
    if np.any(shape_kind > 1):
        raise InvalidValueError("shapes", "ellipsoidal", "spheres and circular capsules for MuJoCo")
    children: dict[int, list[int]] = {}
    for j, p in enumerate(kin.parent):
        children.setdefault(int(p), []).append(j)
    geoms: dict[int, list[int]] = {}
    for s, j in enumerate(shape_joint):
        geoms.setdefault(int(j), []).append(s)

    def fmt(v):
        return " ".join(f"{x:.17g}" for x in v)

    def geom_xml(s):
        p0, d, r = seg_local[s, :3], seg_local[s, 3:6], seg_local[s, 6]
        common = f'name="g{s}" size="{r:.17g}" contype="0" conaffinity="0"'
        if np.linalg.norm(d) < 1e-12:
            return f'<geom type="sphere" pos="{fmt(p0)}" {common}/>'
        return f'<geom type="capsule" fromto="{fmt(p0)} {fmt(p0 + d)}" {common}/>'

    def body_xml(j):
        pl = kin.placement[j]
        code = int(kin.code[j])
        if code == FREE_FLYER:
            joint = f'<freejoint name="j{j}"/>'
        elif code <= REVOLUTE_UNBOUNDED_UNALIGNED:
            joint = f'<joint name="j{j}" type="hinge" axis="{fmt(kin.axis[j])}" limited="false"/>'
        elif code <= PRISMATIC_UNALIGNED:
            joint = f'<joint name="j{j}" type="slide" axis="{fmt(kin.axis[j])}" limited="false"/>'
        else:
            raise InvalidValueError("joint type for MuJoCo", code, "revolute, continuous, prismatic or free-flyer")
        inner = "".join([joint, *(geom_xml(s) for s in geoms.get(j, [])), *(body_xml(c) for c in children.get(j, []))])
        pos, quat = pl[9:], _quat_wxyz(pl[:9].reshape(3, 3))
        return f'<body name="b{j}" pos="{fmt(pos)}" quat="{fmt(quat)}">{inner}</body>'

    sp_a, sp_b, _, _ = checker._sp
    pairs = "".join(f'<pair geom1="g{a}" geom2="g{b}"/>' for a, b in zip(sp_a, sp_b, strict=True))
    world = "".join([*(geom_xml(s) for s in geoms.get(-1, [])), *(body_xml(c) for c in children.get(-1, []))])
    xml = (f'<mujoco model="elcaps_bench"><option gravity="0 0 0"/><worldbody>{world}</worldbody>'
           f"<contact>{pairs}</contact></mujoco>")
    m = mujoco.MjModel.from_xml_string(xml)

    columns = []  # (mujoco qpos address, kind, pinocchio idx_q)
    for j in range(kin.njoints):
        adr = int(m.joint(f"j{j}").qposadr[0])
        columns.append((adr, int(kin.code[j]), int(kin.idx_q[j])))

    def qpos_of(q: np.ndarray) -> np.ndarray:
        out = np.zeros((len(q), m.nq))
        for adr, code, i in columns:
            if code == FREE_FLYER:
                out[:, adr:adr + 3] = q[:, i:i + 3]
                out[:, adr + 3] = q[:, i + 6]
                out[:, adr + 4:adr + 7] = q[:, i + 3:i + 6]
            elif RUBX <= code <= REVOLUTE_UNBOUNDED_UNALIGNED:
                out[:, adr] = np.arctan2(q[:, i + 1], q[:, i])
            else:
                out[:, adr] = q[:, i]
        return out

    return m, qpos_of


def _mujoco_loop(m, qpos: np.ndarray):
    import mujoco

    d = mujoco.MjData(m)
    hits = np.zeros(len(qpos), dtype=bool)

    def run():
        for k in range(len(qpos)):
            d.qpos[:] = qpos[k]
            mujoco.mj_kinematics(m, d)
            mujoco.mj_collision(m, d)
            hits[k] = d.ncon > 0

    return run, hits


# -- the benchmark ----------------------------------------------------------------------------------
CUTOFF = 0.05  # m, the cutoff of the distances(cutoff=...) row: a typical collision-avoidance margin


def _row(name: str, timing: tuple[float, float], n: int, reference: float | None, **extra) -> dict[str, Any]:
    wall, cpu = timing
    us = wall / n * 1e6
    return {"name": name, "us_per_config": us, "ratio_to_elcaps": (us / reference) if reference else 1.0,
            "cpu_us_per_config": cpu / n * 1e6, "configs": n, **extra}


def run_benchmark(robot: Robot, capsules: BodyModel, shapes: BodyModel | None = None, samples: int = 10000,
                  slow_samples: int = 200, mesh_distance_samples: int = 3, seed: int = 0,
                  log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Time every row on ``samples`` random configurations of ``robot``.

    Parameters
    ----------
    robot : Robot
    capsules : BodyModel of spheres / circular capsules (the MuJoCo and coal-capsule rows).
    shapes : optional second BodyModel (e.g. the ``"auto"`` fit with elliptical capsules) for
        the elcaps and coal rows on those shapes; its pairs must be those of ``capsules``.
    samples : configurations of the batched elcaps rows and MuJoCo.
    slow_samples : configurations of the coal rows and of the elcaps single-call rows.
    mesh_distance_samples : configurations of coal ``computeDistances`` on the meshes.
    seed : seed of the configurations.
    log : called with a progress line before each row (e.g. ``print`` to stderr).

    Returns
    -------
    dict with ``robot``, ``pairs`` (active link pairs), ``samples``, ``threads`` and ``rows``:
    a list of ``{name, us_per_config (wall), ratio_to_elcaps, cpu_us_per_config (process CPU time,
    all threads), configs}``, plus ``checks``.
    """
    for name, value in (("samples", samples), ("slow_samples", slow_samples),
                        ("mesh_distance_samples", mesh_distance_samples)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise InvalidValueError(name, value, "a positive integer")
    say = log or (lambda _msg: None)
    q = robot.random_configurations(samples, seed=seed)
    slow = q[:min(slow_samples, samples)]
    rows: list[dict[str, Any]] = []
    checks: dict[str, Any] = {}

    say("elcaps on circular capsules")
    checker = Checker(robot, capsules)
    pairs = checker.pairs
    t_dist = _best_time(lambda: checker.distances(q), repeat=5)
    t_coll = _best_time(lambda: checker.in_collision(q), repeat=5)
    ref_d, ref_c = t_dist[0] / len(q) * 1e6, t_coll[0] / len(q) * 1e6
    threads = numba.get_num_threads()
    rows.append(_row(f"elcaps distances, batch of {len(q)} ({threads} threads)", t_dist, len(q), ref_d))
    rows.append(_row(f"elcaps in_collision, batch of {len(q)} ({threads} threads)", t_coll, len(q), ref_c))
    numba.set_num_threads(1)
    try:
        rows.append(_row(f"elcaps distances, batch of {len(q)} (1 thread)",
                         _best_time(lambda: checker.distances(q)), len(q), ref_d))
        rows.append(_row(f"elcaps in_collision, batch of {len(q)} (1 thread)",
                         _best_time(lambda: checker.in_collision(q)), len(q), ref_c))
    finally:
        numba.set_num_threads(threads)

    def singles(fn):
        def run():
            for qk in slow:
                fn(qk)
        return run

    rows.append(_row("elcaps distances, one call per configuration", _best_time(singles(checker.distances)),
                     len(slow), ref_d))
    rows.append(_row("elcaps in_collision, one call per configuration", _best_time(singles(checker.in_collision)),
                     len(slow), ref_c))
    hits = checker.in_collision(q)
    checks["capsules_collision_fraction"] = float(hits.mean())

    say("MuJoCo on the same capsules")
    try:
        m, qpos_of = mujoco_model(checker)
        run, mj_hits = _mujoco_loop(m, qpos_of(q))
        rows.append(_row("MuJoCo capsules, mj_kinematics + mj_collision", _best_time(run, repeat=2), len(q), ref_c))
        checks["mujoco_agreement"] = float((mj_hits == hits).mean())
    except ImportError:
        checks["mujoco"] = "not installed"

    say("coal on the same capsules through Pinocchio")
    gm_caps = shapes_geometry_model(robot, capsules)
    run, _ = _pin_loop(robot, gm_caps, slow, distances=True)
    rows.append(_row("coal capsules via Pinocchio, computeDistances", _best_time(run), len(slow), ref_d))
    run, _ = _pin_loop(robot, gm_caps, slow, distances=False)
    rows.append(_row("coal capsules via Pinocchio, computeCollisions (stop at first)", _best_time(run), len(slow),
                     ref_c))
    if checker.n_shape_pairs == checker.n_pairs:
        ref = coal_min_distances(robot, gm_caps, slow[:20])
        checks["coal_capsules_max_abs_diff_m"] = float(np.abs(ref - checker.distances(slow[:20])).max())

    # Every sampled configuration may collide at once on some pairs (a fitted shape is larger than its
    # mesh), so that in_collision stops at the first pairs. The same rows on the pairs that never
    # collide in the sample measure the full scan of a collision-free configuration.
    say("in_collision on the pairs that never collide in the sample")
    d_all = checker.distances(q)
    free = [p for p, dmin in zip(pairs, d_all.min(axis=0), strict=True) if dmin > 0]
    checks["collision_free_pairs"] = len(free)
    if free and len(free) < len(pairs):
        tag = f" [{len(free)} never-colliding pairs]"
        free_body = capsules.with_pairs(free)
        free_checker = Checker(robot, free_body)
        t_free = _best_time(lambda: free_checker.in_collision(q))
        ref_f = t_free[0] / len(q) * 1e6
        rows.append(_row(f"elcaps in_collision, batch of {len(q)} ({threads} threads){tag}", t_free, len(q), ref_f))
        try:
            m, qpos_of = mujoco_model(free_checker)
            run, _ = _mujoco_loop(m, qpos_of(q))
            rows.append(_row(f"MuJoCo capsules, mj_kinematics + mj_collision{tag}", _best_time(run, repeat=2),
                             len(q), ref_f))
        except ImportError:
            pass
        run, _ = _pin_loop(robot, shapes_geometry_model(robot, free_body), slow, distances=False)
        rows.append(_row(f"coal capsules via Pinocchio, computeCollisions{tag}", _best_time(run), len(slow), ref_f))

    say("coal on the meshes through Pinocchio")
    gm_mesh = mesh_geometry_model(robot, pairs)
    run, _ = _pin_loop(robot, gm_mesh, slow, distances=False)
    rows.append(_row("coal meshes via Pinocchio, computeCollisions (stop at first)", _best_time(run, repeat=1),
                     len(slow), ref_c))
    few = q[:mesh_distance_samples]
    run, _ = _pin_loop(robot, gm_mesh, few, distances=True)
    rows.append(_row("coal meshes via Pinocchio, computeDistances", _best_time(run, repeat=1), len(few), ref_d))

    if shapes is not None:
        say("elcaps and coal on the fitted shapes")
        other = Checker(robot, shapes)
        kinds = sorted({s.shape.kind for s in shapes.shapes})
        label = "+".join(kinds)
        t_d = _best_time(lambda: other.distances(slow))
        t_c = _best_time(lambda: other.in_collision(q))
        rd, rc = t_d[0] / len(slow) * 1e6, t_c[0] / len(q) * 1e6
        rows.append(_row(f"elcaps distances, {label}, batch of {len(slow)}", t_d, len(slow), rd))
        rows.append(_row(f"elcaps in_collision, {label}, batch of {len(q)}", t_c, len(q), rc))
        t_cut = _best_time(lambda: other.distances(slow, cutoff=CUTOFF))
        rows.append(_row(f"elcaps distances(cutoff={CUTOFF:g} m), {label}, batch of {len(slow)}", t_cut, len(slow), rd))
        gm = shapes_geometry_model(robot, shapes)
        run, _ = _pin_loop(robot, gm, slow, distances=True)
        rows.append(_row(f"coal {label} via Pinocchio, computeDistances", _best_time(run, repeat=1), len(slow), rd))
        run, _ = _pin_loop(robot, gm, slow, distances=False)
        rows.append(_row(f"coal {label} via Pinocchio, computeCollisions (stop at first)", _best_time(run, repeat=1),
                         len(slow), rc))
        checks["shapes_collision_fraction"] = float(other.in_collision(q).mean())

    return {"robot": robot.name, "pairs": len(pairs), "shape_pairs": checker.n_shape_pairs, "samples": len(q),
            "threads": threads, "rows": rows, "checks": checks}


# -- the exact tier against coal on the meshes (issue 15) -------------------------------------------
EXACT_TARGETS = {"hulls": (30.0, 100.0), "meshes": (5.0, 10.0)}  # coal / elcaps: all, free on the meshes


def _coal_collisions(robot: Robot, gm: pin.GeometryModel, q: np.ndarray) -> tuple[float, np.ndarray]:
    """Wall seconds of ``computeCollisions(stop_at_first=True)`` over ``q (N, nq)`` and the (N,) verdicts."""
    model, data, gd = robot.model, robot.model.createData(), pin.GeometryData(gm)
    hit = np.zeros(len(q), dtype=bool)
    t = time.perf_counter()
    for k, qk in enumerate(q):
        hit[k] = pin.computeCollisions(model, data, gm, gd, qk, True)
    return time.perf_counter() - t, hit


def run_exact_benchmark(robot: Robot, body: BodyModel, mode: str, samples: int = 10000, coal_samples: int = 1000,
                        seed: int = 0, free_samples: int = 2000, max_draws: int = 200_000,
                        log: Callable[[str], None] | None = None) -> dict[str, Any]:
    """``Checker(robot, body, exact=mode).in_collision`` against coal's ``computeCollisions`` on the meshes.

    Parameters
    ----------
    robot : Robot
    body : BodyModel (its ``pairs`` are the active pairs of both sides).
    mode : ``"hulls"`` or ``"meshes"``.
    samples : random configurations of the elcaps batches.
    coal_samples : how many of them coal runs on (one thread, stop at first); the same count of the
        configurations free on the meshes for the "free" rows.
    seed : seed of the configurations.
    free_samples : configurations free on the meshes wanted for the "free" rows: drawn in batches
        of ``samples`` (seeds ``seed + 1, seed + 2, …``), kept where the ``"meshes"`` tier (coal's
        verdict) finds no collision, until ``free_samples`` or ``max_draws`` configurations drawn.
    log : called with a progress line before each step.

    Returns
    -------
    dict with ``robot``, ``mode``, ``pairs``, ``samples``, ``free_samples`` (configurations free on
    the meshes found), ``free_drawn`` (configurations drawn to find them),
    ``threads``, ``rows`` (``name``, ``us_per_config``, ``configs``, ``speedup`` = coal's µs per
    configuration over the row's, on the same kind of configurations), ``targets`` (``{all, free}``:
    ``{target, speedup, met}``) and ``checks``: on coal's configurations, collisions coal finds that
    the tier misses (must be 0) and extra ones (0 with ``"meshes"``; hulls that overlap where the
    meshes do not with ``"hulls"``).
    """
    from ..check.exact.tier import MODES

    if mode not in MODES:
        raise InvalidValueError("exact", mode, "one of " + ", ".join(MODES))
    for name, value in (("samples", samples), ("coal_samples", coal_samples)):
        if not isinstance(value, (int, np.integer)) or value < 1:
            raise InvalidValueError(name, value, "a positive integer")
    say = log or (lambda _msg: None)
    q = robot.random_configurations(samples, seed=seed)
    say(f"elcaps checker with the exact tier ({mode})")
    checker = Checker(robot, body, exact=mode)
    shapes_only = Checker(robot, body)
    verdict = checker if mode == "meshes" else Checker(robot, body, exact="meshes")
    say(f"up to {free_samples} configurations free on the meshes (the 'meshes' tier: coal's verdict)")
    found, drawn, draw = [], 0, 0
    while sum(map(len, found)) < free_samples and drawn < max_draws:
        draw += 1
        batch_q = robot.random_configurations(samples, seed=seed + draw)
        drawn += len(batch_q)
        found.append(batch_q[~np.asarray(verdict.in_collision(batch_q), dtype=bool)])
    q_free = np.ascontiguousarray(np.vstack(found)[:free_samples])
    threads = numba.get_num_threads()
    rows: list[dict[str, Any]] = []
    checks: dict[str, Any] = {}
    gm = mesh_geometry_model(robot, checker.pairs)
    coal_us: dict[str, float] = {}
    hits: dict[str, np.ndarray] = {}
    for kind, batch_q in (("all", q), ("free", q_free)):
        if not len(batch_q):
            continue
        sub = batch_q[:coal_samples]
        say(f"coal on the meshes, {len(sub)} configurations ({kind})")
        wall, coal_hit = _coal_collisions(robot, gm, sub)
        coal_us[kind] = wall / len(sub) * 1e6
        rows.append({"name": f"coal meshes computeCollisions (stop at first), 1 thread [{kind}]",
                     "us_per_config": coal_us[kind], "configs": len(sub), "speedup": 1.0})
        say(f"elcaps in_collision, exact={mode}, batch of {len(batch_q)} ({kind})")
        t_exact = _best_time(lambda bq=batch_q: checker.in_collision(bq), repeat=2 if mode == "meshes" else 3)[0]
        us = t_exact / len(batch_q) * 1e6
        rows.append({"name": f"elcaps Checker.in_collision exact={mode}, batch ({threads} threads) [{kind}]",
                     "us_per_config": us, "configs": len(batch_q), "speedup": coal_us[kind] / us})
        # the fused pass (filter + hulls in one kernel) the Checker should call
        from ..check import overlap

        fused = overlap.in_collision_hulls if mode == "hulls" else overlap.in_collision_meshes
        fused_hit = fused(checker, batch_q)
        checks[f"{kind}_fused_equals_checker"] = bool(np.array_equal(
            fused_hit, np.asarray(checker.in_collision(batch_q), dtype=bool)))
        t_fused = _best_time(lambda bq=batch_q, fn=fused: fn(checker, bq), repeat=3 if mode == "hulls" else 2)[0]
        us = t_fused / len(batch_q) * 1e6
        rows.append({"name": f"elcaps exact={mode} fused pass (check.overlap.{fused.__name__}) [{kind}]",
                     "us_per_config": us, "configs": len(batch_q), "speedup": coal_us[kind] / us})
        t_shapes = _best_time(lambda bq=batch_q: shapes_only.in_collision(bq), repeat=3)[0]
        rows.append({"name": f"elcaps in_collision shapes alone, batch ({threads} threads) [{kind}]",
                     "us_per_config": t_shapes / len(batch_q) * 1e6, "configs": len(batch_q),
                     "speedup": coal_us[kind] / (t_shapes / len(batch_q) * 1e6)})
        hits[kind] = np.asarray(checker.in_collision(sub), dtype=bool)
        checks[f"{kind}_missed_vs_coal"] = int(np.count_nonzero(coal_hit & ~hits[kind]))  # must be 0
        checks[f"{kind}_extra_vs_coal"] = int(np.count_nonzero(hits[kind] & ~coal_hit))  # 0 with meshes
        checks[f"{kind}_coal_collision_fraction"] = float(coal_hit.mean())
        checks[f"{kind}_shapes_collision_fraction"] = float(np.mean(shapes_only.in_collision(sub)))
    targets = {}
    for i, kind in enumerate(("all", "free")):
        best = [r for r in rows if r["name"].startswith("elcaps") and f"exact={mode}" in r["name"]
                and r["name"].endswith(f"[{kind}]")]
        row = max(best, key=lambda r: r["speedup"]) if best else None
        target = EXACT_TARGETS[mode][i]
        speedup = row["speedup"] if row else float("nan")
        targets[kind] = {"target": target, "speedup": speedup, "met": bool(speedup >= target),
                         "row": row["name"] if row else None}
    return {"robot": robot.name, "mode": mode, "pairs": checker.n_pairs, "samples": len(q),
            "free_samples": len(q_free), "free_drawn": drawn, "coal_samples": coal_samples,
            "threads": threads, "rows": rows,
            "targets": targets, "checks": checks}
