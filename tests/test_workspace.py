"""The arm workspace (paper Section IV) against an independent brute force: Pinocchio FK in a
Python loop and coal on the shapes."""

from __future__ import annotations

import itertools
import json
import math

import coal
import numpy as np
import pinocchio as pin
import pytest

from elcaps.errors import ElcapsError, InvalidValueError
from elcaps.geometry.shapes import Capsule, Ellipsoid, EllipticalCapsule, Sphere
from elcaps.paper.humanoid import arm_joint_names, arm_pairs, circular_body, elliptical_body
from elcaps.paper.workspace import (
    GRID,
    arm_workspace,
    circular_variant,
    joint_values,
    moving_pairs,
    paper_workspace,
)

# -- the reference: coal on the world-frame shapes, one configuration at a time ----------------


def _vec3s(points):
    arr = np.array(points, dtype=np.float64).reshape(-1, 3)
    out = coal.StdVec_Vec3s()
    for p in arr:
        out.append(p)
    return out, arr


def _coal_geometry(shape):
    """(coal geometry, Transform3s) of a world-frame sphere / capsule / ellipsoid."""
    if isinstance(shape, Sphere):
        return coal.Sphere(shape.radius), coal.Transform3s(np.eye(3), shape.center)
    if isinstance(shape, Capsule):
        axis = shape.p1 - shape.p0
        z = axis / np.linalg.norm(axis)
        x = np.cross([1.0, 0, 0] if abs(z[0]) < 0.9 else [0, 1.0, 0], z)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(z, x), z])
        return coal.Capsule(shape.radius, shape.length), coal.Transform3s(R, (shape.p0 + shape.p1) / 2)
    if isinstance(shape, Ellipsoid):
        return coal.Ellipsoid(*shape.radii), coal.Transform3s(shape.rotation, shape.center)
    raise TypeError(type(shape))


def _collide(sa, sb) -> bool:
    """Whether two world-frame shapes overlap (strictly)."""
    if isinstance(sa, EllipticalCapsule):
        sa, sb = sb, sa
    if isinstance(sb, EllipticalCapsule):
        # capsule (segment S, radius r) vs E = ellipsoid ⊕ segment Z: they overlap iff the
        # parallelogram S ⊖ Z is closer than r to the ellipsoid at E's centre.
        assert isinstance(sa, (Capsule, Sphere))
        p0, p1, r = (sa.p0, sa.p1, sa.radius) if isinstance(sa, Capsule) else (sa.center, sa.center, sa.radius)
        h = sb.length / 2 * sb.rotation[:, 2]
        corners = [p0 - h, p0 + h, p1 - h, p1 + h]
        cube = np.array(list(itertools.product((-1e-7, 1e-7), repeat=3)))  # full-dimensional for qhull
        thin = [c + e for c in corners for e in cube]
        points, _keep = _vec3s(thin)  # keep both alive while the hull is used
        hull = coal.Convex.convexHull(points, False, None)
        ell = coal.Ellipsoid(sb.a, sb.b, sb.c)
        res = coal.DistanceResult()
        d = coal.distance(hull, coal.Transform3s(), ell, coal.Transform3s(sb.rotation, sb.center),
                          coal.DistanceRequest(), res)
        return d < r
    ga, ta = _coal_geometry(sa)
    gb, tb = _coal_geometry(sb)
    res = coal.DistanceResult()
    return coal.distance(ga, ta, gb, tb, coal.DistanceRequest(), res) < 0


def brute_force(robot, body, pairs, joints, tip, step_deg):
    """Feasible wrist grid cells and free-configuration count by a plain loop over the grid."""
    model, data = robot.model, robot.model.createData()
    lo = [math.degrees(robot.lower[model.joints[model.getJointId(j)].idx_q]) for j in joints]
    hi = [math.degrees(robot.upper[model.joints[model.getJointId(j)].idx_q]) for j in joints]
    grids = [np.arange(a, b + 1e-6, step_deg) for a, b in zip(lo, hi, strict=True)]
    idx = [model.joints[model.getJointId(j)].idx_q for j in joints]
    links = {l for p in pairs for l in p}
    cells, n_free = set(), 0
    for combo in itertools.product(*grids):
        q = robot.neutral()
        q[idx] = np.radians(combo)
        pin.framesForwardKinematics(model, data, q)
        world = {}
        for link in links:
            M = data.oMf[model.getFrameId(link)]
            world[link] = [s.transformed(M.rotation, M.translation) for s in body.shapes_of(link)]
        hit = any(_collide(sa, sb) for a, b in pairs for sa in world[a] for sb in world[b])
        if not hit:
            n_free += 1
            cells.add(tuple(np.rint(data.oMf[model.getFrameId(tip)].translation / GRID).astype(int)))
    return cells, n_free


@pytest.fixture(scope="module")
def humanoid(load_cached):
    return load_cached("paper-humanoid")


def _q(robot, degrees, side="right"):
    q = robot.neutral()
    for name, v in zip(arm_joint_names(side), degrees, strict=True):
        q[robot.model.joints[robot.model.getJointId(name)].idx_q] = math.radians(v)
    return q


# -- tests --------------------------------------------------------------------------------------


def test_grid_sizes_match_table_three(humanoid):
    values = joint_values(humanoid, arm_joint_names("right"), 5.0)
    assert [len(v) for v in values] == [45, 49, 37, 31]
    assert np.degrees(values[0][[0, -1]]).round(9).tolist() == [-40.0, 180.0]


@pytest.mark.parametrize("torso", ["elliptical", "circular"])
def test_forearm_through_torso_removed_arm_sideways_kept(humanoid, torso):
    """Upper arm out at 30°, elbow at 90° and rotated inwards: the forearm crosses the torso.
    The arm straight out sideways (abduction 90°) is free."""
    from elcaps.check.checker import Checker

    body = (elliptical_body() if torso == "elliptical" else circular_body()).with_pairs(arm_pairs("right"))
    checker = Checker(humanoid, body)
    through = _q(humanoid, [30, 0, 90, 90])
    sideways = _q(humanoid, [90, 0, 0, 0])
    d = {frozenset(p): v for p, v in zip(checker.pairs, checker.distances(through), strict=True)}
    assert d[frozenset(("body", "right_lower_arm"))] < 0
    assert d[frozenset(("body", "right_upper_arm"))] > 0  # only the forearm is in the torso
    assert checker.in_collision(through)
    assert not checker.in_collision(sideways)
    # and so the workspace (10° grid: both are grid points): one removed, the other kept
    res = paper_workspace(step_deg=10.0, torso=torso, robot=humanoid)
    ws = res.bodies[torso]

    def flat(deg):
        sub = [int(np.argmin(np.abs(np.degrees(v) - x))) for v, x in zip(res.values, deg, strict=True)]
        assert all(abs(np.degrees(v[i]) - x) < 1e-9 for v, i, x in zip(res.values, sub, deg, strict=True))
        return np.ravel_multi_index(sub, [len(v) for v in res.values])

    assert not ws.free[flat([30, 0, 90, 90])]
    assert ws.free[flat([90, 0, 0, 0])]
    data = humanoid.model.createData()
    pin.framesForwardKinematics(humanoid.model, data, sideways)
    cell = np.rint(data.oMf[humanoid.model.getFrameId("right_wrist")].translation / GRID).astype(int)
    assert (ws.points == cell).all(axis=1).any()


@pytest.mark.parametrize("step", [30.0, 20.0])
def test_circular_never_more_points(humanoid, step):
    res = paper_workspace(step_deg=step, robot=humanoid)
    pts = res.points()
    assert pts["circular"] <= pts["elliptical"]
    assert res.bodies["circular"].n_free <= res.bodies["elliptical"].n_free
    assert res.reduction_percent() == pytest.approx(100 * (pts["elliptical"] - pts["circular"]) / pts["elliptical"])


@pytest.mark.parametrize("torso", ["elliptical", "circular"])
def test_coarse_count_matches_brute_force(humanoid, torso):
    step = 30.0
    body = elliptical_body() if torso == "elliptical" else circular_body()
    pairs = arm_pairs("right")
    cells, n_free = brute_force(humanoid, body, pairs, arm_joint_names("right"), "right_wrist", step)
    res = paper_workspace(step_deg=step, torso=torso, robot=humanoid)
    got = res.bodies[torso]
    assert got.n_free == n_free
    assert {tuple(c) for c in got.points.tolist()} == cells


def test_left_arm_mirrors_right_arm(humanoid):
    right = paper_workspace(step_deg=30.0, side="right", robot=humanoid)
    left = paper_workspace(step_deg=30.0, side="left", robot=humanoid)
    assert left.points() == right.points()
    for name in ("elliptical", "circular"):
        mirrored = right.bodies[name].points * np.array([1, -1, 1])
        assert {tuple(c) for c in mirrored.tolist()} == {tuple(c) for c in left.bodies[name].points.tolist()}


def test_moving_pairs_are_the_arm_pairs(humanoid):
    body = elliptical_body()
    assert set(moving_pairs(humanoid, body.pairs, arm_joint_names("right"))) == set(arm_pairs("right"))


def test_moving_pairs_drop_rigid_and_static_pairs(humanoid):
    arm = arm_joint_names("right")
    pairs = [("body", "left_upper_arm"), ("right_upper_arm", "right_lower_arm"), ("body", "right_upper_arm")]
    assert moving_pairs(humanoid, pairs, arm) == pairs[1:]
    # without the elbow, upper and lower arm move together: their pair never changes
    assert moving_pairs(humanoid, pairs, arm[:3]) == pairs[2:]


def test_circular_variant_only_given_links():
    body = elliptical_body()
    assert circular_variant(body, ["head"]).shapes_of("body")[0].kind == "elliptical_capsule"
    assert circular_variant(body, ["body"]).shapes_of("body")[0].kind == "capsule"


def test_circular_variant_of_paper_body_is_circular_body():
    a = circular_variant(elliptical_body())
    b = circular_body()
    for sa, sb in zip(a.shapes, b.shapes, strict=True):
        assert sa.link == sb.link
        da, db = sa.shape.to_dict(), sb.shape.to_dict()
        assert da.keys() == db.keys()
        assert da["shape"] == db["shape"]
        for k in da.keys() - {"shape"}:
            assert np.allclose(da[k], db[k], atol=1e-12), (sa.link, k)


def test_generic_arm_matches_paper_entry(humanoid):
    """arm_workspace with explicit inputs equals paper_workspace (same pipeline, other entry)."""
    res = paper_workspace(step_deg=45.0, torso="elliptical", robot=humanoid)
    res2 = arm_workspace(humanoid, {"m": elliptical_body()}, arm_joint_names("right"), "right_wrist",
                         step_deg=45.0)
    assert res2.points()["m"] == res.points()["elliptical"]


def test_bad_input(humanoid):
    with pytest.raises(InvalidValueError):
        joint_values(humanoid, arm_joint_names("right"), 0.0)
    with pytest.raises(ElcapsError):
        joint_values(humanoid, ["no_such_joint"], 5.0)
    with pytest.raises(ElcapsError):
        arm_workspace(humanoid, {"m": elliptical_body()}, arm_joint_names("right"), "no_such_frame")
    with pytest.raises(InvalidValueError):
        paper_workspace(step_deg=30.0, torso="square", robot=humanoid)


def test_cli_json(tmp_path, capsys):
    from elcaps.cli.main import main

    rc = main(["workspace", "--step", "45", "--json", "--out", str(tmp_path)])
    assert rc == 0
    doc = json.loads(capsys.readouterr().out)
    assert doc["step_deg"] == 45.0
    assert set(doc["points"]) == {"elliptical", "circular"}
    e, c = doc["points"]["elliptical"], doc["points"]["circular"]
    assert doc["reduction_percent"] == pytest.approx(100 * (e - c) / e)
    assert sorted(p.name for p in tmp_path.glob("*.png")) == [
        "workspace_circular.png", "workspace_difference.png", "workspace_elliptical.png"]


def test_cli_bad_torso(capsys):
    from elcaps.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(["workspace", "--torso", "square"])
    assert exc.value.code == 2
    assert main(["workspace", "--set", "body_width=0.5"]) == 2  # eq. (1) violated: one line, exit 2
    assert "eq. 1" in capsys.readouterr().err
