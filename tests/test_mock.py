"""The mock backend: robot contract, camera frames, deterministic resets, and the garment state model."""

import numpy as np
import pytest

from world.errors import InvalidParameterError, UnknownNameError
from world.mock import MockNotConnectedError, make_mock_world, urdf_fk
from world.types import HOME_Q, MATTRESS_TOP_Z_M, JointTrajectory


def xyz_fk(q):
    """Test double: the left TCP position is q[0:3], the right one q[7:10] (orientation ignored)."""
    out = {}
    for arm, s in (("left", slice(0, 3)), ("right", slice(7, 10))):
        T = np.eye(4)
        T[:3, 3] = q[s]
        out[arm] = T
    return out


HOME = np.zeros(14)
HOME[0:3], HOME[7:10] = [0.40, 0.35, 0.30], [0.40, -0.35, 0.30]


def traj(q_from, *knots, duration_s=1.0, checked=True):
    """A straight joint-space trajectory through ``knots`` (each (14,)), evenly timed."""
    q = np.array([q_from, *knots], float)
    t = np.linspace(0.0, duration_s, len(q))
    tr = JointTrajectory(t, q, np.zeros_like(q))
    return JointTrajectory(t, q, tr.qd, checked_fingerprint=tr.fingerprint() if checked else None)


def with_tcp(q, left=None, right=None):
    q = np.array(q, float)
    if left is not None:
        q[0:3] = left
    if right is not None:
        q[7:10] = right
    return q


@pytest.fixture
def world():
    w = make_mock_world("towel", fk=xyz_fk, home_q=HOME)
    w.connect()
    return w


def coverage(world):
    """Bright pixels / bright pixels of the flat garment (the same camera)."""
    return (world.camera.capture().gray > 90).sum() / world.flat_pixels


@pytest.fixture
def cworld(world):
    world.flat_pixels = (world.camera.capture().gray > 90).sum()
    world.reset_scene(3)
    return world


def move(world, **tcp):
    q0 = world.robot.joint_positions()
    return world.robot.execute(traj(q0, with_tcp(q0, **tcp)))


def test_unknown_names_and_keys_are_reported():
    with pytest.raises(InvalidParameterError, match="valid mock keys: .*fling_gain"):
        make_mock_world(fling_gains=0.5)
    with pytest.raises(UnknownNameError, match="valid choices: .*towel"):
        make_mock_world("jeans")
    with pytest.raises(InvalidParameterError, match="mock.spread_range"):
        make_mock_world(spread_range=(0.9, 0.2))


def test_use_before_connect_raises():
    w = make_mock_world(fk=xyz_fk, home_q=HOME)
    with pytest.raises(MockNotConnectedError, match="robot used before connect"):
        w.robot.execute(traj(HOME, HOME))
    with pytest.raises(MockNotConnectedError, match="camera"):
        w.camera.capture()


def test_unchecked_or_misaligned_trajectories_are_refused(world):
    goal = with_tcp(HOME, left=[0.45, 0.3, 0.3])
    res = world.robot.execute(traj(HOME, goal, checked=False))
    assert (res.ok, res.reason) == (False, "refused") and world.robot.now() == 0.0
    assert np.array_equal(world.robot.joint_positions(), HOME)
    res = world.robot.execute(traj(HOME + 0.01, goal))
    assert (res.ok, res.reason) == (False, "refused") and "tolerance" in res.details["why"]
    empty = JointTrajectory(np.zeros(0), np.zeros((0, 14)), np.zeros((0, 14)))
    empty = JointTrajectory(empty.t_s, empty.q, empty.qd, checked_fingerprint=empty.fingerprint())
    assert world.robot.execute(empty).details["why"] == "empty trajectory"
    edited = traj(HOME, goal)
    edited.q[-1, 0] += 0.1  # changed after its check: the fingerprint no longer matches
    assert world.robot.execute(edited).reason == "refused"


def test_checked_trajectory_runs_instantly_in_robot_time(world):
    goal = with_tcp(HOME, left=[0.45, 0.3, 0.3])
    res = world.robot.execute(traj(HOME, goal, duration_s=2.5))
    assert res.ok and res.duration_s == pytest.approx(2.5) and world.robot.now() == pytest.approx(2.5)
    assert np.array_equal(world.robot.joint_positions(), goal)
    world.robot.wait(0.5)
    world.robot.set_gripper("left", True)  # in the air: nothing to hold
    assert world.robot.now() == pytest.approx(3.2) and not world.robot.holding("left")
    assert world.camera.capture().stamp_s == pytest.approx(3.2)


def test_reset_is_deterministic_and_crumpled(world):
    flat = world.camera.capture()
    world.reset_scene(7)
    a = world.camera.capture()
    world.reset_scene(8)
    b = world.camera.capture()
    world.reset_scene(7)
    c = world.camera.capture()
    assert np.array_equal(a.gray, c.gray) and np.array_equal(a.depth_m, c.depth_m)
    assert not np.array_equal(a.gray, b.gray)
    assert (a.gray > 90).sum() < 0.7 * (flat.gray > 90).sum()
    assert a.gray.dtype == np.uint8 and a.depth_m.dtype == np.float32 and a.gray.shape == (192, 256)


def test_flat_garment_matches_its_template_mask(world):
    obs = world.camera.capture()
    tmpl = world.garment.model.template_mask(obs.intrinsics, obs.T_world_camera)
    mask = obs.gray > 90
    assert (mask & tmpl).sum() / (mask | tmpl).sum() > 0.95


def test_grasp_needs_cloth_under_a_low_tcp(cworld):
    x = cworld.ground_truth.node_positions()
    target = x[np.argmax(x[:, 2])]  # the highest node: surely visible
    move(cworld, left=target + [0, 0, 0.01])
    assert cworld.robot.set_gripper("left", True) and cworld.robot.holding("left")
    assert not cworld.robot.set_gripper("left", False) and not cworld.robot.holding("left")
    move(cworld, left=target + [0, 0, 0.2])  # too high
    assert not cworld.robot.set_gripper("left", True)


def test_grasp_script_forces_outcomes():
    w = make_mock_world(fk=xyz_fk, home_q=HOME, grasp_script=[False, True])
    w.connect()
    w.reset_scene(0)
    x = w.ground_truth.node_positions()
    move(w, left=x[0] + [0, 0, 0.005])
    assert not w.robot.set_gripper("left", True)  # scripted miss on the cloth
    w.robot.set_gripper("left", False)
    move(w, left=[0.2, 0.4, 0.3])
    assert w.robot.set_gripper("left", True)  # scripted hold in the air


def test_pick_and_place_moves_the_garment_and_flattens_a_little(cworld):
    g = cworld.garment
    s0, x0 = g.spread, cworld.ground_truth.node_positions()
    target = x0[np.argmax(x0[:, 2])]
    move(cworld, left=target + [0, 0, 0.01])
    cworld.robot.set_gripper("left", True)
    move(cworld, left=target + [0.05, 0.02, 0.25])
    move(cworld, left=target + [0.05, 0.02, 0.02])
    cworld.robot.set_gripper("left", False)
    x1 = cworld.ground_truth.node_positions()
    assert np.allclose((x1 - x0)[:, :2].mean(0), [0.05, 0.02], atol=0.01)
    assert g.spread == pytest.approx(1 - (1 - s0) * (1 - g.params.place_gain))
    assert g.events[-1][:2] == ("release", "place")


def test_drag_keeps_low_and_flattens(cworld):
    s0 = cworld.garment.spread
    x = cworld.ground_truth.node_positions()
    target = x[np.argmax(x[:, 2])]
    move(cworld, left=target + [0, 0, 0.01])
    cworld.robot.set_gripper("left", True)
    move(cworld, left=target + [-0.1, 0, 0.03])
    cworld.robot.set_gripper("left", False)
    assert cworld.garment.events[-1][1] == "drag"
    assert cworld.garment.spread == pytest.approx(1 - (1 - s0) * (1 - cworld.garment.params.drag_gain))


def fling(w, stop_on_tension_n=None):
    """Grab the two nodes farthest apart, lift, stretch, lay down, release. Returns the stretch result."""
    x = w.ground_truth.node_positions()
    d = np.linalg.norm(x[:, None, :2] - x[None, :, :2], axis=-1)
    i, j = np.unravel_index(np.argmax(d), d.shape)
    a, b = (x[i], x[j]) if x[i, 1] > x[j, 1] else (x[j], x[i])  # left hand on the +y node
    move(w, left=a + [0, 0, 0.01], right=b + [0, 0, 0.01])
    assert w.robot.set_gripper("left", True) and w.robot.set_gripper("right", True)
    move(w, left=[0.35, 0.30, 0.45], right=[0.35, -0.30, 0.45])
    q0 = w.robot.joint_positions()
    res = w.robot.execute(traj(q0, with_tcp(q0, left=[0.35, 0.6, 0.45], right=[0.35, -0.6, 0.45])),
                          stop_on_tension_n=stop_on_tension_n)
    move(w, left=[0.45, 0.25, 0.06], right=[0.45, -0.25, 0.06])
    w.robot.set_gripper("left", False)
    w.robot.set_gripper("right", False)
    move(w, left=HOME[0:3], right=HOME[7:10])
    return res


def test_fling_removes_most_of_the_crumple_and_tension_stops_the_stretch(cworld):
    s0 = cworld.garment.spread
    res = fling(cworld, stop_on_tension_n=5.0)
    assert res.details["stopped_on_tension"] and res.duration_s < 1.0
    assert cworld.garment.events[-1][1] == "fling"
    assert cworld.garment.spread == pytest.approx(1 - (1 - s0) * (1 - cworld.garment.params.fling_gain))
    assert cworld.robot.tension() == 0.0


def test_smoothing_loop_terminates(cworld):
    covs = [coverage(cworld)]
    while covs[-1] < 0.92 and len(covs) < 8:
        fling(cworld)
        covs.append(coverage(cworld))
    assert covs[0] < 0.6 and covs[-1] >= 0.92 and len(covs) <= 5, covs
    assert all(b > a for a, b in zip(covs, covs[1:])), covs


def test_urdf_fk_puts_the_home_tcps_over_the_table():
    tcp = urdf_fk()(HOME_Q)
    assert np.allclose(tcp["left"][:3, 3], [0.40, 0.35, 0.23], atol=0.01)
    assert np.allclose(tcp["right"][:3, 3], [0.40, -0.35, 0.20], atol=0.01)
    assert tcp["left"][2, 2] < -0.99  # tool z points down
    assert MATTRESS_TOP_Z_M < tcp["right"][2, 3]


def test_the_real_fling_skill_smooths_the_mock_garment():
    from skills import Fling, FlingAction, PlanarPose, SkillContext
    from skills.testing import FakeMotion, fake_home_q

    motion = FakeMotion()
    w = make_mock_world("towel", fk=motion.fk, home_q=fake_home_q())
    w.connect()
    w.reset_scene(3)
    s0 = w.garment.spread
    x = w.ground_truth.node_positions()
    d = np.linalg.norm(x[:, None, :2] - x[None, :, :2], axis=-1)
    i, j = np.unravel_index(np.argmax(d), d.shape)
    a, b = (x[i], x[j]) if x[i, 1] > x[j, 1] else (x[j], x[i])
    action = FlingAction(PlanarPose(a[0], a[1], np.pi, 0.045), PlanarPose(b[0], b[1], np.pi, 0.045))
    res = Fling().run(action, SkillContext(robot=w.robot, motion=motion, world=w, garment="towel"))
    assert res.ok, res.message
    assert res.details["early_stops"] == ["fling: stretch"]  # the mock's tension stopped the stretch
    assert [e[:2] for e in w.garment.events[1:]] == [("grasp", "left"), ("grasp", "right"), ("release", "fling")]
    assert w.garment.spread > s0 and res.robot_time_s == pytest.approx(w.robot.now())
