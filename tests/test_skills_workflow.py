"""Skill.run workflow against the robot-free doubles: phases, failures as results, early-stop replanning."""

import numpy as np
import pytest

from skills import (SKILLS, Drag, DragAction, Fling, FlingAction, Fold, FoldAction, FoldParams, Home, HomeAction, Move,
                    MoveAction, PickAndPlace, PickAndPlaceAction, PlanarPose, Reason, SkillContext, make_skill)
from skills.errors import BadActionError, UnknownSkillError
from skills.fling_to_fold import FlingToFold, FlingToFoldAction
from skills.testing import FakeMotion, FakeRobot
from skills.two_second_fold import TwoSecondFold, TwoSecondFoldAction
from skills.types import GripperStep, TrajectoryStep


def ctx(robot=None, **kw):
    return SkillContext(robot=robot or FakeRobot(**kw), motion=FakeMotion())


P1, P2 = PlanarPose(0.45, 0.12, np.pi, 0.045), PlanarPose(0.45, -0.12, np.pi, 0.045)


def test_fling_runs_and_times_phases_in_robot_time():
    c = ctx()
    res = Fling().run(FlingAction(P1, P2), c)
    assert res.ok, res.message
    assert res.reason == Reason.NONE
    assert res.holding == {"left": False, "right": False}
    assert res.phase_s["motion"] > 1.0 and res.phase_s["gripper"] == pytest.approx(4 * 0.3)
    assert res.robot_time_s == pytest.approx(c.robot.now())
    # the plan keeps its Cartesian waypoints: the fling ends at the 5th waypoint, x = 0.15
    assert res.plan.waypoints("left")[-2][0, 3] == pytest.approx(0.15)


def test_fling_stretch_stops_on_tension_and_flings_there():
    c = ctx(taut_width_m=0.40)
    res = Fling().run(FlingAction(P1, P2), c)
    assert res.ok, res.message
    assert res.details["early_stops"] == ["fling: stretch"]
    yl, yr = res.plan.notes["stretched_y"]
    assert yl - yr == pytest.approx(0.40, abs=0.01)
    fling_steps = [s for s in res.plan.steps if isinstance(s, TrajectoryStep) and s.label.startswith("fling @")]
    assert fling_steps and all(w[1, 3] == pytest.approx(yl) for s in fling_steps for w in s.segment.waypoints["left"])
    assert not any(s.label == "no tension: narrow" for s in res.plan.trajectories)


def test_grasping_empty_table_reports_grasp_failed():
    c = ctx(cloth_at=lambda p: False)
    res = Fling().run(FlingAction(P1, P2), c)
    assert not res.ok and res.reason == Reason.GRASP_FAILED
    assert res.holding == {"left": False, "right": False}
    assert "recover: lift" in c.robot.executed[-1]


def test_unreachable_pose_does_not_move_the_robot():
    c = ctx()
    q0, t0 = c.robot.joint_positions(), c.robot.now()
    res = Fling().run(FlingAction(P1, PlanarPose(0.95, 0.0, 0.0)), c)
    assert not res.ok and res.reason == Reason.UNREACHABLE
    assert "outside the workspace" in res.message
    np.testing.assert_array_equal(c.robot.joint_positions(), q0)
    assert c.robot.now() == t0 and c.robot.executed == []


def test_motion_layer_errors_become_reasons():
    c = SkillContext(robot=FakeRobot(), motion=FakeMotion(reach_m=0.3))
    res = Fold().run(FoldAction(P1, P1.moved(dx=-0.1)), c)
    assert res.reason == Reason.UNREACHABLE and c.robot.executed == []
    c = ctx()
    res = Drag().run(DragAction(PlanarPose(0.4, 0.01, np.pi), PlanarPose(0.4, -0.01, np.pi), (0.5, 0.0)), c)
    assert res.reason == Reason.COLLISION


def test_wrong_action_type_is_a_bug_not_a_result():
    with pytest.raises(BadActionError, match="fling expects a FlingAction, got FoldAction"):
        Fling().run(FoldAction(P1, P2), ctx())
    with pytest.raises(UnknownSkillError, match="valid choices: drag, fling"):
        make_skill("flip")


@pytest.mark.parametrize("skill, action", [
    (PickAndPlace(), PickAndPlaceAction(P1, P1.moved(dx=-0.1), hold=PlanarPose(0.55, -0.05, np.pi / 2))),
    (PickAndPlace(), PickAndPlaceAction(P1, P1.moved(dx=-0.1))),
    (Fold(), FoldAction(P1, P1.moved(dx=-0.15), P2, P2.moved(dx=-0.15), fold_index=1)),
    (Drag(), DragAction(P1, P2, (0.55, 0.0))),
    (Move(), MoveAction(P1, P2, (-0.1, 0.0))),
    (FlingToFold(), FlingToFoldAction(P1, P2)),
    (TwoSecondFold(), TwoSecondFoldAction(PlanarPose(0.55, 0.1, 0.0), PlanarPose(0.30, 0.1, 0.0))),
    (Home(), HomeAction()),
])
def test_every_primitive_plans_and_runs(skill, action):
    c = ctx()
    res = skill.run(action, c)
    assert res.ok, (skill.name, res.message)
    assert res.plan.motion_duration_s > 0
    closes = [s for s in res.plan.steps if isinstance(s, GripperStep) and s.closed and s.require_hold]
    assert len(closes) == len(res.plan.grasp_poses.get("left", [])) + len(res.plan.grasp_poses.get("right", [])) \
        or skill.name in ("pick_and_place", "two_second_fold", "home")


def test_pick_and_place_moves_only_the_pick_arm_while_holding():
    c = ctx()
    act = PickAndPlaceAction(P1, P1.moved(dx=-0.1), hold=PlanarPose(0.55, -0.05, np.pi / 2))
    plan = PickAndPlace().plan(act, c)
    carry = next(s for s in plan.trajectories if s.label == "carry")
    assert list(carry.segment.waypoints) == [plan.notes["pick_arm"]]
    assert plan.notes["hold_arm"] == "right"


def test_registry_has_every_primitive():
    assert set(SKILLS) == {"fling", "fling_to_fold", "pick_and_place", "drag", "fold", "move", "two_second_fold",
                           "reset", "home"}


def test_generic_action_objects_are_coerced():
    from types import SimpleNamespace
    c = ctx()
    a = SimpleNamespace(primitive="drag", pose_1=(0.45, 0.12, np.pi), pose_2=(0.45, -0.12, np.pi, 0.045),
                        details={"mask_centre_xy": (0.55, 0.0)})
    res = Drag().run(a, c)
    assert res.ok, res.message
    assert res.plan.notes["direction"] == pytest.approx([-1.0, 0.0])
    with pytest.raises(BadActionError):
        Drag().run(SimpleNamespace(pose_1=(0.4, 0.1, 0.0), pose_2=(0.4, -0.1, 0.0), details={}), c)


def test_free_space_moves_fall_back_to_joint_space():
    c = SkillContext(robot=FakeRobot(), motion=FakeMotion(fail_labels=("approach",)))
    res = Fling().run(FlingAction(P1, P2), c)
    assert res.ok, res.message
    assert res.plan.steps[0].label == "fling: grasp: approach (joint space)"
    # a contact move (the push-in) has no fallback
    c = SkillContext(robot=FakeRobot(), motion=FakeMotion(fail_labels=("push in",)))
    res = Fling().run(FlingAction(P1, P2), c)
    assert res.reason == Reason.IK_FAILED and c.robot.executed == []


def test_unplannable_nominal_strokes_are_planned_after_the_stretch():
    from skills.types import ReplanStep
    c = SkillContext(robot=FakeRobot(taut_width_m=0.40), motion=FakeMotion(fail_labels=("no tension",)))
    plan = Fling().plan(FlingAction(P1, P2), c)
    assert isinstance(plan.steps[-1], ReplanStep) and "no tension" in plan.notes["nominal_tail"]
    res = Fling().run(FlingAction(P1, P2), c)
    assert res.ok, res.message
    assert res.plan.waypoints("left")[-2][0, 3] == pytest.approx(0.15)  # flung from the measured stretch


def test_failed_replan_drops_the_cloth():
    c = SkillContext(robot=FakeRobot(), motion=FakeMotion(fail_labels=("no tension", "fling @")))
    res = Fling().run(FlingAction(P1, P2), c)  # no tension: the stretch runs to its end, then nothing plans
    assert res.reason == Reason.IK_FAILED
    assert res.holding == {"left": False, "right": False}


@pytest.mark.parametrize("skill, action, labels, zone", [
    (Fling(), FlingAction(P1, P2), ("fling: lift",), 0.02),
    (Fling(), FlingAction(P1, P2), ("fling @ 1.00 m/s", "fling @ 0.10 m/s"), 0.05),
    (FlingToFold(), FlingToFoldAction(P1, P2), ("fling-to-fold: lay down",), 0.05),
    (Fold(FoldParams(carry_zone_m=0.02)), FoldAction(P1, P1.moved(dx=-0.15), P2, P2.moved(dx=-0.15), fold_index=1),
     ("fold: carry",), 0.02),
    (PickAndPlace(), PickAndPlaceAction(P1, P1.moved(dx=-0.1)), ("carry",), 0.02),
    (Drag(), DragAction(P1, P2, (0.55, 0.0)), ("drag",), 0.015),
    (Move(), MoveAction(P1, P2, (-0.1, 0.0)), ("move: drag to target",), 0.015),
    (TwoSecondFold(), TwoSecondFoldAction(P1.moved(dx=-0.1), P2.moved(dx=-0.1)), ("2s: put down",), 0.02),
])
def test_multi_waypoint_moves_are_blended_at_the_reference_zones(skill, action, labels, zone):
    """The reference's RAPID zones reach the motion layer (z20 lift and carries, z50 fling strokes, z15 drags);
    the grasps' short moves stay stops."""
    steps = [s for s in skill.plan(action, ctx()).steps if isinstance(s, TrajectoryStep) and s.segment is not None]
    blended = {s.label: s.segment.zone_m for s in steps if s.segment.zone_m > 0}
    for label in labels:
        assert any(k.startswith(label) and v == zone for k, v in blended.items()), (label, blended)
    assert not any("grasp" in k or "push in" in k for k in blended), blended


def test_zero_zones_stop_at_every_waypoint():
    from skills.fling import FlingParams

    plan = Fling(FlingParams(lift_zone_m=0.0, stroke_zone_m=0.0)).plan(FlingAction(P1, P2), ctx())
    assert all(s.segment.zone_m == 0 for s in plan.steps if isinstance(s, TrajectoryStep) and s.segment is not None)
    # the fold's carry stops at its waypoints by default (measured better from flat than z20)
    plan = Fold().plan(FoldAction(P1, P1.moved(dx=-0.15), P2, P2.moved(dx=-0.15), fold_index=1), ctx())
    assert all(s.segment.zone_m == 0 for s in plan.steps if isinstance(s, TrajectoryStep) and s.segment is not None)
