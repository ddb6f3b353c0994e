"""Cartesian and joint plans: TOPP-RA timing starts/ends at rest at the waypoints and respects every limit."""

from __future__ import annotations

import numpy as np
import pytest

from skills.motion import (FULL_SPEED, HALF_SPEED, MOVE_CLOTH_SPEED, STRETCH_SPEED, PlanRefused, Waypoint,
                           grasp_sequence, planner_for)
from skills.motion.ik import pose_error
from skills.motion.poses import lifted
from world.types import HOME_Q


@pytest.fixture(scope="module")
def mp():
    return planner_for()


def primitive(x=0.45, y=0.15, yaw=0.9 * np.pi):
    """A two-arm pick-lift-place (6 waypoints) like the benchmark's."""
    gl, gr = grasp_sequence(x, y, 0.045, yaw), grasp_sequence(x, -y, 0.045, -yaw)
    place_l, place_r = lifted(gl["grasp"], 0.12), lifted(gr["grasp"], 0.12)
    place_l[0, 3] -= 0.12
    place_r[0, 3] -= 0.12
    return [Waypoint(gl["approach"], gr["approach"], FULL_SPEED, "approach"),
            Waypoint(gl["tilt"], gr["tilt"], HALF_SPEED, "tilt"),
            Waypoint(gl["grasp"], gr["grasp"], HALF_SPEED, "push"),
            Waypoint(lifted(gl["grasp"], 0.12), lifted(gr["grasp"], 0.12), MOVE_CLOTH_SPEED, "lift"),
            Waypoint(place_l, place_r, MOVE_CLOTH_SPEED, "carry"),
            Waypoint(lifted(place_l, -0.08), None, STRETCH_SPEED, "lower left only")]


@pytest.fixture(scope="module")
def planned(mp):
    segs = primitive()
    return segs, mp.plan_cartesian_detailed(segs, HOME_Q, label="test")


def tcp_speeds(mp, q, qd):
    h = 1e-6
    T0, T1 = mp.batch_fk.tcp(q), mp.batch_fk.tcp(q + h * qd)
    return {a: np.linalg.norm(T1[a][:, :3, 3] - T0[a][:, :3, 3], axis=1) / h for a in T0}


def test_trajectory_is_checked_and_sampled_at_dt(mp, planned):
    _, pm = planned
    tr = pm.trajectory
    assert tr.is_checked and tr.label == "test"
    np.testing.assert_allclose(np.diff(tr.t_s), mp.dt_s, atol=1e-12)
    assert tr.q.shape == tr.qd.shape == (len(tr.t_s), 14)


def test_rest_at_start_end_and_every_waypoint(mp, planned):
    segs, pm = planned
    tr = pm.trajectory
    np.testing.assert_allclose(tr.q[0], HOME_Q, atol=1e-12)
    assert len(pm.waypoint_samples) == len(segs) + 1
    for k, idx in enumerate(pm.waypoint_samples):
        assert np.abs(tr.qd[idx]).max() == 0.0
        if k == 0:
            continue
        T = mp.fk(tr.q[idx])
        for arm, target in segs[k - 1].targets().items():
            ep, eo = pose_error(T[arm], target)
            assert ep < 1e-3 and eo < 0.01, (k, arm, ep, eo)
    # just before/after a waypoint the robot is slow (it stops there, it does not jump)
    for idx in pm.waypoint_samples[1:-1]:
        assert np.abs(tr.qd[idx - 1]).max() < 0.2 and np.abs(tr.qd[idx + 1]).max() < 0.2


def test_joint_limits_and_velocities_at_every_sample(mp, planned):
    tr = planned[1].trajectory
    assert np.all(tr.q >= mp.limits[:, 0]) and np.all(tr.q <= mp.limits[:, 1])
    assert np.all(np.abs(tr.qd) <= mp.vmax)
    qdd = np.diff(tr.qd, axis=0) / mp.dt_s
    assert np.all(np.abs(qdd) <= mp.amax)  # timed with 0.85 x: TOPP-RA meets its limits at grid points only


def test_tcp_speed_limit_holds_at_the_samples(mp, planned):
    segs, pm = planned
    tr = pm.trajectory
    v = tcp_speeds(mp, tr.q, tr.qd)
    for k, (a, b) in enumerate(zip(pm.waypoint_samples[:-1], pm.waypoint_samples[1:])):
        for arm in segs[k].targets():
            assert v[arm][a:b + 1].max() <= segs[k].speed.linear_mps * 1.001, (k, arm)
        # the slow segments are actually slow, the fast one uses its speed
    assert v["left"][pm.waypoint_samples[0]:pm.waypoint_samples[1]].max() > 0.2
    idle = slice(pm.waypoint_samples[5], pm.waypoint_samples[6] + 1)
    assert np.abs(tr.qd[idle, 7:]).max() == 0.0  # the right arm holds during the left-only segment


def test_tcp_follows_straight_lines(mp, planned):
    segs, pm = planned
    tr = pm.trajectory
    T = mp.batch_fk.tcp(tr.q)
    start = mp.fk(HOME_Q)
    for k, (a, b) in enumerate(zip(pm.waypoint_samples[:-1], pm.waypoint_samples[1:])):
        for arm, goal in segs[k].targets().items():
            p0, p1 = T[arm][a, :3, 3], goal[:3, 3]
            d = p1 - p0
            pts = T[arm][a:b + 1, :3, 3]
            lam = np.clip((pts - p0) @ d / max(d @ d, 1e-12), 0, 1)
            dev = np.linalg.norm(pts - (p0 + lam[:, None] * d), axis=1)
            assert dev.max() < 0.004, (k, arm, dev.max())
    assert start is not None


def test_plan_joint_goes_home(mp, planned):
    q_end = planned[1].trajectory.q[-1]
    tr = mp.plan_joint(HOME_Q, q_end, speed=FULL_SPEED)
    assert tr.is_checked
    np.testing.assert_allclose(tr.q[-1], HOME_Q, atol=1e-12)
    assert np.abs(tr.qd[0]).max() == 0 and np.abs(tr.qd[-1]).max() == 0


def test_other_dt(mp):
    from skills.motion import MotionPlanner
    tr = MotionPlanner(dt_s=0.01).plan_cartesian(primitive()[:2], HOME_Q)
    np.testing.assert_allclose(np.diff(tr.t_s), 0.01, atol=1e-12)


def test_bad_requests_are_refused(mp):
    with pytest.raises(PlanRefused, match="no segments"):
        mp.plan_cartesian([], HOME_Q)
    with pytest.raises(PlanRefused, match="14 finite values"):
        mp.plan_cartesian(primitive(), HOME_Q[:7])
    with pytest.raises(PlanRefused, match="no target"):
        mp.plan_cartesian([Waypoint()], HOME_Q)
    with pytest.raises(PlanRefused, match="nothing to plan"):
        mp.plan_joint(HOME_Q, HOME_Q)


def random_primitive(rng):
    x, y = rng.uniform(0.35, 0.55), rng.uniform(0.08, 0.25)
    yaw = rng.uniform(0.6, 1.0) * np.pi * rng.choice([-1, 1])
    gl, gr = grasp_sequence(x, y, 0.045, yaw), grasp_sequence(x, -y, 0.045, -yaw)
    up_l, up_r = lifted(gl["grasp"], 0.1), lifted(gr["grasp"], 0.1)
    return [Waypoint(gl["approach"], gr["approach"], FULL_SPEED), Waypoint(gl["grasp"], gr["grasp"], HALF_SPEED),
            Waypoint(up_l, up_r, MOVE_CLOTH_SPEED)]


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_random_primitives_respect_every_limit(mp, seed):
    segs = random_primitive(np.random.default_rng(seed))
    pm = mp.plan_cartesian_detailed(segs, HOME_Q)
    tr = pm.trajectory
    assert np.all(np.abs(tr.qd) <= mp.vmax)
    assert np.all(np.abs(np.diff(tr.qd, axis=0)) / mp.dt_s <= mp.amax)
    v = tcp_speeds(mp, tr.q, tr.qd)
    for k, (a, b) in enumerate(zip(pm.waypoint_samples[:-1], pm.waypoint_samples[1:])):
        for arm in ("left", "right"):
            assert v[arm][a:b + 1].max() <= segs[k].speed.linear_mps * 1.001


def test_accelerations_stay_near_the_timing_margin(mp):
    """TOPP-RA holds the acceleration limit (timed at ACCEL_TIMING_SAFETY x) at its grid points only; on a fine
    enough grid the samples between them stay within 0.03 of it (at the old 8 points per radian, seed 8's primitive
    reached 0.897 x; 0.99 x over the planning bench's 60)."""
    from skills.motion.speeds import ACCEL_TIMING_SAFETY

    worst = []
    for segs in [primitive()] + [random_primitive(np.random.default_rng(s)) for s in range(1, 9)]:
        tr = mp.plan_cartesian_detailed(segs, HOME_Q).trajectory
        worst.append(float((np.abs(np.diff(tr.qd, axis=0)) / mp.dt_s / mp.amax).max()))
    assert max(worst) <= ACCEL_TIMING_SAFETY + 0.03, worst


def test_a_colliding_fast_plan_is_replanned_collision_free(mp):
    """Retreating close to the body folds the left wrist onto its shoulder (link_6 vs link_1) with the fast IK; the
    planner re-plans with PlaCo's collision constraint and the result passes the check."""
    from skills.motion import LimitViolation

    def pose(x, y, z, yaw):
        from skills.motion import planar_pose
        return planar_pose(x, y, z, yaw)

    yaw = 0.9 * np.pi
    segs = [Waypoint(pose(0.36, 0.149, 0.085, yaw), pose(0.36, -0.149, 0.085, -yaw), FULL_SPEED),
            Waypoint(pose(0.224, 0.164, 0.151, yaw), pose(0.224, -0.164, 0.151, -yaw), MOVE_CLOTH_SPEED),
            Waypoint(pose(0.224, 0.164, 0.201, yaw), pose(0.224, -0.164, 0.201, -yaw), FULL_SPEED)]
    try:
        mp._plan_cartesian(segs, HOME_Q, "", collisions=set())
        fast_collides = False
    except LimitViolation as e:
        fast_collides = e.kind == "collision"
    tr = mp.plan_cartesian(segs, HOME_Q)
    assert tr.is_checked
    d, _ = mp.collisions.min_distance(tr.q[::10])
    assert d.min() >= mp.checker.collision_margin_m
    if not fast_collides:
        pytest.skip("this geometry no longer collides on the fast path; the re-plan was not exercised")
