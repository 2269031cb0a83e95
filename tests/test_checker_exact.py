"""``Checker(robot, body, exact=...)``: the shapes as a certified filter, flagged pairs decided on the
hulls (against coal.Convex, tight GJK) or on the meshes (against ``pin.computeCollisions``), on seeded
random configurations of the auto fit."""

from __future__ import annotations

import numpy as np
import pytest

import elcaps
from elcaps.check.checker import Checker
from elcaps.errors import ElcapsError
from elcaps.robot.mesh_oracle import MeshOracle
from helpers import TIGHT_GJK, coal_hull_reference

ROBOTS = {"panda": 300, "talos": 150}  # default-suite configuration counts


@pytest.fixture(scope="module")
def checkers(load_cached):
    cache: dict = {}

    def get(name: str, exact: str | None) -> Checker:
        if name not in cache:
            robot = load_cached(name)
            cache[name] = (robot, elcaps.fit(robot))
        if (name, exact) not in cache:
            robot, body = cache[name]
            cache[name, exact] = Checker(robot, body, exact=exact)
        return cache[name, exact]

    return get


@pytest.mark.parametrize("name", list(ROBOTS))
def test_filter_never_drops_a_colliding_pair(checkers, name):
    ch = checkers(name, "hulls")
    Q = ch.robot.random_configurations(ROBOTS[name], seed=31)
    flags = ch.overlapping_pairs(Q)
    hulls = ch.exact_tier.collide(Q, np.ones_like(flags))  # hulls contain the meshes
    assert hulls.any()
    assert not (hulls & ~flags).any()
    np.testing.assert_array_equal(flags, checkers(name, None).distances(Q) < 0)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_hulls_equal_coal_convex(checkers, name):
    ch = checkers(name, "hulls")
    Q = ch.robot.random_configurations(ROBOTS[name], seed=32)
    want, _, _ = coal_hull_reference(ch.exact_tier, Q)
    np.testing.assert_array_equal(ch.colliding_pairs(Q), want)
    np.testing.assert_array_equal(ch.in_collision(Q), want.any(axis=1))
    assert ch.in_collision(Q[0]) == bool(want[0].any())


@pytest.mark.parametrize("name", list(ROBOTS))
def test_meshes_equal_compute_collisions(checkers, name):
    ch = checkers(name, "meshes")
    Q = ch.robot.random_configurations(ROBOTS[name], seed=33)
    want = MeshOracle(ch.robot, ch.pairs).collisions(Q)
    assert want.any() and not want.all()
    np.testing.assert_array_equal(ch.colliding_pairs(Q), want)
    np.testing.assert_array_equal(ch.in_collision(Q), want.any(axis=1))


def test_distances_exact_where_flagged_lower_bound_elsewhere(checkers):
    shapes, ch = checkers("panda", None), checkers("panda", "hulls")
    Q = ch.robot.random_configurations(40, seed=34)
    cutoff = 0.02
    d_shapes = shapes.distances(Q, cutoff=cutoff)
    d = ch.distances(Q, cutoff=cutoff)
    flagged = d_shapes < cutoff
    exact = ch.exact_tier.distances(Q, np.ones_like(flagged))
    np.testing.assert_array_equal(d[flagged], np.minimum(exact[flagged], cutoff))
    np.testing.assert_array_equal(d[~flagged], d_shapes[~flagged])
    assert (d_shapes <= np.minimum(exact, cutoff) + 1e-9).all()  # the shapes are a lower bound


def test_exact_none_is_the_shapes_alone(checkers):
    shapes = checkers("panda", None)
    Q = shapes.robot.random_configurations(50, seed=35)
    d = shapes.distances(Q)
    np.testing.assert_array_equal(shapes.colliding_pairs(Q), d < 0)
    np.testing.assert_array_equal(shapes.in_collision(Q), (d < 0).any(axis=1))


def test_bad_exact_raises(checkers):
    robot, body = checkers("panda", None).robot, checkers("panda", None).body
    with pytest.raises(ElcapsError, match="exact"):
        Checker(robot, body, exact="boxes")


def test_distance_jacobian_of_exact_pairs_matches_finite_differences(checkers):
    """Hull pairs, separated and overlapping: the witness-point Jacobian against central differences
    of ``distances`` (the same exact tier), on pairs whose shapes overlap."""
    import pinocchio as pin

    ch = checkers("panda", "hulls")
    robot = ch.robot
    Q = robot.random_configurations(100, seed=37)
    rows = np.argwhere(checkers("panda", None).distances(Q) < 0)[:8]
    assert len(rows) >= 4
    signs = set()
    for i, p in rows:
        q, eps = Q[i], 1e-6
        fd = np.empty(robot.model.nv)
        for k in range(robot.model.nv):
            e = np.zeros(robot.model.nv)
            e[k] = eps
            fd[k] = (ch.distances(pin.integrate(robot.model, q, e))[p]
                     - ch.distances(pin.integrate(robot.model, q, -e))[p]) / (2 * eps)
        np.testing.assert_allclose(ch.distance_jacobian(q)[p], fd, atol=1e-6)
        signs.add(bool(ch.distances(q)[p] < 0))
    assert signs == {True, False}  # both EPA (overlapping hulls) and GJK rows were checked


@pytest.mark.parametrize("name", list(ROBOTS))
def test_fused_hulls_pass_equals_coal_convex(checkers, name):
    """check.overlap.in_collision_hulls (filter + hulls in one compiled pass, stopping at the first
    pair) gives coal.Convex's verdict per configuration, on random and on hull-free configurations."""
    from elcaps.check.overlap import in_collision_hulls

    ch = checkers(name, "hulls")
    Q = np.ascontiguousarray(ch.robot.random_configurations(ROBOTS[name], seed=35))
    want = coal_hull_reference(ch.exact_tier, Q)[0].any(axis=1)
    got = in_collision_hulls(ch, Q)
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(got, ch.in_collision(Q))
    free = np.ascontiguousarray(Q[~want])  # the full scan: every pair filtered, none colliding
    if len(free):
        assert not in_collision_hulls(ch, free).any()


@pytest.mark.parametrize("name", list(ROBOTS))
def test_fused_meshes_pass_equals_compute_collisions(checkers, name):
    """check.overlap.in_collision_meshes (filter + hull filter in one pass, then coal on the geometry
    pairs whose hulls are within the margin) gives pin.computeCollisions' verdict per configuration."""
    from elcaps.check.overlap import in_collision_meshes

    ch = checkers(name, "meshes")
    Q = np.ascontiguousarray(ch.robot.random_configurations(ROBOTS[name], seed=36))
    want = MeshOracle(ch.robot, ch.pairs).collisions(Q).any(axis=1)
    got = in_collision_meshes(ch, Q)
    assert want.any() and not want.all()
    np.testing.assert_array_equal(got, want)


def test_fused_meshes_pass_with_nothing_near(checkers):
    """No configuration with a geometry pair for coal (panda's free configurations): all False."""
    from elcaps.check.overlap import in_collision_meshes

    ch = checkers("panda", "meshes")
    Q = np.ascontiguousarray(ch.robot.random_configurations(200, seed=37))
    free = np.ascontiguousarray(Q[~ch.overlapping_pairs(Q).any(axis=1)][:5])
    assert len(free) and not in_collision_meshes(ch, free).any()


# ---------------------------------------------------------------- 10,000 configurations (issue 15)
AGREEMENT_SAMPLES = 10_000
AGREEMENT_ROBOTS = ["panda", "ur5", "talos", "g1"]
# talos and g1 at 10,000 take minutes each (meshes ~90-110 s at load 5): the heavy mark, out of CI's budget
AGREEMENT_PARAMS = [pytest.param(n, marks=pytest.mark.heavy) if n in ("talos", "g1") else n for n in AGREEMENT_ROBOTS]


def coal_hull_verdicts(tier, Q: np.ndarray) -> np.ndarray:
    """(N, P) coal's verdict (tight GJK, as :func:`coal_hull_reference`) on the tier's hulls built as
    coal.Convex, asked only for the geometry pairs whose bounding balls (numpy: centroid and farthest
    vertex of each hull, posed by Pinocchio) meet; two hulls whose balls are apart cannot touch."""
    import coal
    import pinocchio as pin

    from elcaps.check.exact import coal_hulls

    robot, hulls = tier.robot, tier.hulls
    convex = coal_hulls(hulls)
    local = [hulls.hull_vertices(g) for g in range(hulls.n_geometries)]
    centre = np.array([v.mean(axis=0) for v in local])
    radius = np.array([np.linalg.norm(v - c, axis=1).max() for v, c in zip(local, centre, strict=True)])
    pos = {int(g): i for i, g in enumerate(hulls.geometry_ids)}
    ga = np.array([pos[int(a)] for a in tier.geometry_pairs[:, 0]], dtype=int)
    gb = np.array([pos[int(b)] for b in tier.geometry_pairs[:, 1]], dtype=int)
    owner = np.repeat(np.arange(tier.n_pairs), np.diff(tier.pair_offsets))
    request = coal.CollisionRequest()
    request.gjk_tolerance = TIGHT_GJK
    request.gjk_max_iterations = 1000
    data = robot.model.createData()
    out = np.zeros((len(Q), tier.n_pairs), dtype=bool)
    for i, q in enumerate(Q):
        pin.forwardKinematics(robot.model, data, q)
        rot = np.array([data.oMi[int(j)].rotation for j in hulls.joint])
        pos_t = np.array([data.oMi[int(j)].translation for j in hulls.joint])
        world = np.einsum("gij,gj->gi", rot, centre) + pos_t
        near = np.linalg.norm(world[ga] - world[gb], axis=1) <= (radius[ga] + radius[gb]) * (1 + 1e-9) + 1e-9
        poses = {}
        for k in np.flatnonzero(near):
            if out[i, owner[k]]:
                continue
            a, b = int(ga[k]), int(gb[k])
            for g in (a, b):
                if g not in poses:
                    poses[g] = coal.Transform3s(rot[g], pos_t[g])
            if coal.collide(convex[a], poses[a], convex[b], poses[b], request, coal.CollisionResult()):
                out[i, owner[k]] = True
    return out


@pytest.mark.slow
@pytest.mark.parametrize("name", AGREEMENT_PARAMS)
def test_meshes_equal_compute_collisions_10000(checkers, name):
    """``exact="meshes"``: pin.computeCollisions' verdict on every pair of 10,000 configurations."""
    ch = checkers(name, "meshes")
    Q = ch.robot.random_configurations(AGREEMENT_SAMPLES, seed=41)
    want = MeshOracle(ch.robot, ch.pairs).collisions(Q)
    np.testing.assert_array_equal(ch.colliding_pairs(Q), want)
    np.testing.assert_array_equal(ch.in_collision(Q), want.any(axis=1))


@pytest.mark.slow
@pytest.mark.parametrize("name", AGREEMENT_PARAMS)
def test_hulls_equal_coal_convex_10000(checkers, name):
    """``exact="hulls"``: coal.Convex's verdict (tight GJK) on every pair of 10,000 configurations."""
    ch = checkers(name, "hulls")
    Q = ch.robot.random_configurations(AGREEMENT_SAMPLES, seed=42)
    want = coal_hull_verdicts(ch.exact_tier, Q)
    assert want.any() and not want.all()
    got = ch.colliding_pairs(Q)
    bad = np.argwhere(got != want)
    assert len(bad) == 0, f"{len(bad)} verdicts differ from coal, first (config, pair): {bad[:5].tolist()}"
    np.testing.assert_array_equal(ch.in_collision(Q), want.any(axis=1))


def test_coal_hull_verdicts_prune_nothing_that_collides(checkers):
    """The 10,000-configuration reference (ball pruning) equals the full coal.Convex reference."""
    ch = checkers("panda", "hulls")
    Q = ch.robot.random_configurations(60, seed=43)
    want, _, _ = coal_hull_reference(ch.exact_tier, Q)
    assert want.any()
    np.testing.assert_array_equal(coal_hull_verdicts(ch.exact_tier, Q), want)


@pytest.mark.parametrize("exact", ["hulls", "meshes"])
@pytest.mark.parametrize("name", list(ROBOTS))
def test_single_calls_equal_the_parallel_batch(checkers, name, exact):
    """With an exact tier, one configuration at a time and small batches run on the calling thread
    (``overlap.hulls_serial``), large batches in parallel: the same verdicts, configuration by configuration."""
    ch = checkers(name, exact)
    Q = ch.robot.random_configurations(3 * 64 + 5, seed=38)  # above SERIAL_MAX: the parallel passes
    batch = ch.in_collision(Q)
    assert batch.any() and len(Q) > 64
    np.testing.assert_array_equal([ch.in_collision(q) for q in Q[:40]], batch[:40])
    np.testing.assert_array_equal(ch.in_collision(Q[40:80]), batch[40:80])  # a small batch: serial
