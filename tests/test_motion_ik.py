"""IK properties: FK(IK(x)) = x on reachable targets, unreachable targets raise IKError, idle arms stay put."""

from __future__ import annotations

import numpy as np
import pytest

from skills.motion import IKError, PlanRefused, planner_for
from skills.motion.ik import pose_error
from world.types import HOME_Q, arm_slice


@pytest.fixture(scope="module")
def mp():
    return planner_for()


def _reachable_configs(mp, n, seed=0, sigma=0.3):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        q = np.clip(HOME_Q + rng.normal(0.0, sigma, 14), mp.limits[:, 0], mp.limits[:, 1])
        if mp.min_distance(q) > 0.02:
            out.append(q)
    return out


@pytest.mark.parametrize("arms", [("left",), ("right",), ("left", "right")])
def test_fk_of_ik_is_the_target(mp, arms):
    for q_true in _reachable_configs(mp, 8, seed=10 * len(arms) + (arms[0] == "right")):
        T = mp.fk(q_true)
        targets = {a: T[a] for a in arms}
        res = mp.ik(targets, HOME_Q)
        T_sol = mp.fk(res.q)
        for a in arms:
            ep, eo = pose_error(T_sol[a], targets[a])
            assert ep <= 1e-3 and eo <= 0.01, (a, ep, eo)
        for a in set(("left", "right")) - set(arms):
            np.testing.assert_array_equal(res.q[arm_slice(a)], HOME_Q[arm_slice(a)])
        assert np.all(res.q >= mp.limits[:, 0] - 1e-9) and np.all(res.q <= mp.limits[:, 1] + 1e-9)


def test_batch_fk_matches_placo_fk(mp):
    for q in _reachable_configs(mp, 5, seed=3, sigma=1.0):
        Tb = mp.batch_fk.tcp(q[None])
        Tp = mp.ik_solver.fk(q)
        for a in ("left", "right"):
            np.testing.assert_allclose(Tb[a][0], Tp[a], atol=1e-9)


def test_unreachable_target_raises_ik_error_with_residual(mp):
    T = mp.fk(HOME_Q)["left"].copy()
    T[:3, 3] = [1.2, 0.3, 0.1]  # 1.2 m in front of the body: beyond the arm's 0.56 m reach
    with pytest.raises(IKError, match=r"IK did not converge: left TCP at \[1.2, 0.3, 0.1\]") as ei:
        mp.ik({"left": T}, HOME_Q)
    assert ei.value.residual["left"][0] > 0.3
    assert ei.value.target["left"] is T or np.allclose(ei.value.target["left"], T)


def test_unreachable_orientation_raises(mp):
    T = mp.fk(HOME_Q)["right"].copy()
    T[:3, 3] = [0.15, -0.2, 0.05]  # low, close to the body, and pointing up: not reachable
    T[:3, :3] = np.diag([1.0, -1.0, -1.0]) @ np.diag([1.0, -1.0, -1.0])
    with pytest.raises(IKError):
        mp.ik({"right": T}, HOME_Q)


def test_bad_target_is_refused_with_a_clear_message(mp):
    with pytest.raises(PlanRefused, match="4x4 rigid transform"):
        mp.ik({"left": np.ones((4, 4))}, HOME_Q)
    with pytest.raises(PlanRefused, match="unknown arm"):
        mp.ik({"middle": np.eye(4)}, HOME_Q)


def test_ik_avoids_arm_collision(mp):
    """TCP targets 2 cm apart: the plain IK solution interpenetrates the grippers; with avoidance the solver keeps
    the arms apart and reports how far it stayed from the target (IKError), never the colliding pose."""
    T = mp.fk(HOME_Q)
    tl, tr = T["left"].copy(), T["right"].copy()
    tl[:3, 3] = [0.42, 0.01, 0.12]
    tr[:3, 3] = [0.42, -0.01, 0.12]
    plain = mp.ik({"left": tl, "right": tr}, HOME_Q, avoid_collisions=False)
    assert mp.min_distance(plain.q) < 0.0
    with pytest.raises(IKError, match="self-colliding") as ei:
        mp.ik({"left": tl, "right": tr}, HOME_Q)
    assert ei.value.residual["left"][0] > 0.01  # stopped short, arms apart
    tl[1, 3], tr[1, 3] = 0.07, -0.07  # 14 cm apart: reachable without contact
    res = mp.ik({"left": tl, "right": tr}, HOME_Q)
    assert mp.min_distance(res.q) > 0.01
