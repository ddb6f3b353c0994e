"""Primitives against the mock world backend (the executive's robot-free path) with the real motion layer."""

import numpy as np
import pytest

pytest.importorskip("placo")

from skills import (Drag, DragAction, Fling, FlingAction, Home, HomeAction, PlanarPose, SkillContext)  # noqa: E402


@pytest.fixture
def ctx():
    from world.backends import make_world

    w = make_world("mock")
    w.connect()
    yield SkillContext(robot=w.robot, motion=None, world=w)  # motion None: the shared motion layer
    w.close()


@pytest.mark.slow
def test_fling_drag_home_on_the_mock_world(ctx):
    res = Fling().run(FlingAction(PlanarPose(0.45, 0.12, np.pi), PlanarPose(0.45, -0.12, np.pi)), ctx)
    assert res.ok, res.message
    assert res.plan.trajectories and all(s.traj.is_checked for s in res.plan.trajectories)
    assert res.phase_s["motion"] > 3.0
    res = Drag().run(DragAction(PlanarPose(0.35, 0.12, np.pi), PlanarPose(0.35, -0.12, np.pi), (0.45, 0.0)), ctx)
    assert res.ok, res.message
    res = Home().run(HomeAction(), ctx)
    assert res.ok, res.message
    from world.types import HOME_Q
    np.testing.assert_allclose(ctx.robot.joint_positions(), HOME_Q, atol=1e-6)
