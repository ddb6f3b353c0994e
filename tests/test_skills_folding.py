"""Fold fallbacks (robot-free) and the t-shirt instruction fold in the simulator (slow).

Robot-free: a carry the motion layer cannot track is re-planned lower / with the wrist turned / with a lower release
before the fold gives up; a fold nothing can plan fails in planning with the robot untouched; the shift rule of
the instruction loop. Slow: the 3-line t-shirt instruction (trees/instructions/tshirt.yaml, registered by
perception) from the flat t-shirt where the world lays it: every line executes, the garment ends well below its flat
area and stays on the mattress.
"""

import numpy as np
import pytest

from skills import Fold, FoldAction, PlanarPose, Reason, SkillContext
from skills.instruction_fold import InstructionFolder, InstructionFoldParams
from skills.testing import FakeMotion, FakeRobot

PICK_L, PLACE_L = PlanarPose(0.50, 0.15, np.pi, 0.045), PlanarPose(0.25, 0.15, np.pi, 0.04)
PICK_R, PLACE_R = PlanarPose(0.50, -0.15, -np.pi, 0.045), PlanarPose(0.25, -0.15, -np.pi, 0.04)


class RecordsCarries(FakeMotion):
    """Keeps the waypoints of every carry segment it plans."""

    def __init__(self, **kw):
        super().__init__(**kw)
        self.carries = []

    def plan_segment(self, segment, q_start):
        if "carry" in segment.label:
            self.carries.append(segment.waypoints)
        return super().plan_segment(segment, q_start)


class HighCarryFails(RecordsCarries):
    """IK fails on carries that rise above ``z_max_m`` (the motion layer near the robot's body)."""

    def __init__(self, z_max_m: float, **kw):
        super().__init__(**kw)
        self.z_max_m = z_max_m

    def plan_segment(self, segment, q_start):
        if "carry" in segment.label:
            z = max(T[2, 3] for w in segment.waypoints.values() for T in w)
            if z > self.z_max_m:
                from skills.testing import FakeIKError

                raise FakeIKError(f"carry apex {z:.3f} m out of reach")
        return super().plan_segment(segment, q_start)


def test_nominal_fold_keeps_the_reference_carry():
    c = SkillContext(robot=FakeRobot(), motion=HighCarryFails(z_max_m=1.0))
    plan = Fold().plan(FoldAction(PICK_L, PLACE_L, PICK_R, PLACE_R, fold_index=2), c)
    assert "carry_variant" not in plan.notes


@pytest.mark.parametrize("fold_index, apex_above_place, release_above_place", [(0, 0.04, 0.02), (1, 0.055, 0.0275),
                                                                                (2, 0.07, 0.035)])
def test_carry_height_and_release_grow_by_15_mm_per_fold(fold_index, apex_above_place, release_above_place):
    m = RecordsCarries()
    Fold().plan(FoldAction(PICK_L, PLACE_L, PICK_R, PLACE_R, fold_index=fold_index), SkillContext(FakeRobot(), m))
    (carry,) = m.carries
    for arm, place in (("left", PLACE_L), ("right", PLACE_R)):
        over, release = carry[arm][-2], carry[arm][-1]
        assert over[2, 3] == pytest.approx(place.z + apex_above_place, abs=1e-6)
        assert release[2, 3] == pytest.approx(place.z + release_above_place, abs=1e-6)


def test_carry_falls_back_to_a_lower_release_then_a_flatter_arc():
    # the nominal carry (at the reference's h = 0.10 for the third fold, arc 0.5 x 0.25 m) peaks at ~0.24 m; under a
    # 0.20 m cap the same arc with the first fold's release height (0.04) plans: a high arc is kept before the
    # release is lowered ...
    from skills.fold import FoldParams

    fold = Fold(FoldParams(arc_apex_ratio=0.5, fallback_apex_ratios=(0.25, 0.1), approach_height_step_m=0.03))
    c = SkillContext(robot=FakeRobot(), motion=HighCarryFails(z_max_m=0.20))
    v = fold.plan(FoldAction(PICK_L, PLACE_L, PICK_R, PLACE_R, fold_index=2), c).notes["carry_variant"]
    assert v["arc_apex_ratio"] == 0.5 and v["approach_height_m"] == pytest.approx(0.04)
    # ... and a lower cap also flattens the arc
    c = SkillContext(robot=FakeRobot(), motion=HighCarryFails(z_max_m=0.12))
    v = fold.plan(FoldAction(PICK_L, PLACE_L, PICK_R, PLACE_R, fold_index=2), c).notes["carry_variant"]
    assert v["arc_apex_ratio"] < 0.5 and v["approach_height_m"] == pytest.approx(0.04)


def test_fold_that_cannot_be_carried_fails_in_planning_without_moving():
    robot = FakeRobot()
    c = SkillContext(robot=robot, motion=HighCarryFails(z_max_m=0.05))
    q0 = robot.joint_positions().copy()
    res = Fold().run(FoldAction(PICK_L, PLACE_L, PICK_R, PLACE_R, fold_index=2), c)
    assert not res.ok and res.reason in (Reason.IK_FAILED, Reason.UNREACHABLE) and "carry" in res.message
    np.testing.assert_allclose(robot.joint_positions(), q0)


def test_far_pick_beyond_the_workspace_is_unreachable():
    c = SkillContext(robot=FakeRobot(), motion=FakeMotion())
    res = Fold().run(FoldAction(PlanarPose(0.72, 0.1, np.pi, 0.045), PLACE_L), c)
    assert not res.ok and res.reason == Reason.UNREACHABLE and "outside the workspace" in res.message


@pytest.mark.parametrize("pick_x, place_x, expect", [(0.56, 0.30, -0.05), (0.45, 0.20, 0.05), (0.45, 0.30, 0.0)])
def test_shift_rule_after_nothing_planned(pick_x, place_x, expect):
    a = FoldAction(PlanarPose(pick_x, 0.1, np.pi), PlanarPose(place_x, 0.1, np.pi))
    assert InstructionFolder().shift_for(a) == pytest.approx(expect)


@pytest.mark.slow
@pytest.mark.parametrize("settings", ["defaults", "own"])
def test_tshirt_instruction_folds_all_three_lines(settings):
    """With the defaults (the reference's move before a line) and with the t-shirt instruction's own settings (no
    move: its params.move_before_fold is false)."""
    pytest.importorskip("placo")
    pytest.importorskip("pybullet")
    import torch

    torch.set_num_threads(1)
    from skills.instruction_fold import fold_instruction
    from skills.planning import make_motion_backend
    from world.sim import make_sim_world
    from world.types import MATTRESS_TOP_Z_M

    w = make_sim_world("tshirt", seed=0)
    try:
        w.lay_flat()  # where the world lays the smoothed shirt: too far for the first line (the loop moves it)
        c = SkillContext(robot=w.robot, motion=make_motion_backend(), rng=np.random.default_rng(0), world=w)
        rep = fold_instruction(c, "tshirt", InstructionFoldParams() if settings == "defaults" else None)
        assert rep.ok, [ln.message for ln in rep.lines]
        assert len(rep.lines) == 3
        if settings == "defaults":
            assert rep.lines[0].moves and rep.lines[0].moves[0].ok  # the move heuristic ran before line 1
        else:
            assert not rep.lines[0].moves  # the shirt's own settings: no move before a line
        ratio = np.array(rep.area_px) / rep.area_px[0]
        assert ratio[-1] < 0.6 and np.all(np.diff(ratio) < 0.05), ratio
        X = w.ground_truth.node_positions()
        assert np.all(X[:, 2] > MATTRESS_TOP_Z_M - 0.01) and np.all(np.abs(X[:, 1]) < 0.6)
    finally:
        w.close()


@pytest.mark.slow
def test_the_side_move_drags_the_flat_towel_along_y_and_keeps_it_flat():
    """The side move before a gate fold (``plan_y_move``, off by default) on the simulator: the towel's nodes move
    by the asked shift along y, not along x, and it still lies flat."""
    pytest.importorskip("placo")
    pytest.importorskip("pybullet")
    import torch

    torch.set_num_threads(1)
    from skills import Home, HomeAction, Move
    from skills.instruction_fold import _observe
    from skills.planning import make_motion_backend
    from world.garments import FlatPose
    from world.sim import make_sim_world

    w = make_sim_world("towel", seed=0)
    try:
        w.lay_flat(FlatPose(0.40, 0.05, 0.0))  # 0.30 m deep in x, 0.50 m across
        c = SkillContext(robot=w.robot, motion=make_motion_backend(), rng=np.random.default_rng(0), world=w)
        obs, seg = _observe(c)
        X0 = w.ground_truth.node_positions()
        action = InstructionFolder().plan_y_move(seg, obs, -0.10)
        assert action is not None
        res = Move().run(action, c)
        assert res.ok, res.message
        Home().run(HomeAction(), c)
        d = w.ground_truth.node_positions() - X0
        assert np.median(d[:, 1]) == pytest.approx(-0.10, abs=0.03), np.median(d, axis=0)
        assert abs(np.median(d[:, 0])) < 0.03
        assert w.coverage() > 0.9
    finally:
        w.close()


@pytest.mark.slow
def test_two_second_fold_folds_the_flat_tshirt_on_the_mattress():
    pytest.importorskip("placo")
    pytest.importorskip("pybullet")
    import torch

    torch.set_num_threads(1)
    from skills import Home, HomeAction, TwoSecondFold, oracle
    from skills.planning import make_motion_backend
    from world.garments import FlatPose
    from world.sim import make_sim_world
    from world.types import MATTRESS_TOP_Z_M

    w = make_sim_world("tshirt", seed=0)
    try:
        w.lay_flat(FlatPose(x_m=oracle.TWO_SECOND_FLAT_POSE_X_M))
        c = SkillContext(robot=w.robot, motion=make_motion_backend(), rng=np.random.default_rng(0), world=w)
        flat = oracle.coverage(w)
        res = TwoSecondFold().run(oracle.two_second_fold(w), c)
        assert res.ok, res.message
        Home().run(HomeAction(), c)
        assert oracle.coverage(w) < 0.6 * flat  # measured 0.99 -> 0.32
        X = w.ground_truth.node_positions()
        assert np.all(X[:, 2] > MATTRESS_TOP_Z_M - 0.01)
        assert np.all((X[:, 0] > 0.1) & (X[:, 0] < 0.75) & (np.abs(X[:, 1]) < 0.5))  # on the mattress
    finally:
        w.close()


def test_fold_reach_quad_is_the_arms_reach_box_in_the_image():
    from perception.camera import pixel_to_table
    from skills.pixels import FOLD_REACH_BOX_M, fold_reach_quad
    from world.types import PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

    K = network_intrinsics()
    obs = Observation(np.zeros((192, 256), np.uint8), np.zeros((192, 256), np.float32), K, PHOXI_T_WORLD_CAMERA, 0.0)
    quad = np.array(fold_reach_quad(obs))
    xy = pixel_to_table(quad, K, PHOXI_T_WORLD_CAMERA)[:, :2]
    (x0, x1), (y0, y1) = FOLD_REACH_BOX_M
    assert np.allclose(sorted(set(np.round(xy[:, 0], 3))), [x0, x1], atol=2e-3)
    assert np.allclose(sorted(set(np.round(xy[:, 1], 3))), [y0, y1], atol=2e-3)


def test_fold_carries_the_held_point_to_its_mirror_image():
    from skills.grasp import PLACE_GRASP, grasp_waypoints, mirrored_held_place

    # folding line y = 0.05; the pick at the part's outer edge y = 0.20 pushes in toward the line (-y)
    pick = PlanarPose(0.40, 0.20, -np.pi / 2, 0.04)
    place = PlanarPose(0.40, -0.10, -np.pi / 2, 0.04)  # the pick mirrored across y = 0.05
    g = grasp_waypoints(pick, PLACE_GRASP)
    held = g.push[:2, 3]  # the cloth point between the fingers, inside the part
    goal = mirrored_held_place(pick, place, g)
    assert held[1] < pick.y  # pushed in toward the line
    assert np.allclose([goal.x, goal.y], [held[0], 2 * 0.05 - held[1]], atol=1e-9)  # its mirror image


def test_home_goes_one_arm_at_a_time_when_both_together_are_refused():
    from skills.home import Home, HomeAction, HomeParams
    from skills.testing import fake_home_q
    from world.types import arm_slice

    class TwoArmCollision(FakeMotion):
        def plan_joint(self, q_goal, q_start, speed, label):
            moved = [not np.allclose(np.asarray(q_goal)[arm_slice(a)], np.asarray(q_start)[arm_slice(a)])
                     for a in ("left", "right")]
            if all(moved):
                raise RuntimeError("collision limit violated at sample 2")  # the arms pass too close together
            return super().plan_joint(q_goal, q_start, speed, label)

    home = fake_home_q()
    q0 = home.copy()
    q0[0] += 0.05  # both arms away from home (high enough: no lift)
    q0[7] += 0.05
    skill = Home(HomeParams(q_home=tuple(home)))
    plan = skill.plan(HomeAction(), SkillContext(robot=FakeRobot(), motion=TwoArmCollision()), q_start=q0)
    assert plan.notes["one_arm_at_a_time"] == ("left", "right")
    assert np.allclose(plan.steps[-1].traj.q[-1], home)


def test_a_side_fold_whose_grasps_do_not_plan_is_planned_with_the_arms_swapped():
    from skills.testing import FakeIKError

    class LeftCannotReachNear(FakeMotion):  # the left arm's grasp near the body (x < 0.3 m) does not plan
        def plan_segment(self, segment, q_start):
            w = segment.waypoints.get("left")
            if segment.label.startswith("fold: grasp") and w and min(T[0, 3] for T in w) < 0.3:
                raise FakeIKError(f"IK did not converge on {segment.label!r}")
            return super().plan_segment(segment, q_start)

    near, far = PlanarPose(0.26, -0.15, 0.5 * np.pi, 0.04), PlanarPose(0.52, -0.25, 0.5 * np.pi, 0.04)
    action = FoldAction(near, PlanarPose(0.26, 0.05, 0.5 * np.pi, 0.04), far, PlanarPose(0.52, 0.0, 0.5 * np.pi, 0.04))
    plan = Fold().plan(action, SkillContext(robot=FakeRobot(), motion=LeftCannotReachNear()))
    assert plan.notes.get("arms_swapped") and "fold: grasp" in plan.notes["pairing_rejected"]
    from skills.fold import FoldParams

    with pytest.raises(Exception, match="fold: grasp"):
        Fold(FoldParams(try_swapped_arms=False, one_arm_in_turn=False)).plan(action, SkillContext(robot=FakeRobot(),
                                                                          motion=LeftCannotReachNear()))


def test_a_fold_whose_push_in_does_not_plan_at_the_normal_pushes_in_turned():
    from skills.fold import FoldParams
    from skills.testing import FakeIKError

    class WristFlipAtTheNormal(FakeMotion):  # the tilt + push-in crosses a wrist flip at the exact normal only
        def plan_segment(self, segment, q_start):
            if segment.label.startswith("fold: grasp: tilt"):
                yaws = [np.arctan2(T[1, 0], T[0, 0]) for w in segment.waypoints.values() for T in w]
                if any(abs(abs(y) - np.pi) < 0.1 for y in yaws):
                    raise FakeIKError("joint path not continuous along the straight segment")
            return super().plan_segment(segment, q_start)

    action = FoldAction(PICK_L, PLACE_L, PICK_R, PLACE_R)
    plan = Fold().plan(action, SkillContext(robot=FakeRobot(), motion=WristFlipAtTheNormal()))
    assert plan.notes["grasp_yaw_offset_rad"] == pytest.approx(0.35)
    assert "not continuous" in plan.notes["pairing_rejected"] and not plan.notes["arms_swapped"]
    assert {a: len(v) for a, v in plan.grasp_poses.items()} == {"left": 1, "right": 1}  # rejected try left nothing
    with pytest.raises(Exception, match="not continuous"):
        Fold(FoldParams(grasp_yaw_offsets_rad=(0.0,))).plan(
            action, SkillContext(robot=FakeRobot(), motion=WristFlipAtTheNormal()))


def test_a_side_fold_no_pairing_plans_is_folded_one_pick_after_the_other_by_the_near_arm():
    from skills.fold import FoldParams
    from skills.testing import FakeIKError

    class OneArmAtATime(FakeMotion):  # any segment moving both arms fails (the arms would collide)
        def plan_segment(self, segment, q_start):
            if len(segment.waypoints) == 2:
                raise FakeIKError(f"IK reached only self-colliding poses on {segment.label!r}")
            return super().plan_segment(segment, q_start)

    near, far = PlanarPose(0.30, -0.22, 0.5 * np.pi, 0.04), PlanarPose(0.52, -0.22, 0.5 * np.pi, 0.04)
    action = FoldAction(near, PlanarPose(0.30, -0.02, 0.5 * np.pi, 0.04), far,
                        PlanarPose(0.52, -0.02, 0.5 * np.pi, 0.04))
    plan = Fold(FoldParams(one_arm_in_turn=True)).plan(action, SkillContext(robot=FakeRobot(), motion=OneArmAtATime()))
    assert plan.notes["one_arm_in_turn"] and plan.notes["arms"] == ("right", "right")
    assert len(plan.grasp_poses["right"]) == 2 and "left" not in plan.grasp_poses
    grasps = [T[:2, 3] for T in plan.grasp_poses["right"]]
    assert np.linalg.norm(grasps[0] - near.xy) < 0.03 and np.linalg.norm(grasps[1] - far.xy) < 0.03
    with pytest.raises(Exception, match="self-colliding"):
        Fold(FoldParams(one_arm_in_turn=False)).plan(action, SkillContext(robot=FakeRobot(), motion=OneArmAtATime()))


def test_a_pairing_whose_carry_fails_leaves_no_grasp_pose_behind():
    from skills.testing import FakeIKError

    class TwoArmCarryFails(FakeMotion):  # the grasps plan with both arms, carrying together does not
        def plan_segment(self, segment, q_start):
            if "carry" in segment.label and len(segment.waypoints) == 2:
                raise FakeIKError("IK failed on the straight line (carry)")
            return super().plan_segment(segment, q_start)

    near, far = PlanarPose(0.30, -0.22, 0.5 * np.pi, 0.04), PlanarPose(0.52, -0.22, 0.5 * np.pi, 0.04)
    action = FoldAction(near, PlanarPose(0.30, -0.02, 0.5 * np.pi, 0.04), far,
                        PlanarPose(0.52, -0.02, 0.5 * np.pi, 0.04))
    from skills.fold import FoldParams

    plan = Fold(FoldParams(one_arm_in_turn=True)).plan(action, SkillContext(robot=FakeRobot(),
                                                                            motion=TwoArmCarryFails()))
    assert plan.notes["one_arm_in_turn"] and "carry" in plan.notes["pairing_rejected"]
    assert set(plan.grasp_poses) == {"right"} and len(plan.grasp_poses["right"]) == 2


def test_the_swapped_pairing_at_the_normal_comes_before_a_turned_push_in():
    from skills.grasp import gripper_yaw
    from skills.testing import FakeIKError

    near, far = PlanarPose(0.26, -0.15, 0.5 * np.pi, 0.04), PlanarPose(0.52, -0.25, 0.5 * np.pi, 0.04)
    normal_yaw = gripper_yaw(near.yaw)[0]

    class LeftNearOnlyTurned(FakeMotion):  # the left arm reaches the near pick only with the push-in turned
        def plan_segment(self, segment, q_start):
            w = segment.waypoints.get("left")
            if segment.label.startswith("fold: grasp") and w and min(T[0, 3] for T in w) < 0.3 and any(
                    abs(np.arctan2(T[1, 0], T[0, 0]) - normal_yaw) < 0.1 for T in w):
                raise FakeIKError(f"IK did not converge on {segment.label!r}")
            return super().plan_segment(segment, q_start)

    action = FoldAction(near, PlanarPose(0.26, 0.05, 0.5 * np.pi, 0.04), far, PlanarPose(0.52, 0.0, 0.5 * np.pi, 0.04))
    plan = Fold().plan(action, SkillContext(robot=FakeRobot(), motion=LeftNearOnlyTurned()))
    assert plan.notes["arms_swapped"] and plan.notes["grasp_yaw_offset_rad"] == 0.0


def test_two_second_fold_tries_other_carry_sides_when_the_first_does_not_plan():
    """Beside the middle away from the pinch first; where that does not plan, nearer the middle or on the pinch's
    side (a line along x at y = 0: the first side's carry self-collides, a later one passes, and the plan then fails
    further on, at the hang). Planning only."""
    pytest.importorskip("placo")
    pytest.importorskip("pybullet")
    from skills import SkillFailure, TwoSecondFold, TwoSecondFoldAction
    from skills.planning import make_motion_backend
    from world.sim import make_sim_world
    from world.types import MATTRESS_TOP_Z_M

    z = MATTRESS_TOP_Z_M + 0.005
    w = make_sim_world("tshirt", seed=0)
    try:
        c = SkillContext(robot=w.robot, motion=make_motion_backend(), world=w, garment="tshirt")
        def line(p1x: float, p2x: float, y: float) -> TwoSecondFoldAction:
            return TwoSecondFoldAction(PlanarPose(p1x, y, np.pi, z), PlanarPose(p2x, y, 0.0, z))

        plan = TwoSecondFold().plan(line(0.60, 0.24, 0.11), c)
        assert plan.notes["carry_side_m"] == TwoSecondFold().params.carry_side_m
        with pytest.raises(SkillFailure, match="2s: to hang"):
            TwoSecondFold().plan(line(0.56, 0.20, 0.0), c)
    finally:
        w.close()
