"""Pure geometry of the primitives: grasp tilt and push-in, yaw flip, arm assignment, drag direction, waypoints."""

import numpy as np
import pytest

from skills.arms import assign_to_arm, crossed
from skills.drag import drag_direction
from skills.fling import Fling, FlingParams
from skills.geometry import PlanarPose, top_down, transform
from skills.grasp import GraspParams, grasp_waypoints, gripper_yaw
from skills.fold import Fold

YAWS = np.linspace(-np.pi, np.pi, 37)


@pytest.mark.parametrize("yaw", YAWS)
def test_yaw_flip_keeps_push_direction(yaw):
    g, sign = gripper_yaw(yaw)
    assert abs(g) >= np.pi / 2 - 1e-9  # tool x always points toward the robot half-plane
    push = sign * np.array([np.cos(g), np.sin(g)])
    np.testing.assert_allclose(push, [np.cos(yaw), np.sin(yaw)], atol=1e-9)


@pytest.mark.parametrize("yaw", YAWS[::4])
def test_grasp_pushes_toward_higher_fingertip(yaw):
    pose = PlanarPose(0.4, 0.1, yaw, 0.045)
    g = grasp_waypoints(pose)
    move = g.push[:3, 3] - g.tilt[:3, 3]
    d = np.array([np.cos(yaw), np.sin(yaw)])
    assert move[:2] @ d == pytest.approx(0.018 * np.cos(0.1), abs=2e-3)  # 18 mm along the requested direction
    # fingertips sit along tool x: the one on the push side is higher
    x_axis = g.push[:3, 0]
    ahead = x_axis if x_axis[:2] @ d > 0 else -x_axis
    assert ahead[2] > 0
    tilt = np.arccos(np.clip(-g.push[2, 2], -1, 1))  # angle of tool z from straight down
    assert tilt == pytest.approx(0.25, abs=1e-6)
    np.testing.assert_allclose(g.approach[:3, 3], [0.4, 0.1, 0.085], atol=1e-9)  # 4 cm above


def test_bunched_cloth_goes_deeper():
    flat = grasp_waypoints(PlanarPose(0.4, 0.0, np.pi, 0.045))
    high = grasp_waypoints(PlanarPose(0.4, 0.0, np.pi, 0.065))
    assert high.tilt[2, 3] - 0.065 == pytest.approx(flat.tilt[2, 3] - 0.045 - 0.007, abs=1e-9)


def test_paper_grasp_is_a_parameter():
    from skills.grasp import PAPER_GRASP
    assert PAPER_GRASP.total_tilt_rad == pytest.approx(np.deg2rad(8))
    assert PAPER_GRASP.push_in_m == 0.01
    assert GraspParams().total_tilt_rad == pytest.approx(0.25)


def test_assign_to_arm_avoids_crossing():
    a, b = PlanarPose(0.4, -0.2, 0.0), PlanarPose(0.4, 0.2, 0.0)
    left, right, swapped = assign_to_arm(a, b)
    assert swapped and left is b and right is a
    assert not crossed(left, right)
    left, right, swapped = assign_to_arm(b, a)
    assert not swapped and left is b


def test_drag_direction_points_away_from_centre():
    p1, p2 = np.array([0.3, 0.1]), np.array([0.3, -0.1])
    assert drag_direction(p1, p2, np.array([0.45, 0.0])) == pytest.approx([-1.0, 0.0])
    assert drag_direction(p1, p2, np.array([0.2, 0.0])) == pytest.approx([1.0, 0.0])
    horiz = drag_direction(np.array([0.3, 0.1]), np.array([0.5, 0.1]), np.array([0.4, 0.0]))
    assert horiz == pytest.approx([0.0, 1.0])  # the reference's slope formula divided by zero here


def test_fling_waypoints_include_the_dropped_one():
    assert [w[0] for w in FlingParams().fling] == [0.76, 0.52, 0.30, 0.26, 0.15]
    assert FlingParams().include_final_waypoint


def test_fold_approach_height_grows():
    f = Fold()
    assert [f.approach_height(i) for i in range(3)] == pytest.approx([0.04, 0.055, 0.07])
    from skills.fold import FoldParams

    ref = Fold(FoldParams(approach_height_step_m=0.03))  # the reference's heights
    assert [ref.approach_height(i) for i in range(3)] == pytest.approx([0.04, 0.07, 0.10])


def test_transform_convention():
    T = transform(0, 0, 0, np.pi, 0, np.pi / 2)  # a = pi (tool z down), c = yaw
    np.testing.assert_allclose(T[:3, 2], [0, 0, -1], atol=1e-12)
    np.testing.assert_allclose(T[:3, 0], [0, 1, 0], atol=1e-12)
    np.testing.assert_allclose(top_down(0, 0, 0, np.pi, 1.5)[:3, 2], [np.sin(1.5), 0, -np.cos(1.5)], atol=1e-12)


@pytest.mark.parametrize("h", [0, 3, 5, 10, 17])
def test_pixel_pose_round_trip(h):
    from perception.camera import rotation_index_to_angle, world_to_pixel, world_yaw_to_image_angle
    from skills.pixels import pose_from_pixel
    from world.types import MATTRESS_TOP_Z_M, PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

    K = network_intrinsics()
    obs = Observation(np.zeros((K.height, K.width), np.uint8), np.zeros((K.height, K.width), np.float32), K,
                      PHOXI_T_WORLD_CAMERA, 0.0)
    pose = pose_from_pixel(120.0, 80.0, h, obs)  # no depth: the mattress plane
    assert pose.z == pytest.approx(MATTRESS_TOP_Z_M)
    np.testing.assert_allclose(world_to_pixel(np.array([[pose.x, pose.y, pose.z]]), K, PHOXI_T_WORLD_CAMERA)[0],
                               [120.0, 80.0], atol=1e-3)  # the calibration R is orthonormal to ~1e-4
    theta = world_yaw_to_image_angle(np.array([[pose.x, pose.y]]), pose.yaw, K, PHOXI_T_WORLD_CAMERA)[0]
    d = np.angle(np.exp(1j * (theta - rotation_index_to_angle(h))))
    assert abs(d) < 0.02
    if h == 0:  # image-up is away from the robot: world +x
        assert abs(pose.yaw) < 0.1


def test_pixel_actions_become_skill_actions():
    from types import SimpleNamespace

    from skills import DragAction, FlingAction
    from skills.pixels import skill_action_from_pixels
    from world.types import PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

    K = network_intrinsics()
    gray = np.zeros((K.height, K.width), np.uint8)
    gray[60:130, 80:180] = 220  # a bright garment on the dark mattress
    obs = Observation(gray, np.zeros_like(gray, dtype=np.float32), K, PHOXI_T_WORLD_CAMERA, 0.0)
    px = SimpleNamespace(u=90.0, v=70.0, h=10), SimpleNamespace(u=170.0, v=70.0, h=10)
    a = skill_action_from_pixels(SimpleNamespace(primitive="fling", pose1=px[0], pose2=px[1]), obs)
    assert isinstance(a, FlingAction) and a.pose_1.y > a.pose_2.y  # image left = world +y
    d = skill_action_from_pixels(SimpleNamespace(primitive="drag", pose1=px[0], pose2=px[1]), obs)
    assert isinstance(d, DragAction) and d.mask_centre_xy[0] < a.pose_1.x  # rows below = closer to the robot
