"""``in_collision``'s pair order (``elcaps.check.order.greedy_cover``) and its lead pair, posed in its
root joint's frame.

References: an exhaustive search over every order of small random cover problems (the greedy rule
for min-sum set cover is within a factor 4 of the optimum, Feige, Lovász and Tetali 2004), the
plan's own joint tree for the lead joints, and the checker's ``distances`` (``< 0``) for the
verdicts, on seeded random configurations of Talos, Panda and solo12 (by URDF path), fitted bodies
and the shipped Talos model (thousands of shape pairs: the single call's fresh-scratch path).
"""

from __future__ import annotations

import dataclasses
import itertools
import sys
from pathlib import Path

import numpy as np
import pytest

from elcaps.body import BodyModel
from elcaps.check.checker import Checker
from elcaps.check.kernels import FIRST_GENERAL, FIRST_ROUND, ONE_PASS_SHARE
from elcaps.check.order import greedy_cover
from elcaps.fitting import fit
from elcaps.robot.files import shipped_model_path

SOLO12 = next((Path(p) / "cmeel.prefix/share/example-robot-data/robots/solo_description/robots/solo12.urdf"
               for p in sys.path
               if (Path(p) / "cmeel.prefix/share/example-robot-data/robots/solo_description").is_dir()),
              Path("solo12.urdf"))


def _first_hits(hit: np.ndarray, order) -> float:
    """Mean over the rows of ``hit (N, K)`` of the number of columns tested, in ``order``, up to and
    with the first ``True`` (all K when there is none)."""
    cols = hit[:, list(order)]
    found = cols.any(axis=1)
    return float(np.where(found, cols.argmax(axis=1) + 1, cols.shape[1]).mean())


@pytest.mark.parametrize("seed", range(40))
def test_greedy_cover_is_greedy_and_near_optimal(seed):
    rng = np.random.default_rng(seed)
    n, k = int(rng.integers(1, 30)), int(rng.integers(1, 7))
    hit = rng.random((n, k)) < rng.uniform(0.05, 0.7)
    near = rng.random(k)
    order = greedy_cover(hit, near)
    assert sorted(order.tolist()) == list(range(k))
    left, chosen = np.ones(n, dtype=bool), np.zeros(k, dtype=bool)
    for c in order:  # while some column covers an uncovered row, each pick covers the most of them
        counts = np.where(chosen, -1, hit[left].sum(axis=0))
        if counts.max() <= 0:
            break
        assert counts[c] == counts.max()
        chosen[c] = True
        left &= ~hit[:, c]
    best = min(_first_hits(hit, p) for p in itertools.permutations(range(k)))
    assert _first_hits(hit, order) <= 4 * best + 1e-12


def _bodies(request, name):
    robot = request.getfixturevalue("load_cached")(str(SOLO12) if name == "solo12" else name)
    return robot, fit(robot, shapes="capsule" if name != "panda" else "auto", max_overshoot=None, max_shapes=1)


@pytest.mark.parametrize("name", ["talos", "panda", "solo12"])
def test_lead_pair_frame_and_verdicts(request, name):
    """The lead joints are exactly the joints below the root on the way to the lead pair's two shapes,
    fewer than the first pairs pose; ``in_collision`` agrees with ``distances < 0`` in batches, single
    calls and the query object, on bodies whose lead pair collides in some configurations only."""
    robot, body = _bodies(request, name)
    plan = Checker(robot, body).plan
    first, parent, shape_joint = plan.first, plan.kin.parent, plan.shapes.joint
    on, root, k, n = (int(x) for x in first.lead[:4])
    want = np.zeros(len(parent), dtype=bool)
    for s in (plan.collision_pairs.a[k], plan.collision_pairs.b[k]):
        j = int(shape_joint[s])
        while j > root:
            want[j] = True
            j = int(parent[j])
    assert j == root or root == -1
    np.testing.assert_array_equal(first.lead[4:], np.flatnonzero(want))
    assert n == want.sum()
    # the first stage's joints: the first pairs' (with their ancestors), or every joint where those are
    # at least ONE_PASS_SHARE of them (then first.joint is empty and in_collision scans in one pass)
    need = np.zeros(len(parent), dtype=bool)
    sp = plan.collision_pairs
    n_round = plan.n_round
    for kk in [*range(min(FIRST_ROUND, n_round)), *range(n_round, min(n_round + FIRST_GENERAL, len(sp.a)))]:
        for s in (sp.a[kk], sp.b[kk]):
            j = int(shape_joint[s])
            while j >= 0:
                need[j] = True
                j = int(parent[j])
    one_pass = need.sum() >= ONE_PASS_SHARE * len(parent)
    assert len(first.joint) == (0 if one_pass else len(parent))
    if not one_pass:
        np.testing.assert_array_equal(first.joint, need)
    assert on == int(want.sum() < (len(parent) if one_pass else need.sum()))
    Q = robot.random_configurations(600, seed=31)
    for scale_pairs in (body.pairs, body.pairs[: max(1, len(body.pairs) // 3)]):
        checker = Checker(robot, dataclasses.replace(body, pairs=scale_pairs))
        d = checker.distances(Q)
        want_hit = (d < 0).any(axis=1)
        np.testing.assert_array_equal(checker.in_collision(Q), want_hit)
        query = checker.query()
        for i in range(0, len(Q), 37):
            assert checker.in_collision(Q[i]) == want_hit[i]
            assert query.in_collision(Q[i]) == want_hit[i]


def test_lead_pair_sometimes_clear(load_cached):
    """A Talos body without the pairs that overlap nearly always, so that its lead pair is clear in
    part of the sample: the world-frame scan that follows decides those configurations."""
    robot = load_cached("talos")
    body = fit(robot, shapes="capsule", max_overshoot=None, max_shapes=1)
    rate = (Checker(robot, body).distances(robot.random_configurations(300, seed=34)) < 0).mean(axis=0)
    body = dataclasses.replace(body, pairs=[p for p, r in zip(body.pairs, rate, strict=True) if r < 0.9])
    checker = Checker(robot, body)
    assert checker.plan.first.lead[0] == 1  # the lead stage runs
    Q = robot.random_configurations(800, seed=32)
    d = checker.distances(Q)
    lead = int(checker.plan.first.lead[2])
    column = d[:, int(checker.plan.collision_pairs.pair[lead])]
    assert 0 < (column < 0).sum() < len(Q) - 100, "the lead pair should be clear in part of the sample"
    np.testing.assert_array_equal(checker.in_collision(Q), (d < 0).any(axis=1))
    for i in range(0, len(Q), 53):
        assert checker.in_collision(Q[i]) == (d[i] < 0).any()


def test_large_model_single_calls(load_cached):
    """The shipped Talos model (6,702 shape pairs, the single call's lead pair on the blob and its scan
    on a fresh scratch): single calls and the batch agree with ``distances < 0``, colliding and free."""
    robot = load_cached("talos")
    checker = Checker(robot, BodyModel.load(shipped_model_path("talos")))
    assert checker.plan.n_shape_pairs >= 1000
    Q = np.vstack([robot.random_configurations(40, seed=33), robot.reference_configuration("half_sitting")])
    want = (checker.distances(Q) < 0).any(axis=1)
    assert not want[-1] and want[:-1].any()
    np.testing.assert_array_equal(checker.in_collision(Q), want)
    for i in range(len(Q)):
        assert checker.in_collision(Q[i]) == want[i]
