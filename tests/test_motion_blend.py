"""Blended waypoints (ABB zones): the robot passes a corner on a curve within the zone, without stopping, and every
limit still holds; waypoints without a zone stop as before."""

from __future__ import annotations

import numpy as np
import pytest

from skills.motion import FLING_SPEED, FULL_SPEED, MOVE_CLOTH_SPEED, PlanRefused, Waypoint, planner_for
from skills.motion.planner import blend_corners
from skills.geometry import top_down

Y = 0.2
STROKES = [(0.67, 0.59, 1.5), (0.52, 0.38, 1.1), (0.30, 0.07, 0.4)]  # the fling's (x, z, pitch), capped in the box


@pytest.fixture(scope="module")
def mp():
    return planner_for()


@pytest.fixture(scope="module")
def q0(mp):
    from world.types import HOME_Q

    return mp.ik({"left": top_down(0.5, Y, 0.5, np.pi, 0.2), "right": top_down(0.5, -Y, 0.5, np.pi, 0.2)}, HOME_Q).q


def strokes(zone, speed=FLING_SPEED):
    return [Waypoint(top_down(x, Y, z, np.pi, b), top_down(x, -Y, z, np.pi, b), speed, f"s{i}", zone_m=zone)
            for i, (x, z, b) in enumerate(STROKES)]


@pytest.fixture(scope="module")
def plans(mp, q0):
    return {zone: mp.plan_cartesian_detailed(strokes(zone), q0) for zone in (0.0, 0.05)}


def polyline_deviation(p, corners):
    """Largest distance of the points p (N, 3) from the polyline through corners (M, 3)."""
    best = np.full(len(p), np.inf)
    for a, b in zip(corners[:-1], corners[1:]):
        t = np.clip((p - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(p - (a + t[:, None] * (b - a)), axis=1))
    return best


def test_a_blended_corner_is_passed_moving_and_an_unblended_one_at_rest(mp, q0, plans):
    for zone, pm in plans.items():
        tr, wp = pm.trajectory, pm.waypoint_samples
        np.testing.assert_allclose(tr.q[0], q0, atol=1e-12)  # starts where the robot is ...
        end = mp.fk(tr.q[-1])["left"]
        x, z, b = STROKES[-1]
        assert np.linalg.norm(end[:3, 3] - [x, Y, z]) < 1e-3  # ... and ends on the last waypoint
        assert len(wp) == len(STROKES) + 1
        assert np.abs(tr.qd[wp[0]]).max() == 0.0 and np.abs(tr.qd[wp[-1]]).max() == 0.0
        inner = [float(np.abs(tr.qd[i]).max()) for i in wp[1:-1]]
        if zone:
            assert min(inner) > 0.1, inner  # rad/s: still moving at both corners
        else:
            assert max(inner) == 0.0


def test_the_blend_stays_within_its_zone_and_is_faster(mp, q0, plans):
    start = mp.fk(q0)
    for arm, sign in (("left", 1), ("right", -1)):
        corners = np.array([start[arm][:3, 3]] + [[x, sign * Y, z] for x, z, _ in STROKES])
        p = mp.batch_fk.tcp(plans[0.05].trajectory.q)[arm][:, :3, 3]
        dev = polyline_deviation(p, corners)
        assert dev.max() < 0.05, dev.max()  # inside the zone
        # away from the corners the TCP runs on the straight lines, as without a blend (track_line's 2 mm + slack)
        far = np.min(np.linalg.norm(p[:, None] - corners[None, 1:-1], axis=2), axis=1) > 0.05
        assert dev[far].max() < 0.004
    t0, t5 = plans[0.0].trajectory.t_s[-1], plans[0.05].trajectory.t_s[-1]
    assert t5 < 0.95 * t0, (t0, t5)


def test_every_limit_holds_on_the_blended_path(mp, plans):
    tr = plans[0.05].trajectory
    assert tr.is_checked
    assert np.all(tr.q >= mp.limits[:, 0]) and np.all(tr.q <= mp.limits[:, 1])
    assert np.all(np.abs(tr.qd) <= mp.vmax)
    assert np.all(np.abs(np.diff(tr.qd, axis=0) / mp.dt_s) <= mp.amax)  # C2 across the corner: no jump in velocity
    np.testing.assert_allclose(np.diff(tr.t_s), mp.dt_s, atol=1e-12)
    h = 1e-6
    T0, T1 = mp.batch_fk.tcp(tr.q), mp.batch_fk.tcp(tr.q + h * tr.qd)
    for arm in T0:
        v = np.linalg.norm(T1[arm][:, :3, 3] - T0[arm][:, :3, 3], axis=1) / h
        assert v.max() <= FLING_SPEED.linear_mps * 1.001


def test_the_speed_switches_across_a_blend(mp, q0):
    """A fast segment blended into a slow one: the slow one's limit holds from the middle of the blend on."""
    wps = strokes(0.03)
    wps[-1] = Waypoint(wps[-1].left, wps[-1].right, MOVE_CLOTH_SPEED, "slow")
    pm = mp.plan_cartesian_detailed(wps, q0)
    tr, wp = pm.trajectory, pm.waypoint_samples
    h = 1e-6
    T0, T1 = mp.batch_fk.tcp(tr.q), mp.batch_fk.tcp(tr.q + h * tr.qd)
    v = np.linalg.norm(T1["left"][:, :3, 3] - T0["left"][:, :3, 3], axis=1) / h
    assert v[wp[2]:].max() <= MOVE_CLOTH_SPEED.linear_mps * 1.001
    assert v[:wp[2]].max() > MOVE_CLOTH_SPEED.linear_mps * 1.2
    assert np.abs(tr.qd[wp[2]]).max() > 0.0


def test_no_blend_between_segments_moving_different_arms(mp, q0):
    a, b = strokes(0.05)[:2]
    pm = mp.plan_cartesian_detailed([a, Waypoint(b.left, None, FULL_SPEED, "left only")], q0)
    assert np.abs(pm.trajectory.qd[pm.waypoint_samples[1]]).max() == 0.0


def test_a_zone_is_capped_by_the_segments_lengths():
    """A zone larger than the segments covers at most 0.4 of each; a zone under 1 mm is a stop."""
    lam = [np.array([0.0, 0.5, 1.0])] * 2
    q = [np.linspace(0, 1, 3)[:, None] * np.ones((1, 14)), 1 + np.linspace(0, 1, 3)[:, None] * np.ones((1, 14))]
    arms = [("left",), ("left",)]
    s, kq, blended = blend_corners(lam, q, [0.1, 0.1], [1.0, 0.0], arms)
    assert blended == [True]
    assert kq[0][-1, 0] == pytest.approx(0.6) and kq[1][0, 0] == pytest.approx(1.4)  # cut at 0.4 of each
    assert all(np.all(np.diff(x) > 0) for x in s) and s[1][0] > s[0][-1]  # one chord parameter across the gap
    _, _, blended = blend_corners(lam, q, [0.1, 0.1], [0.0005, 0.0], arms)
    assert blended == [False]


def test_a_bad_zone_is_refused(mp, q0):
    with pytest.raises(PlanRefused, match="zone_m"):
        mp.plan_cartesian(strokes(-0.01), q0)


def test_a_blended_segment_the_check_refuses_is_planned_again_with_stops(mp, q0):
    """The skills' backend: when a rounded corner breaks a limit (here: the check refuses every blended plan), the
    segment is planned once more stopping at its waypoints; an IK failure is not retried (zones do not change it)."""
    from skills.motion.errors import LimitViolation
    from skills.planning import MotionLayerBackend
    from skills.types import CartesianSegment

    class RefusesBlends:
        def __init__(self):
            self.zones = []

        def plan_cartesian(self, wps, q_start, label=""):
            self.zones.append(max(w.zone_m for w in wps))
            if self.zones[-1] > 0:
                raise LimitViolation("collision", 10, "left_link_5 / right_link_5", -0.001, 0.005)
            return mp.plan_cartesian(wps, q_start, label)

    fake = RefusesBlends()
    wps = strokes(0.0)
    seg = CartesianSegment({"left": tuple(w.left for w in wps), "right": tuple(w.right for w in wps)}, FLING_SPEED,
                           "strokes", zone_m=0.05)
    tr = MotionLayerBackend(fake).plan_segment(seg, q0)
    assert fake.zones == [0.05, 0.0] and tr.is_checked

    class IKFails(RefusesBlends):
        def plan_cartesian(self, wps, q_start, label=""):
            self.zones.append(max(w.zone_m for w in wps))
            raise PlanRefused("IK did not converge")

    fake = IKFails()
    with pytest.raises(PlanRefused, match="IK did not converge"):
        MotionLayerBackend(fake).plan_segment(seg, q0)
    assert fake.zones == [0.05]
