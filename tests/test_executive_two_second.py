"""The 2-second fold in the executive: which line the facade hands the skill, and the shift that brings an
unplannable fold into the arms' band."""

from __future__ import annotations

import numpy as np
import pytest
from py_trees.common import Status

from executive_fakes import clear_blackboard, fake_skills, make_ctx, run_tree_file  # noqa: F401  (fixture)


@pytest.mark.parametrize("rotated", [False, True])
def test_two_second_fold_grasps_p1_on_the_robots_left(rotated):
    """The skill's left arm takes p1: the facade picks the 2s line whose shoulder lies image-left, however the
    shirt lies (an upright shirt's left line, a 180-degree turned shirt's right one)."""
    from executive.adapters.perception import PerceptionFacade
    from perception.instructions import load_instruction
    from world.types import PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

    mask = load_instruction("tshirt").template_net()
    mask = mask[::-1, ::-1].copy() if rotated else mask
    obs = Observation((mask * 200).astype(np.uint8), np.full(mask.shape, 1.0, np.float32), network_intrinsics(),
                      PHOXI_T_WORLD_CAMERA, 0.0)
    f = PerceptionFacade(None, garment="tshirt", flat_area_px=float(mask.sum()))
    reg = f.register_instruction(mask, obs, "2s")
    a = f.fold_action(reg, 0, mask, obs)
    assert a.primitive == "two_second_fold" and reg.alternative == (1 if rotated else 0)
    assert a.pose_1.y > 0.05 and a.pixel_poses[0][0] < 128  # p1 on the robot's left (+y, image left)
    assert (a.pixel_poses[0][1] > a.pixel_poses[1][1]) == rotated  # p1 is the shoulder: far unless turned


def test_facade_prefers_the_garment_specific_two_second_template():
    from executive.adapters.perception import PerceptionFacade

    f = PerceptionFacade(None, garment="tshirt")
    assert f.instruction("2s").name == "2s-tshirt" and f.instruction("").name == "tshirt"
    assert PerceptionFacade(None, garment="towel").instruction("2s").name == "2s"  # the authors' real shirt


@pytest.mark.parametrize("shift_helps,folded", [(True, True), (False, False)])
def test_an_unplannable_two_second_fold_shifts_the_garment_and_folds_again(shift_helps, folded):
    from executive_fakes import FakePerception, FakePolicy

    perception = FakePerception(lines=1, shift=(shift_helps,))
    ctx = make_ctx(policy=FakePolicy([]), skills=fake_skills({"two_second_fold": ["collision"]}, ticks=1),
                   perception=perception)
    root = run_tree_file("two_second_fold", ctx)
    assert len(ctx.skills["two_second_fold"].runs) == (2 if shift_helps else 1)
    assert len(ctx.skills["move"].runs) == (1 if shift_helps else 0)
    assert (root.status == Status.SUCCESS) == folded and ctx.metrics.folded == folded
    if shift_helps:
        assert perception.fold_plans == 2  # planned again on the image after the shift
    else:  # the episode ends with the shift's reason, not the grasp-failure branch's guard
        from executive.runner import failure_reason

        assert failure_reason(root).startswith("PlanShiftFor2s")


@pytest.mark.parametrize("xs,dx", [
    ((0.50, 0.13), 0.07),     # lay-down near the body (t-shirt seed 0): away by 7 cm, to x 0.20 m
    ((0.30, 0.25), 0.0),      # both in the band: nothing to do
    ((0.66, 0.40), -0.04),    # grasp too far: toward the robot
    ((0.64, 0.15), 0.0),      # spans more than the band: no shift fits both
])
def test_two_second_shift_brings_grasp_and_lay_down_into_the_band(xs, dx):
    from executive.adapters.two_second import two_second_shift
    from executive.ports import Action

    a = Action("two_second_fold", (xs[0], 0.1, 0.0), (xs[1], -0.1, 0.0), 1.0)
    assert two_second_shift(a) == pytest.approx(dx)


def test_a_retried_two_second_fold_that_does_not_plan_goes_to_the_shift():
    from executive_fakes import FakePerception, FakePolicy

    perception = FakePerception(lines=1, shift=(True,))
    ctx = make_ctx(policy=FakePolicy([]), skills=fake_skills({"two_second_fold": ["grasp_failed", "collision"]},
                                                             ticks=1), perception=perception)
    root = run_tree_file("two_second_fold", ctx)
    assert root.status == Status.SUCCESS and len(ctx.skills["move"].runs) == 1  # the shift, not a second retry
    assert len(ctx.skills["two_second_fold"].runs) == 3 and perception.fold_plans == 3


@pytest.mark.parametrize("outcomes,runs,folded", [
    (["grasp_failed"], 2, True),                                  # one failed grasp: planned again, folded
    (["grasp_failed", "grasp_failed", "grasp_failed"], 3, False),  # the fold_retries (2) spent: the episode fails
])
def test_a_two_second_fold_whose_grasp_fails_is_planned_again_and_retried(outcomes, runs, folded):
    from executive_fakes import FakePerception, FakePolicy

    perception = FakePerception(lines=1)
    ctx = make_ctx(policy=FakePolicy([]), skills=fake_skills({"two_second_fold": outcomes}, ticks=1),
                   perception=perception)
    root = run_tree_file("two_second_fold", ctx)
    assert len(ctx.skills["two_second_fold"].runs) == runs and not ctx.skills["move"].runs
    assert (root.status == Status.SUCCESS) == folded and ctx.metrics.folded == folded
    assert perception.fold_plans == runs  # each retry on a fresh image
