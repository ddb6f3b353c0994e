"""The generated YuMi description: loads in PyBullet and PlaCo, both agree on FK, home states, no self-collision."""

from __future__ import annotations

import json

import numpy as np
import pytest

from world.types import HOME_Q, JOINT_NAMES
from world.yumi import COLLISIONS_PATH, FINGER_JOINTS, URDF_PATH, collision_pairs
from world.yumi import generate

placo = pytest.importorskip("placo")
pybullet = pytest.importorskip("pybullet")

FRAMES = ("left_tool0", "right_tool0", "left_tcp", "right_tcp")


@pytest.fixture(scope="module")
def placo_robot():
    return placo.RobotWrapper(str(URDF_PATH))


@pytest.fixture(scope="module")
def bullet():
    cid = pybullet.connect(pybullet.DIRECT)
    rid = pybullet.loadURDF(str(URDF_PATH), useFixedBase=True, physicsClientId=cid)
    joints, links = {}, {}
    for j in range(pybullet.getNumJoints(rid, physicsClientId=cid)):
        info = pybullet.getJointInfo(rid, j, physicsClientId=cid)
        joints[info[1].decode()] = j
        links[info[12].decode()] = j
    yield cid, rid, joints, links
    pybullet.disconnect(cid)


def _placo_set(robot, q14, fingers=0.0):
    for name, v in zip(JOINT_NAMES, q14):
        robot.set_joint(name, float(v))
    for pair in FINGER_JOINTS.values():
        for name in pair:
            robot.set_joint(name, fingers)
    robot.update_kinematics()


def _limits(robot):
    return np.array([robot.get_joint_limits(n) for n in JOINT_NAMES])  # (14, 2)


def test_generated_files_are_up_to_date():
    assert generate.main(["--check"]) == 0


def test_frames_and_joints_exist(placo_robot):
    names = set(placo_robot.joint_names())
    assert set(JOINT_NAMES) <= names
    assert {j for pair in FINGER_JOINTS.values() for j in pair} <= names
    frames = set(placo_robot.frame_names())
    assert {"base_link", *FRAMES} <= frames


def test_limits_match_the_facts_table(placo_robot):
    lim = _limits(placo_robot)
    np.testing.assert_allclose(lim[JOINT_NAMES.index("yumi_joint_2_l")], [-2.50455, 0.75922], atol=1e-6)
    np.testing.assert_allclose(lim[JOINT_NAMES.index("yumi_joint_3_r")], [-2.15548, 1.39626], atol=1e-6)
    idx = [placo_robot.model.getJointId(n) for n in JOINT_NAMES]
    vel = np.array([placo_robot.model.velocityLimit[placo_robot.model.joints[i].idx_v] for i in idx])
    np.testing.assert_allclose(vel[:4], np.radians(180.0), rtol=1e-6)
    np.testing.assert_allclose(vel[4:7], np.radians(400.0), rtol=1e-6)
    assert placo_robot.get_joint_limits("gripper_l_joint_m") == pytest.approx([0.0, 0.025])


def test_pybullet_and_placo_agree_on_fk(placo_robot, bullet):
    cid, rid, joints, links = bullet
    rng = np.random.default_rng(0)
    lim = _limits(placo_robot)
    for _ in range(20):
        q = rng.uniform(lim[:, 0], lim[:, 1])
        fingers = rng.uniform(0.0, 0.025)
        _placo_set(placo_robot, q, fingers)
        for name, v in zip(JOINT_NAMES, q):
            pybullet.resetJointState(rid, joints[name], v, physicsClientId=cid)
        for pair in FINGER_JOINTS.values():
            for name in pair:
                pybullet.resetJointState(rid, joints[name], fingers, physicsClientId=cid)
        for frame in FRAMES + ("gripper_l_finger_l", "gripper_r_finger_r"):
            ls = pybullet.getLinkState(rid, links[frame], computeForwardKinematics=True, physicsClientId=cid)
            T = placo_robot.get_T_world_frame(frame)
            assert np.linalg.norm(np.array(ls[4]) - T[:3, 3]) <= 1e-4, frame
            R_bullet = np.array(pybullet.getMatrixFromQuaternion(ls[5])).reshape(3, 3)
            assert np.abs(R_bullet - T[:3, :3]).max() <= 1e-4, frame


def test_pybullet_frame_links_have_inertials(bullet):
    cid, rid, _, links = bullet
    mass = pybullet.getDynamicsInfo(rid, links["left_tcp"], physicsClientId=cid)[0]
    assert mass < 0.01  # a link without <inertial> would get 1 kg


def test_home_states_put_tool0_where_speedfolding_says(placo_robot):
    _placo_set(placo_robot, HOME_Q)
    for frame, xyz in (("left_tool0", (0.400, 0.350, 0.365)), ("right_tool0", (0.400, -0.350, 0.3325))):
        T = placo_robot.get_T_world_frame(frame)
        assert np.linalg.norm(T[:3, 3] - xyz) <= 0.003, (frame, T[:3, 3])
        assert T[:3, 2] @ np.array([0.0, 0.0, -1.0]) >= np.cos(np.radians(0.5))  # tool z down
        tcp = placo_robot.get_T_world_frame(frame.replace("tool0", "tcp"))
        np.testing.assert_allclose(tcp[:3, 3], T[:3, 3] - [0, 0, 0.1325], atol=1e-6)


def test_fingers_open_symmetrically_along_tool_x(placo_robot):
    _placo_set(placo_robot, HOME_Q, fingers=0.02)
    T0 = placo_robot.get_T_world_frame("left_tool0")
    a = np.linalg.inv(T0) @ placo_robot.get_T_world_frame("gripper_l_finger_l")
    b = np.linalg.inv(T0) @ placo_robot.get_T_world_frame("gripper_l_finger_r")
    np.testing.assert_allclose([a[0, 3], b[0, 3]], [0.02, -0.02], atol=1e-9)  # jaw gap 2 x 0.02 along tool x


def test_no_self_collision_at_home(placo_robot):
    _placo_set(placo_robot, HOME_Q)
    assert list(placo_robot.self_collisions(False)) == []
    dmin = min(d.min_distance for d in placo_robot.distances())
    assert dmin > 0.05


def test_collision_pairs_are_known_non_adjacent_links(placo_robot):
    pairs = collision_pairs()
    assert pairs == [tuple(p) for p in json.loads(COLLISIONS_PATH.read_text())]
    frames = set(placo_robot.frame_names())
    model = placo_robot.model
    for a, b in pairs:
        assert a in frames and b in frames
        # never a parent/child pair
        ja, jb = (model.frames[model.getFrameId(n)].parentJoint for n in (a, b))
        assert ja != jb and model.parents[ja] != jb and model.parents[jb] != ja, (a, b)
    assert ("yumi_link_5_l", "yumi_link_5_r") in pairs and ("base_link", "left_tool0") in pairs


def test_arms_collide_when_crossed(placo_robot):
    """The kinematic zero folds both flanges together (11 mm apart): the pairs must see that."""
    _placo_set(placo_robot, np.zeros(14))
    assert min(d.min_distance for d in placo_robot.distances()) < 0.0
