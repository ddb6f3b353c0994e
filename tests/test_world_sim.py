"""The PyBullet backend: camera geometry, coverage, reset, grasping, tension, robot execution, watchdog."""

import numpy as np
import pytest

from perception.camera import pixel_to_world_with_depth, world_to_pixel
from world import render
from world.errors import ClothUnstableError, InvalidParameterError, UnknownNameError
from world.sim import make_sim_world
from world.types import HOME_Q, MATTRESS_TOP_Z_M, JointTrajectory

SMALL_TOWEL = dict(garment_grid=(14, 9))  # 126 nodes: fast enough for the default run


@pytest.fixture
def towel():
    w = make_sim_world("towel", **SMALL_TOWEL)
    yield w
    w.close()


def test_factory_rejects_bad_names_and_params():
    with pytest.raises(UnknownNameError, match="valid choices: tshirt, tshirt_unseen, towel"):
        make_sim_world("jeans", connect=False)
    with pytest.raises(InvalidParameterError, match="valid keys: .*self_collision"):
        make_sim_world("towel", connect=False, speed=3)
    with pytest.raises(InvalidParameterError, match="sim.dt_s"):
        make_sim_world("towel", connect=False, dt_s=1 / 240)


def test_camera_pixel_world_round_trip_within_one_pixel(towel):
    obs = towel.camera.capture()
    assert obs.gray.shape == obs.depth_m.shape == (192, 256) and obs.gray.dtype == np.uint8
    frame = towel.camera.frame()
    # mattress pixels deproject onto the mattress plane: depth is optical-axis depth in metres
    vs, us = np.nonzero(frame.ids == render.ID_MATTRESS)
    P = pixel_to_world_with_depth(np.c_[us, vs], obs.depth_m[vs, us], obs.intrinsics, obs.T_world_camera)
    assert np.abs(P[:, 2] - MATTRESS_TOP_Z_M).max() < 1e-4
    # cloth pixels deproject onto the flat cloth, and reproject to the same pixel
    vs, us = np.nonzero(frame.ids == render.ID_CLOTH)
    P = pixel_to_world_with_depth(np.c_[us, vs], obs.depth_m[vs, us], obs.intrinsics, obs.T_world_camera)
    z_cloth = towel.ground_truth.node_positions()[:, 2].mean()
    assert np.abs(P[:, 2] - z_cloth).max() < 2e-3
    uv = world_to_pixel(P, obs.intrinsics, obs.T_world_camera)
    assert np.abs(uv - np.c_[us, vs]).max() < 0.01  # float32 depth
    # the rendered mask sits where perception.camera projects the garment: centroid within 1 px
    tmpl = towel.model.template_mask(obs.intrinsics, obs.T_world_camera, towel.scene.cloth.pose)
    c_render = np.array([us.mean(), vs.mean()])
    tv, tu = np.nonzero(tmpl)
    assert np.linalg.norm(c_render - [tu.mean(), tv.mean()]) <= 1.0
    # corners: each keypoint's projection is on a cloth pixel (within 1 px)
    kp = towel.ground_truth.keypoints()
    for name, p in kp.items():
        u, v = np.rint(world_to_pixel(p[None], obs.intrinsics, obs.T_world_camera)[0]).astype(int)
        assert (frame.ids[v - 1:v + 2, u - 1:u + 2] == render.ID_CLOTH).any(), name


@pytest.mark.parametrize("garment", ["tshirt", "towel", "tshirt_unseen"])
def test_flat_garment_covers_its_template(garment):
    w = make_sim_world(garment)
    try:
        assert w.coverage() >= 0.98
        obs = w.camera.capture()
        cloth = w.camera.frame().ids == render.ID_CLOTH
        assert obs.gray[cloth].mean() > obs.gray[~cloth].mean() + 80  # bright garment on a dark mattress
    finally:
        w.close()


def test_reset_drops_into_a_pile_deterministically():
    w = make_sim_world("tshirt")
    try:
        w.reset_scene(3)
        X1 = w.ground_truth.node_positions()
        cov = w.coverage()
        assert 0.2 <= cov <= 0.8
        assert w.scene.frozen, "the reset ends with the cloth at rest"
        assert X1[:, 2].min() > MATTRESS_TOP_Z_M - 0.005
        t1 = w.robot.now()
        w.reset_scene(3)
        np.testing.assert_array_equal(w.ground_truth.node_positions(), X1)  # bit-identical
        assert w.robot.now() == t1
    finally:
        w.close()


def test_another_seed_gives_another_pile(towel):
    towel.reset_scene(1)
    X1 = towel.ground_truth.node_positions()
    towel.reset_scene(2)
    assert np.abs(towel.ground_truth.node_positions() - X1).max() > 0.01


def test_two_worlds_coexist(towel):
    other = make_sim_world("towel", **SMALL_TOWEL)
    try:
        X0 = other.ground_truth.node_positions()
        kp = towel.ground_truth.keypoints()["corner_top_left"]
        towel.scene.grippers["left"].pos = kp.copy()
        towel.scene.close_gripper("left", (kp, (0, 0, 0, 1)))
        towel.scene.drive_grippers({"left": kp + [0, 0, 0.3]}, 0.3)
        assert towel.ground_truth.node_positions()[:, 2].max() > 0.3
        np.testing.assert_array_equal(other.ground_truth.node_positions(), X0)
        assert other.scene.cid != towel.scene.cid
    finally:
        other.close()


def test_two_arm_grasp_lifts_and_release_drops(towel):
    sc, gt = towel.scene, towel.ground_truth
    kp = gt.keypoints()
    L, R = kp["corner_bottom_left"], kp["corner_bottom_right"]
    for arm, p in (("left", L), ("right", R)):
        sc.grippers[arm].pos = p.copy()
        assert sc.close_gripper(arm, (p, (0, 0, 0, 1))) >= 1
        assert towel.robot.holding(arm)
    up = np.array([0, 0, 0.45])
    sc.drive_grippers({"left": L + up, "right": R + up}, 1.0)
    X = gt.node_positions()
    assert X[:, 2].max() > 0.45 and X[:, 2].min() > MATTRESS_TOP_Z_M + 0.1  # all of it hangs in the air
    slack = towel.robot.tension()
    mid, d = (L + R) / 2 + up, (R - L) / np.linalg.norm(R - L)
    gap = np.linalg.norm(R - L) * 1.04
    sc.drive_grippers({"left": mid - d * gap / 2, "right": mid + d * gap / 2}, 0.4)
    taut = towel.robot.tension()
    assert taut > slack + 0.5, (slack, taut)
    sc.open_gripper("left")  # scripted gripper bodies: open through the scene, not the robot (TCP-driven)
    assert towel.robot.tension() == 0.0 and not towel.robot.holding("left")
    sc.open_gripper("right")
    assert sc.settle()
    X = gt.node_positions()
    assert X[:, 2].max() < MATTRESS_TOP_Z_M + 0.08


def test_closing_over_nothing_grasps_nothing(towel):
    assert towel.robot.set_gripper("left", True) is False  # home pose: TCP 20 cm above the mattress
    sc = towel.scene
    empty = np.array([0.3, 0.42, MATTRESS_TOP_Z_M + 0.005])  # on the mattress, far from the towel
    sc.grippers["right"].pos = empty
    assert sc.close_gripper("right", (empty, (0, 0, 0, 1))) == 0
    assert not towel.robot.holding("right") and towel.robot.tension() == 0.0


def test_single_layer_grasp_ignores_the_fold_below(towel):
    from world.sim.grasp import select_grasp_nodes

    X = towel.ground_truth.node_positions()
    rest = towel.scene.cloth.rest_nodes
    # fold: put a far node right under the seed node; it must not be selected
    seed = towel.model.keypoints["corner_top_left"]
    far = towel.model.keypoints["corner_bottom_right"]
    X = X.copy()
    X[far] = X[seed] - [0, 0, 0.004]
    sel = select_grasp_nodes(X, rest, X[seed] + [0, 0, 0.002], 0.03, 1.5)
    assert seed in sel and far not in sel


def _checked(q):
    t = np.arange(len(q)) / 250.0
    tr = JointTrajectory(t, q, np.gradient(q, t, axis=0))
    return JointTrajectory(tr.t_s, tr.q, tr.qd, tr.fingerprint(), "test")


def test_execute_refuses_unchecked_and_follows_checked(towel):
    q = np.linspace(HOME_Q, HOME_Q + 0.2, 100)
    unchecked = JointTrajectory(np.arange(100) / 250.0, q, np.zeros_like(q))
    res = towel.robot.execute(unchecked)
    assert not res.ok and res.reason == "refused"
    np.testing.assert_array_equal(towel.robot.joint_positions(), HOME_Q)
    res = towel.robot.execute(_checked(np.linspace(HOME_Q + 0.1, HOME_Q, 10)))
    assert res.reason == "refused"  # does not start at the current joints
    t0 = towel.robot.now()
    tcp0 = towel.scene.tcp_pose("left")[0]
    res = towel.robot.execute(_checked(q))
    assert res.ok, res
    assert res.duration_s == pytest.approx(99 / 250.0, abs=0.005)
    assert towel.robot.now() - t0 == pytest.approx(res.duration_s)
    np.testing.assert_allclose(towel.robot.joint_positions(), HOME_Q + 0.2)
    assert np.linalg.norm(towel.scene.tcp_pose("left")[0] - tcp0) > 0.02
    towel.robot.wait(0.5)
    assert towel.robot.now() - t0 == pytest.approx(res.duration_s + 0.5, abs=1e-9)


def test_watchdog_detects_an_exploded_cloth(towel):
    cloth = towel.scene.cloth
    X = towel.ground_truth.node_positions()
    cloth.check(X, 0)
    for bad, msg in ((np.where(np.arange(len(X))[:, None] == 3, np.nan, X), "non-finite"),
                     (X + [0, 0, 5.0], "from the origin"), (X - [0, 0, 0.1], "tunnelled"),
                     (X + [0.5, 0, 0], "left the mattress"),
                     (X * [1, 1, 1] + np.c_[np.zeros((len(X), 2)), np.arange(len(X)) * 0.2 % 1.0], "strain")):
        with pytest.raises(ClothUnstableError, match=msg):
            cloth.check(bad, 7)


def test_tearing_the_cloth_apart_is_reported_not_rendered(towel):
    sc = towel.scene
    kp = towel.ground_truth.keypoints()
    L, R = kp["corner_bottom_left"], kp["corner_bottom_right"]
    for arm, p in (("left", L), ("right", R)):
        sc.grippers[arm].pos = p.copy()
        sc.close_gripper(arm, (p, (0, 0, 0, 1)))
    with pytest.raises(ClothUnstableError):
        sc.drive_grippers({"left": L + [0, 1.2, 0.3], "right": R + [0, -1.2, 0.3]}, 0.15)


def test_execute_reports_cloth_unstable(towel, monkeypatch):
    sc = towel.scene
    kp = towel.ground_truth.keypoints()["corner_top_left"]
    sc.close_gripper("left", (kp, (0, 0, 0, 1)))  # holding: the robot must step the physics

    def boom(*a, **k):
        raise ClothUnstableError("test", 1)

    monkeypatch.setattr(sc, "step", boom)
    res = towel.robot.execute(_checked(np.linspace(HOME_Q, HOME_Q + 0.05, 20)))
    assert not res.ok and res.reason == "cloth_unstable"


def test_folded_layers_lie_on_each_other_with_self_collision():
    w = make_sim_world("towel", self_collision=True, **SMALL_TOWEL)
    try:
        sc, gt = w.scene, w.ground_truth
        assert sc.dt_s == pytest.approx(1 / 1000)  # self-collision brings its stable step
        kp = gt.keypoints()
        picks = {"left": kp["corner_bottom_left"], "right": kp["corner_top_left"]}
        F = gt.flat_node_positions()
        c = F.mean(axis=0)
        axis = (kp["corner_bottom_right"] - kp["corner_bottom_left"])[:2]
        axis /= np.linalg.norm(axis)
        for a, p in picks.items():
            sc.grippers[a].pos = p.copy()
            assert sc.close_gripper(a, (p, (0, 0, 0, 1))) >= 1
        goal = {a: np.r_[p[:2] - 2 * ((p[:2] - c[:2]) @ axis) * axis, p[2]] for a, p in picks.items()}
        n = 16
        for k in range(1, n + 1):  # half-ellipse arc, apex half the half-width
            s = k / n
            sc.drive_grippers({a: picks[a] + s * (goal[a] - picks[a]) + 0.125 * np.sin(np.pi * s) * np.r_[0, 0, 1.0]
                               for a in goal}, 2.0 / n)
        sc.open_gripper("left")
        sc.open_gripper("right")
        sc.settle()
        X = gt.node_positions()
        along = (F[:, :2] - c[:2]) @ axis
        top, bottom = X[along < -0.03], X[along > 0.03]
        d = np.linalg.norm(top[:, None, :2] - bottom[None, :, :2], axis=2)
        over = d.min(axis=1) < 0.015
        gap = top[over, 2] - bottom[d.argmin(axis=1)[over], 2]
        assert over.sum() > 20
        assert (gap > 0.004).mean() > 0.9  # the top layer rests on the bottom one (gap ~2x the margin)
        assert 0.45 < w.coverage() < 0.65  # folded in half
    finally:
        w.close()


def test_reset_retries_an_unstable_drop_then_gives_up(towel, monkeypatch):
    original, calls = type(towel)._reset_once, []

    def flaky(self, rng):
        calls.append(rng)
        if len(calls) == 1:
            raise ClothUnstableError("test blow-up", 5)
        return original(self, rng)

    monkeypatch.setattr(type(towel), "_reset_once", flaky)
    towel.reset_scene(1)
    assert len(calls) == 2 and towel.scene.frozen

    def always(self, rng):
        raise ClothUnstableError("test blow-up", 5)

    monkeypatch.setattr(type(towel), "_reset_once", always)
    with pytest.raises(ClothUnstableError, match="test blow-up"):
        towel.reset_scene(1)


def test_stack_grasp_takes_every_layer_of_a_flat_fold_but_one_layer_of_a_pile(towel):
    from world.sim.grasp import select_grasp_nodes

    X = towel.ground_truth.node_positions().copy()
    rest = towel.scene.cloth.rest_nodes
    seed = towel.model.keypoints["corner_top_left"]
    far = towel.model.keypoints["corner_bottom_right"]
    X[far] = X[seed] + [0.003, 0, 0.004]  # a folded-over corner lying flat on the seed: a flat stack
    assert far in select_grasp_nodes(X, rest, X[seed] + [0, 0, 0.002], 0.03, 1.5, stack_height_m=0.02)
    assert far not in select_grasp_nodes(X, rest, X[seed] + [0, 0, 0.002], 0.03, 1.5, stack_height_m=0.0)
    X[far] = X[seed] + [0.003, 0, 0.025]  # 2.5 cm above: a pile, not a flat stack
    assert far not in select_grasp_nodes(X, rest, X[seed] + [0, 0, 0.012], 0.03, 1.5, stack_height_m=0.02)


def test_lay_nodes_puts_the_garment_in_a_saved_state_and_rejects_another_garments(towel):
    X = towel.ground_truth.node_positions() + np.array([0.04, -0.03, 0.0])  # the flat towel, moved
    towel.lay_nodes(X)
    assert np.abs(towel.ground_truth.node_positions() - X).max() < 0.003
    with pytest.raises(InvalidParameterError, match=f"N = {len(X)}"):
        towel.lay_nodes(X[:-1])
    with pytest.raises(InvalidParameterError, match="finite"):
        towel.lay_nodes(np.full_like(X, np.nan))
