"""The fold itself, judged by the fold-success rule: the flat towel folded along its instruction passes (slow)."""

import numpy as np
import pytest

pytestmark = pytest.mark.slow


def test_flat_towel_folded_along_its_instruction_passes_the_fold_rule():
    from executive.bench.episode import judge
    from perception.segmentation import segment_observation
    from skills import SkillContext
    from skills.instruction_fold import fold_instruction
    from skills.planning import make_motion_backend
    from world.sim import make_sim_world

    class Perception:
        def segment(self, obs):
            return segment_observation(obs).mask

    world = make_sim_world("towel", seed=0)
    try:
        motion = make_motion_backend()
        ctx = SkillContext(robot=world.robot, motion=motion, rng=np.random.default_rng(0), world=world,
                           garment="towel")
        world.lay_flat()
        rep = fold_instruction(ctx, "towel")
        assert rep.ok, [ln.message for ln in rep.lines]
        verdict, _ = judge(world, Perception(), "towel", "towel", motion)
        # measured 2026-12-15: IoU 0.85, worst keypoint 4.8 cm, highest node 5.3 cm
        assert verdict["success"], verdict["reasons"]
    finally:
        world.close()
