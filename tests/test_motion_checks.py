"""The limit check refuses trajectories that leave the workspace, break a joint limit, or collide the arms."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from skills.motion import LimitViolation, planner_for
from world.types import HOME_Q, JointTrajectory


@pytest.fixture(scope="module")
def mp():
    return planner_for()


def linear_traj(q0, q1, duration_s=2.0, dt_s=0.004):
    """A smooth (cosine) joint move, no planner involved."""
    t = np.arange(int(round(duration_s / dt_s)) + 1) * dt_s
    s = 0.5 - 0.5 * np.cos(np.pi * t / duration_s)
    sd = 0.5 * np.pi / duration_s * np.sin(np.pi * t / duration_s)
    q = q0 + s[:, None] * (q1 - q0)
    qd = sd[:, None] * (q1 - q0)
    return JointTrajectory(t, q, qd)


def test_a_harmless_move_passes_and_gets_its_fingerprint(mp):
    q1 = HOME_Q.copy()
    q1[0] += 0.1
    tr = mp.check(linear_traj(HOME_Q, q1))
    assert tr.is_checked and tr.checked_fingerprint == tr.fingerprint()


def test_edited_trajectory_is_no_longer_checked(mp):
    q1 = HOME_Q.copy()
    q1[0] += 0.1
    tr = mp.check(linear_traj(HOME_Q, q1))
    q = tr.q.copy()
    q[10, 3] += 0.5
    assert not dataclasses.replace(tr, q=q).is_checked


def test_refuses_leaving_the_workspace(mp):
    q1 = HOME_Q.copy()
    q1[2] += 0.9  # left elbow roll: the TCP swings back to x = 0.08 m, behind the box's x >= 0.12
    with pytest.raises(LimitViolation, match="workspace limit violated at sample") as ei:
        mp.check(linear_traj(HOME_Q, q1))
    assert ei.value.kind == "workspace" and ei.value.name == "left_tcp x" and ei.value.limit == 0.12


def test_refuses_a_joint_limit(mp):
    q1 = HOME_Q.copy()
    q1[3] = mp.limits[3, 1] + 0.05  # yumi_joint_3_l beyond its upper limit
    with pytest.raises(LimitViolation, match="joint_position .* yumi_joint_3_l") as ei:
        mp.check(linear_traj(HOME_Q, q1, duration_s=3.0))
    assert ei.value.limit == pytest.approx(mp.limits[3, 1])


def test_refuses_a_velocity_limit(mp):
    q1 = HOME_Q.copy()
    q1[8] += 0.6  # right joint 2 in 0.25 s: peak 3.8 rad/s > 3.14
    with pytest.raises(LimitViolation, match="joint_velocity .* yumi_joint_2_r"):
        mp.check(linear_traj(HOME_Q, q1, duration_s=0.25))


def test_refuses_a_jump_hidden_behind_small_qd(mp):
    tr = linear_traj(HOME_Q, HOME_Q, duration_s=1.0)
    q = tr.q.copy()
    q[100:, 4] += 0.2  # a 0.2 rad step in one sample, qd says 0
    with pytest.raises(LimitViolation, match="joint_velocity"):
        mp.check(JointTrajectory(tr.t_s, q, tr.qd))


def test_refuses_arm_collision(mp):
    q_zero = np.zeros(14)  # kinematic zero: the two flanges 11 mm apart, grippers interpenetrate
    assert mp.min_distance(q_zero) < 0
    with pytest.raises(LimitViolation, match="collision limit violated") as ei:
        mp.check(linear_traj(HOME_Q, q_zero, duration_s=4.0), check_workspace=False)
    assert ei.value.kind == "collision" and ei.value.value < mp.checker.collision_margin_m
    # the first colliding sample is reported, not the last: the one before it is still clear
    assert ei.value.sample > 0


def test_planner_refuses_a_colliding_joint_goal(mp):
    with pytest.raises(LimitViolation, match="collision"):
        mp.plan_joint(np.zeros(14), HOME_Q, check_workspace=False)


def test_refuses_bad_shapes(mp):
    with pytest.raises(LimitViolation, match="shape"):
        mp.check(JointTrajectory(np.array([0.0, 0.1]), np.zeros((2, 7)), np.zeros((2, 7))))


def test_collision_certificate_catches_a_short_collision_between_the_coarse_samples(mp):
    """A 20-sample dip into a collision between two of the 17 evenly spaced first samples is still found."""
    n = 1001
    t = np.arange(n) * 0.004
    bump = np.clip(1.0 - np.abs(np.arange(n) - 100) / 10.0, 0.0, 1.0)  # 1 at sample 100, 0 outside 90..110
    q = HOME_Q + bump[:, None] * (np.zeros(14) - HOME_Q)
    assert mp.min_distance(q[100]) < 0 and not np.isin(np.arange(90, 111), np.linspace(0, n - 1, 17).astype(int)).any()
    with pytest.raises(LimitViolation, match="collision") as ei:
        mp.checker._collisions(t, q)
    assert 90 < ei.value.sample < 110
    assert mp.min_distance(q[ei.value.sample]) < mp.checker.collision_margin_m


def test_collision_certificate_agrees_with_every_sample(mp):
    """On planned motions that pass, the exact distance at every sample clears the margin (brute force)."""
    from skills.motion import FULL_SPEED, Waypoint, grasp_sequence
    for x, y in ((0.40, 0.10), (0.50, 0.20)):
        gl, gr = grasp_sequence(x, y, 0.045, 0.8 * np.pi), grasp_sequence(x, -y, 0.045, -0.8 * np.pi)
        tr = mp.plan_cartesian([Waypoint(gl["approach"], gr["approach"], FULL_SPEED),
                                Waypoint(gl["grasp"], gr["grasp"], FULL_SPEED)], HOME_Q)
        d, _ = mp.collisions.min_distance(tr.q)
        assert d.min() >= mp.checker.collision_margin_m


def test_collision_certificate_ends_when_the_slack_is_below_a_millimetre(mp):
    """Two arms resting 0.4 mm outside the margin while one joint moves: every open interval gets new samples until
    each is certified (the ratio span / 1 mm once rounded to one sample, which added none: an endless loop)."""
    import copy
    import threading

    m = mp.checker.collision_margin_m

    class Near:
        pair_names = (("a", "b"),)

        def distances(self, q, cols=None):
            return np.full((len(q), 1), m + 0.0004)

    chk = copy.copy(mp.checker)
    chk.collisions, chk.pair_reach = Near(), np.ones((1, 14))
    n = 1001
    q = np.tile(HOME_Q, (n, 1))
    q[:, 0] += np.linspace(0.0, 0.0144, n)  # span between the 17 first samples: 0.9 mm > slack 0.8 mm, < 1 mm
    done = threading.Event()
    th = threading.Thread(target=lambda: (chk._collisions(np.arange(n) * 0.004, q), done.set()), daemon=True)
    th.start()
    th.join(20.0)
    assert done.is_set()


def test_a_crawling_timing_is_refused_not_executed():
    """TOPP-RA once timed a 0.6 m fling stroke at 1 m/s as 947 s (towel seed 4); every limit holds on such a
    trajectory, so the timing itself is checked against what the limits allow."""
    from types import SimpleNamespace

    from skills.motion import FULL_SPEED, PlanRefused
    from skills.motion.timing import _check_stall

    q0 = np.asarray(HOME_Q, float)
    q1 = q0.copy()
    q1[0] += 0.5  # 0.5 rad on one joint
    knots = [np.vstack([q0, q1])]
    fk = SimpleNamespace(tcp=lambda q: {"left": np.tile(np.eye(4), (len(q), 1, 1))})  # the TCP does not move
    vmax = np.full(14, 1.0)
    seg = np.zeros(10, int)
    _check_stall(fk, knots, np.full(10, 0.06), seg, [FULL_SPEED], [("left",)], vmax)  # 0.6 s: fine
    with pytest.raises(PlanRefused, match="stalls"):
        _check_stall(fk, knots, np.full(10, 2.0), seg, [FULL_SPEED], [("left",)], vmax)  # 20 s for 0.5 rad
