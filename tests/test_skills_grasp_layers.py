"""Which grasps take every layer of a folded stack: the fold's, the move's and the 2-second fold's regrasp do; the
smoothing primitives' (fling, pick-and-place, drag) take the top layer. The sim's grasp model reads the intent."""

import numpy as np

from skills import SkillContext
from skills.drag import Drag, DragAction
from skills.fling import Fling, FlingAction
from skills.fold import Fold, FoldAction
from skills.geometry import PlanarPose
from skills.move import Move, MoveAction
from skills.pick_and_place import PickAndPlace, PickAndPlaceAction
from skills.testing import FakeMotion, FakeRobot
from skills.types import GripperStep


def _closes(skill, action):
    plan = skill.plan(action, SkillContext(robot=FakeRobot(), motion=FakeMotion()))
    return [s.all_layers for s in plan.steps if isinstance(s, GripperStep) and s.closed and s.require_hold]


def test_folds_and_moves_take_every_layer_smoothing_takes_one():
    far = (PlanarPose(0.50, y, np.pi) for y in (0.12, -0.12))
    fold = FoldAction(PlanarPose(0.50, 0.12, np.pi), PlanarPose(0.30, 0.12, np.pi),
                      PlanarPose(0.50, -0.12, np.pi), PlanarPose(0.30, -0.12, np.pi))
    assert _closes(Fold(), fold) == [True, True]
    assert _closes(Move(), MoveAction(PlanarPose(0.45, 0.1, np.pi), PlanarPose(0.45, -0.1, np.pi), (0.05, 0.0))) \
        == [True, True]
    assert _closes(Fling(), FlingAction(*far)) == [False, False]
    assert _closes(PickAndPlace(), PickAndPlaceAction(PlanarPose(0.45, 0.1, np.pi), PlanarPose(0.35, 0.1, np.pi))) \
        == [False]
    assert not any(_closes(Drag(), DragAction(PlanarPose(0.35, 0.12, np.pi), PlanarPose(0.35, -0.12, np.pi),
                                              (0.45, 0.0))))


def test_the_sim_grasps_a_stack_only_when_asked(monkeypatch):
    from world.sim import make_sim_world
    from world.sim.grasp import Gripper

    seen = []
    monkeypatch.setattr(Gripper, "close", lambda self, cloth, X, r, f, stack=0.0: seen.append(stack) or 0)
    world = make_sim_world("towel", seed=0)
    try:
        world.robot.set_gripper("left", True, all_layers=True)
        world.robot.set_gripper("left", True)
        assert seen == [world.scene.params.stack_grasp_height_m, 0.0] and seen[0] > 0
    finally:
        world.close()
