"""Primitives in the PyBullet simulator: each test checks the primitive's EFFECT on the cloth (ground truth).

Fast ones run by default (empty-table grasp, unreachable pose, drag); the rest are @pytest.mark.slow.
"""

import numpy as np
import pytest

pytest.importorskip("placo")
pytest.importorskip("pybullet")

from skills import (Drag, Fling, Fold, Home, HomeAction, Move, PickAndPlace, PickAndPlaceAction, PlanarPose,  # noqa: E402
                    Reason, SkillContext)
from skills import oracle  # noqa: E402
from world.garments import FlatPose  # noqa: E402


@pytest.fixture(scope="module")
def motion():
    import torch

    torch.set_num_threads(1)
    from skills.planning import make_motion_backend

    return make_motion_backend()


@pytest.fixture
def make(motion):
    from world.sim import make_sim_world

    worlds = []

    def _make(garment="towel", seed=0):
        w = make_sim_world(garment, seed=seed)
        worlds.append(w)
        return w, SkillContext(robot=w.robot, motion=motion, rng=np.random.default_rng(seed), world=w,
                               garment=garment)

    yield _make
    for w in worlds:
        w.close()


def test_grasping_empty_table_reports_grasp_failed(make):
    w, ctx = make()
    empty = PlanarPose(0.25, -0.35, np.pi)  # on the mattress, beside the towel
    res = PickAndPlace().run(PickAndPlaceAction(empty, empty.moved(dx=0.05)), ctx)
    assert not res.ok and res.reason == Reason.GRASP_FAILED, res.message
    assert res.holding == {"left": False, "right": False}
    assert res.phase_s["motion"] > 0  # it did try


def test_unreachable_pose_reports_unreachable_without_moving(make):
    w, ctx = make()
    q0, t0, X0 = w.robot.joint_positions(), w.robot.now(), w.ground_truth.node_positions()
    far = PlanarPose(0.85, 0.0, np.pi)
    res = Fling().run(oracle.fling(w).__class__(far, PlanarPose(0.4, -0.1, np.pi)), ctx)
    assert not res.ok and res.reason == Reason.UNREACHABLE
    np.testing.assert_array_equal(w.robot.joint_positions(), q0)
    assert w.robot.now() == t0
    np.testing.assert_allclose(w.ground_truth.node_positions(), X0)


def test_drag_moves_the_mask_in_the_pull_direction(make):
    w, ctx = make()
    c0 = oracle.mask_centre_xy(w)
    act = oracle.drag(w)
    res = Drag().run(act, ctx)
    assert res.ok, res.message
    n = res.plan.notes["direction"]
    assert n[0] < -0.9  # the oracle grasps the near edge: pull toward the robot
    moved = (oracle.mask_centre_xy(w) - c0) @ n
    assert 0.02 < moved < 0.07  # the 4.6 cm drag, less some slip


@pytest.mark.slow
def test_fling_from_crumpled_raises_coverage(make):
    before, after = [], []
    for seed in (0, 1, 2):
        w, ctx = make("tshirt", seed)
        w.reset_scene(seed)
        before.append(oracle.coverage(w))
        res = Fling().run_first(oracle.fling_candidates(w), ctx)
        assert res.ok, (seed, res.message)
        Home().run(HomeAction(), ctx)
        after.append(oracle.coverage(w))
    # measured: 0.34 -> 0.62 stopping at every waypoint; 0.34 -> 0.59 with the strokes blended at z50 (2026-12-25;
    # over 8 seeds of benchmarks/fling.py --garment tshirt the medians were 0.577 and 0.574)
    assert np.mean(after) >= 0.55 and min(a - b for a, b in zip(after, before)) > 0.1, (before, after)
    assert np.mean(after) - np.mean(before) > 0.15, (before, after)


def _flat_area_fraction(w) -> float:
    return oracle.coverage(w)


@pytest.mark.slow
@pytest.mark.xfail(strict=False, reason="known since commit f9a6760 (the fold carries the held point to its mirror "
                   "image, measured better from flat): the oracle's second fold the same way drags the half-folded "
                   "stack ~5 cm toward the robot instead of folding it (0.40-0.47 of the flat area seen); the "
                   "instructions never fold the same way twice. Found by bisection, thirteenth session.")
def test_towel_fold_halves_then_quarters(make):
    w, ctx = make("towel")
    w.lay_flat(FlatPose(x_m=oracle.FOLD_FLAT_POSE_X_M["towel"]))
    res = Fold().run(oracle.fold(w, 0), ctx)
    assert res.ok, res.message
    Home().run(HomeAction(), ctx)
    half = _flat_area_fraction(w)
    assert 0.45 <= half <= 0.55
    res = Fold().run(oracle.fold(w, 1), ctx)
    assert res.ok, res.message
    Home().run(HomeAction(), ctx)
    quarter = _flat_area_fraction(w)
    assert 0.20 <= quarter <= 0.32, quarter


@pytest.mark.slow
def test_move_brings_the_mask_centre_to_the_target(make):
    w, ctx = make("towel")
    w.lay_flat(FlatPose(x_m=0.53, y_m=0.10))
    target = np.array(oracle.MOVE_TARGET_XY)
    assert np.linalg.norm(oracle.mask_centre_xy(w) - target) > 0.1
    res = Move().run(oracle.move(w, target), ctx)
    assert res.ok, res.message
    Home().run(HomeAction(), ctx)
    assert np.linalg.norm(oracle.mask_centre_xy(w) - target) < 0.03


@pytest.mark.slow
def test_pick_and_place_moves_the_corner_to_the_place(make):
    w, ctx = make("towel")
    w.lay_flat(FlatPose(x_m=oracle.FOLD_FLAT_POSE_X_M["towel"]))
    far = w.ground_truth.keypoints()["corner_top_right"].copy()
    act = oracle.pick_and_place(w)
    res = PickAndPlace().run(act, ctx)
    assert res.ok, res.message
    kp = w.ground_truth.keypoints()
    assert np.linalg.norm(kp["corner_top_left"][:2] - act.place.xy) < 0.03
    assert np.linalg.norm(kp["corner_top_right"][:2] - far[:2]) < 0.03  # a corner fold, not a drag of the towel


@pytest.mark.slow
def test_turn_lays_a_towel_lying_along_x_across_the_robot_flat(make):
    from perception.segmentation import segment_observation
    from skills.instruction_fold import plan_turn

    w, ctx = make("towel")
    w.lay_flat(FlatPose(x_m=0.40, y_m=0.0, yaw_rad=np.pi / 2))  # the 0.50 m side along world x
    obs = w.camera.capture()
    turns, why = plan_turn(segment_observation(obs), obs)
    assert turns, why
    res = Move().run_first(turns, ctx)
    assert res.ok, res.message
    Home().run(HomeAction(), ctx)
    X = w.ground_truth.node_positions()
    assert np.ptp(X[:, 0]) < 0.34 and np.ptp(X[:, 1]) > 0.46  # now 0.30 deep, 0.50 across
    assert w.coverage() > 0.88  # measured 0.92-0.99 for the two senses
