"""The turn before folding: ``skills.instruction_fold.plan_turn`` on synthetic masks of known rectangles, and the
turning Move's plan on the robot-free doubles (arc waypoints, wrists, arm pairing)."""

import numpy as np
import pytest

from perception.camera import pixel_to_table
from perception.segmentation import segmentation_from_mask
from skills import Move, MoveAction, PlanarPose, SkillContext
from skills.instruction_fold import InstructionFoldParams, plan_turn
from skills.testing import FakeMotion, FakeRobot
from world.types import NET_H, NET_W, PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

K = network_intrinsics()


def rectangle_obs(cx, cy, length, width, yaw):
    """An observation whose mask is a length x width rectangle on the mattress centred at (cx, cy), long side at
    world yaw ``yaw``."""
    vv, uu = np.mgrid[0:NET_H, 0:NET_W]
    P = pixel_to_table(np.stack([uu.ravel(), vv.ravel()], 1).astype(float), K, PHOXI_T_WORLD_CAMERA)[:, :2]
    d = P - (cx, cy)
    a = np.array([np.cos(yaw), np.sin(yaw)])
    n = np.array([-a[1], a[0]])
    mask = ((np.abs(d @ a) <= length / 2) & (np.abs(d @ n) <= width / 2)).reshape(NET_H, NET_W)
    gray = np.where(mask, 200, 40).astype(np.uint8)
    obs = Observation(gray, np.ones((NET_H, NET_W), np.float32), K, PHOXI_T_WORLD_CAMERA.copy(), 0.0)
    return segmentation_from_mask(mask), obs


def _long_axis_after(action: MoveAction, seg, obs) -> tuple[float, float]:
    """(x extent, y extent) of the mask's points carried by the move."""
    vs, us = np.nonzero(seg.mask)
    P = pixel_to_table(np.stack([us, vs], 1).astype(float), K, obs.T_world_camera)[:, :2]
    Q = np.array([action.carry_point(p) for p in P[::7]])
    return float(np.ptp(Q[:, 0])), float(np.ptp(Q[:, 1]))


@pytest.mark.parametrize("yaw", [0.0, 0.3, -0.3, np.pi - 0.2])
def test_a_towel_lying_along_x_is_turned_across_the_robot(yaw):
    seg, obs = rectangle_obs(0.42, 0.02, 0.50, 0.30, yaw)
    turns, why = plan_turn(seg, obs)
    assert len(turns) == 2, why
    first, other = turns
    assert abs(first.turn_rad) <= np.pi / 2 + 1e-9  # the short way round first
    assert abs(abs(first.turn_rad - other.turn_rad) - np.pi) < 1e-9
    for t in turns:
        dx, dy = _long_axis_after(t, seg, obs)
        assert dx == pytest.approx(0.30, abs=0.03) and dy == pytest.approx(0.50, abs=0.03)
    # picks on the long axis, ~1/3 of the length from the centre, on the cloth; the centre ends at x = 0.40
    c = np.array(first.centre_xy)
    for q in (first.pose_1, first.pose_2):
        assert np.linalg.norm(q.xy - c) == pytest.approx(0.33 * 0.50, abs=0.02)
    assert first.carry_point(c)[0] == pytest.approx(0.40, abs=1e-9)


@pytest.mark.parametrize("length,width,yaw,why", [
    (0.50, 0.30, np.pi / 2, "inside the fold reach band"),  # already across the robot
    (0.42, 0.40, 0.0, "only"),                              # nearly square: a turn gains < 5 cm
    (0.30, 0.20, 0.0, "inside the fold reach band"),        # small enough either way
])
def test_no_turn_when_it_would_not_help(length, width, yaw, why):
    seg, obs = rectangle_obs(0.42, 0.0, length, width, yaw)
    turns, reason = plan_turn(seg, obs)
    assert turns == [] and why in reason


def test_turn_can_be_switched_off_and_keeps_the_centre():
    seg, obs = rectangle_obs(0.45, 0.0, 0.50, 0.30, 0.0)
    [first, _], _ = plan_turn(seg, obs, InstructionFoldParams(turn_centre_x_m=None, centre_y_m=None))
    c = np.array(first.centre_xy)
    np.testing.assert_allclose(first.carry_point(c), c, atol=1e-12)


def test_carry_point_turns_about_the_centre_then_shifts():
    a = MoveAction(PlanarPose(0.3, 0.0, np.pi), PlanarPose(0.5, 0.0, np.pi), (0.05, 0.0), np.pi / 2, (0.4, 0.0))
    np.testing.assert_allclose(a.carry_point((0.5, 0.0)), (0.45, 0.1), atol=1e-12)   # far pick -> +y, shifted
    np.testing.assert_allclose(a.carry_point((0.5, 0.0), 0.5), (0.4 + 0.1 / np.sqrt(2) + 0.025, 0.1 / np.sqrt(2)),
                               atol=1e-12)
    b = MoveAction(PlanarPose(0.3, 0.0, np.pi), PlanarPose(0.5, 0.0, np.pi), (0.05, 0.02))  # no turn: a shift
    np.testing.assert_allclose(b.carry_point((0.3, 0.1)), (0.35, 0.12), atol=1e-12)


@pytest.mark.parametrize("turn,left_pick_x", [(np.pi / 2, 0.5), (-np.pi / 2, 0.3)])
def test_turning_move_carries_along_the_arc_with_the_wrists_turning(turn, left_pick_x):
    near, far = PlanarPose(0.3, 0.0, np.pi, 0.045), PlanarPose(0.5, 0.0, np.pi, 0.045)
    res = Move().run(MoveAction(near, far, (0.0, 0.0), turn, (0.4, 0.0)),
                     SkillContext(robot=FakeRobot(), motion=FakeMotion()))
    assert res.ok, res.message
    plan = res.plan
    # each arm takes the pick that ends on its side: + turn sends the far pick to +y (the left arm)
    assert plan.notes["places"]["left"].y > 0 > plan.notes["places"]["right"].y
    drag = [s for s in plan.trajectories if s.label == "move: drag to target"]
    assert len(drag) == 1
    for arm in ("left", "right"):
        W = drag[0].segment.waypoints[arm]
        pts = np.array([w[:2, 3] for w in W[:-1]])  # along the arc, then down
        r = np.linalg.norm(pts - (0.4, 0.0), axis=1)
        assert len(W) >= 6 and np.ptp(r) < 1e-6  # 90 deg in steps of <= 0.4 rad, every one on the circle
        assert W[-1][2, 3] < W[-2][2, 3]
        yaw0 = np.arctan2(W[0][1, 0], W[0][0, 0])
        yaw1 = np.arctan2(W[-1][1, 0], W[-1][0, 0])
        assert np.cos(yaw1 - yaw0 - turn) == pytest.approx(1.0, abs=1e-6)  # the wrist turned with the garment
    left_start = drag[0].segment.waypoints["left"][0][:2, 3]
    assert abs(left_start[0] - left_pick_x) < 0.03  # the held point is the push-in's end, 18 mm from the pick


@pytest.mark.parametrize("yaw,turns", [(0.0, False), (0.5, True), (-0.6, True)])
def test_a_flat_tshirt_is_turned_only_when_it_lies_askew(yaw, turns):
    """The t-shirt at its template pose (sleeves across the robot, 0.50 m deep, 0.63 m wide) is already at its
    shallowest; turned by 0.5 rad it is deeper, and the turn brings it back."""
    from world.garments import FlatPose, get_garment

    model = get_garment("tshirt")
    mask = model.template_mask(K, PHOXI_T_WORLD_CAMERA, FlatPose(0.42, 0.0, yaw))
    obs = Observation(np.where(mask, 200, 40).astype(np.uint8), np.ones((NET_H, NET_W), np.float32), K,
                      PHOXI_T_WORLD_CAMERA.copy(), 0.0)
    seg = segmentation_from_mask(mask)
    found, why = plan_turn(seg, obs)
    assert bool(found) == turns, why
    if turns:
        assert found[0].turn_rad == pytest.approx(-yaw, abs=np.radians(4))


# --- the sideways move before a side fold (InstructionFoldParams.side_fold_cross_y_m) -----------------------------

def _fold(y1, y2, x1=0.40, x2=0.52):
    from skills.fold import FoldAction

    return FoldAction(PlanarPose(x1, y1, 0.0, 0.0), PlanarPose(x1, 0.0, 0.0, 0.0), PlanarPose(x2, y2, 0.0, 0.0),
                      PlanarPose(x2, 0.0, 0.0, 0.0), 1)


@pytest.mark.parametrize("y1,y2,lim,expected", [
    (0.25, 0.26, 0.15, -0.10),   # both picks left of the body: move the garment right until the nearer is at 0.15
    (-0.22, -0.25, 0.15, 0.07),  # both right: move left
    (0.25, -0.25, 0.15, 0.0),    # a fold across the body: each arm on its side, nothing to do
    (0.12, 0.30, 0.15, 0.0),     # the nearer pick is already within the far arm's reach
    (0.40, 0.45, 0.15, -0.12),   # capped at side_fold_max_shift_m
    (0.25, 0.26, None, 0.0),     # off
])
def test_a_side_fold_beyond_the_far_arms_reach_asks_for_a_sideways_move(y1, y2, lim, expected):
    from skills.instruction_fold import InstructionFolder

    folder = InstructionFolder(InstructionFoldParams(side_fold_cross_y_m=lim))
    assert folder.side_shift_for(_fold(y1, y2)) == pytest.approx(expected, abs=1e-9)


def test_the_sideways_move_holds_the_near_and_far_edges_apart_in_y():
    """Both hands near the body's middle (the arms reach there), the left hand image-left on the far edge, the right
    image-right on the near edge; the garment is carried by the asked shift along y only."""
    from skills.instruction_fold import InstructionFolder

    seg, obs = rectangle_obs(0.45, 0.0, 0.50, 0.15, np.pi / 2)  # the towel after its half fold
    m = InstructionFolder().plan_y_move(seg, obs, -0.10)
    assert m is not None and m.shift_xy == (0.0, -0.10) and m.turn_rad == 0.0
    far, near = m.pose_1, m.pose_2
    assert far.x == pytest.approx(0.45 + 0.075, abs=0.02) and near.x == pytest.approx(0.45 - 0.075, abs=0.02)
    assert far.y > 0.03 and near.y < -0.03 and max(abs(far.y), abs(near.y)) < 0.1
    # pushing in toward the centre: a far-edge grasp's tool points toward the robot and vice versa
    assert np.cos(far.yaw - near.yaw) < -0.9


@pytest.mark.parametrize("y,expected_dy", [(0.08, -0.08), (-0.05, 0.05), (0.16, -0.10)])
def test_the_turn_also_brings_the_centre_to_y_0(y, expected_dy):
    seg, obs = rectangle_obs(0.45, y, 0.50, 0.30, 0.0)
    [first, _], _ = plan_turn(seg, obs, InstructionFoldParams(centre_y_m=0.0))
    assert first.shift_xy[1] == pytest.approx(expected_dy, abs=0.01)
    [first, _], _ = plan_turn(seg, obs)  # off by default: y stays
    assert first.shift_xy[1] == 0.0
    assert first.shift_xy[0] == pytest.approx(-0.05, abs=0.01)  # and x to 0.40


def test_an_unturned_garment_off_the_middle_is_centred_in_y_first():
    """Lying across the robot already (no turn), 8 cm left of the middle: a y-only move by -8 cm, the hands on its
    far and near edges; within 3 cm, or with centring off, none."""
    from skills.instruction_fold import InstructionFolder

    on = InstructionFolder(InstructionFoldParams(centre_y_m=0.0))
    seg, obs = rectangle_obs(0.42, 0.08, 0.50, 0.30, np.pi / 2)
    assert plan_turn(seg, obs)[0] == []
    m, why = on.plan_centring(seg, obs)
    assert why == "" and m.turn_rad == 0.0
    assert m.shift_xy[0] == 0.0 and m.shift_xy[1] == pytest.approx(-0.08, abs=0.01)
    assert m.pose_1.x > 0.5 > 0.34 > m.pose_2.x  # far edge, near edge
    seg, obs = rectangle_obs(0.42, 0.02, 0.50, 0.30, np.pi / 2)
    m, why = on.plan_centring(seg, obs)
    assert m is None and "within 0.03 m" in why
    seg, obs = rectangle_obs(0.42, 0.08, 0.50, 0.30, np.pi / 2)
    m, why = InstructionFolder().plan_centring(seg, obs)  # the default
    assert m is None and "off" in why


@pytest.mark.parametrize("cx,cy,yaw", [(0.42, 0.08, np.pi / 2), (0.45, -0.07, 0.3), (0.38, 0.0, 0.0)])
def test_world_centroid_is_the_outlines_centre_of_area_on_the_table(cx, cy, yaw):
    from skills.pixels import world_centroid, xy_from_pixel

    seg, obs = rectangle_obs(cx, cy, 0.50, 0.30, yaw)
    err = np.linalg.norm(np.subtract(world_centroid(seg, obs), (cx, cy)))
    assert err < 0.004
    if cy:  # the deprojected image centroid is pulled off by the camera's tilt
        assert np.linalg.norm(np.subtract(xy_from_pixel(*seg.centroid, obs), (cx, cy))) > err + 0.002
