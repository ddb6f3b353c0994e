"""The crossing arm's roll in ``Fold`` (``FoldParams.cross_roll_rad``, off by default): which arms cross, the rolled
grasp keeps its TCP and push-in direction, and a gate fold that plans only rolled (robot-free doubles)."""

import numpy as np
import pytest

from skills import Fold, FoldAction, PlanarPose, SkillContext
from skills.testing import FakeRobot
from test_skills_folding import PICK_L, PICK_R, RecordsCarries


def _roll_about_tool_x(T: np.ndarray) -> float:
    """Roll of a tool-down pose about its own x axis (0 for ``top_down``; approximate under the grasp's tilt)."""
    from skills.geometry import top_down

    R0 = top_down(0.0, 0.0, 0.0, float(np.arctan2(T[1, 0], T[0, 0])))[:3, :3]
    Rx = R0.T @ T[:3, :3]
    return float(np.arctan2(Rx[2, 1], Rx[1, 1]))


def test_crossing_arms_are_those_whose_pick_lies_on_the_other_arms_side():
    from skills.fold import crossing_arms

    pl, pr = PlanarPose(0.45, 0.27, -0.5 * np.pi), PlanarPose(0.27, 0.27, -0.5 * np.pi)  # a gate: both picks left
    assert crossing_arms({"left": (pl, None), "right": (pr, None)}) == ("right",)
    assert crossing_arms({"left": (PICK_L, None), "right": (PICK_R, None)}) == ()
    assert crossing_arms({"left": (PICK_R, None), "right": (PICK_L, None)}) == ("left", "right")


def test_a_rolled_grasp_keeps_the_tcp_and_the_push_direction():
    from skills.fold import rolled
    from skills.grasp import grasp_waypoints

    g = grasp_waypoints(PlanarPose(0.3, 0.2, -0.5 * np.pi))
    r = rolled(g, 0.25)
    for T, U in ((g.approach, r.approach), (g.tilt, r.tilt), (g.push, r.push)):
        assert np.allclose(T[:3, 3], U[:3, 3]) and np.allclose(T[:3, 0], U[:3, 0])  # same TCP, same tool x
        assert np.degrees(np.arccos(np.clip(T[:3, 2] @ U[:3, 2], -1, 1))) == pytest.approx(np.degrees(0.25))
    assert rolled(g, 0.0) is g


def test_a_gate_fold_no_unrolled_pairing_plans_is_planned_with_the_crossing_arm_rolled():
    """Both picks on the left of the body; the right arm's grasp there plans only with its tool rolled (the
    reference's roll for reaching under the other arm); the left arm stays unrolled, the whole fold keeps the roll."""
    from skills.fold import FoldParams
    from skills.testing import FakeIKError

    class CrossingNeedsRoll(RecordsCarries):
        def plan_segment(self, segment, q_start):
            w = segment.waypoints.get("right")
            if w and segment.label.startswith("fold: grasp") and any(T[1, 3] > 0.1 for T in w) \
                    and abs(_roll_about_tool_x(w[-1])) < 0.1:
                raise FakeIKError("IK reached only self-colliding poses")
            return super().plan_segment(segment, q_start)

    far, near = PlanarPose(0.45, 0.27, -0.5 * np.pi, 0.04), PlanarPose(0.28, 0.27, -0.5 * np.pi, 0.04)
    action = FoldAction(far, PlanarPose(0.45, 0.02, -0.5 * np.pi, 0.04), near,
                        PlanarPose(0.28, 0.02, -0.5 * np.pi, 0.04), 1)
    motion = CrossingNeedsRoll()
    plan = Fold(FoldParams(cross_roll_rad=(0.25, -0.25))).plan(action, SkillContext(robot=FakeRobot(), motion=motion))
    assert plan.notes["arms"] == ("left", "right") and plan.notes["cross_roll_rad"] == pytest.approx(0.25)
    assert "self-colliding" in plan.notes["pairing_rejected"]
    assert _roll_about_tool_x(plan.grasp_poses["right"][0]) == pytest.approx(0.25, abs=0.02)
    assert _roll_about_tool_x(plan.grasp_poses["left"][0]) == pytest.approx(0.0, abs=0.02)
    carry = motion.carries[-1]  # the planned one: the right arm carries rolled (no tilt there: exact), the left not
    assert all(_roll_about_tool_x(T) == pytest.approx(0.25, abs=1e-9) for T in carry["right"])
    assert all(_roll_about_tool_x(T) == pytest.approx(0.0, abs=1e-9) for T in carry["left"])
    with pytest.raises(Exception, match="self-colliding"):  # without the rolls: no bimanual plan
        Fold(FoldParams(cross_roll_rad=())).plan(action, SkillContext(robot=FakeRobot(), motion=CrossingNeedsRoll()))
