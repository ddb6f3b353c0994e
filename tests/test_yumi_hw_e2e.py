"""End to end: a whole fold, planned by the real motion layer (PlaCo IK + TOPP-RA + limit check), runs through the
hardware world against the loopback fake controller; the fake's recorded joint stream is the plan."""

from __future__ import annotations

import numpy as np
import pytest

from test_yumi_hw_fakes import FakeEgmArm, FakeRws, write_config
from test_yumi_hw_robot import DT, _matches_within_one_period
from world.types import HOME_LEFT, HOME_RIGHT, JointTrajectory

pytest.importorskip("skills.motion.planner")
from skills import Fold, FoldAction  # noqa: E402
from skills.base import SkillContext  # noqa: E402
from skills.geometry import PlanarPose  # noqa: E402
from skills.planning import make_motion_backend  # noqa: E402
from skills.types import GripperStep, TrajectoryStep  # noqa: E402
from world.yumi_hw import make_yumi_world  # noqa: E402

# Candidate folds (both arms: pick at (x, +-y), place dx closer to the robot). The first one the motion layer can
# plan from home is run, so the test follows the motion layer's reach without depending on one exact pose.
CANDIDATES = [(0.45, 0.12, -0.10), (0.50, 0.12, -0.10), (0.45, 0.15, -0.10), (0.50, 0.15, -0.15)]


def _fold_action(ctx, q_home):
    from skills.errors import SkillFailure
    failures = []
    for x, y, dx in CANDIDATES:
        p1, p2 = PlanarPose(x, y, np.pi, 0.045), PlanarPose(x, -y, np.pi, 0.045)
        action = FoldAction(p1, p1.moved(dx=dx), p2, p2.moved(dx=dx))
        try:
            Fold().plan(action, ctx, q_start=q_home)
            return action
        except SkillFailure as e:
            failures.append(str(e))
    pytest.fail("the motion layer plans none of the candidate folds: " + " | ".join(failures))


def test_fold_planned_by_the_motion_layer_runs_on_the_fake_controller(tmp_path):
    arms = {"left": FakeEgmArm(HOME_LEFT), "right": FakeEgmArm(HOME_RIGHT)}
    rws = FakeRws(arms, object_mm={"left": 2.0, "right": 2.0})  # cloth between the fingers when they close
    cfg = write_config(tmp_path, rws.url)
    try:
        with make_yumi_world(config=cfg) as world:
            for a, arm in arms.items():
                arm.target = ("127.0.0.1", world.robot.egm_ports[a])
            ctx = SkillContext(robot=world.robot, motion=make_motion_backend(dt_s=world.robot.control_dt_s),
                               world=world)
            res = Fold().run(_fold_action(ctx, world.robot.joint_positions()), ctx)
            assert res.ok, (res.reason, res.message)
            q_end = world.robot.joint_positions()
    finally:
        rws.close()
        for arm in arms.values():
            arm.close()
    steps = [s for s in res.plan.steps if isinstance(s, TrajectoryStep)]
    assert len(steps) >= 3 and all(s.traj.is_checked for s in steps)  # the motion layer's own check
    assert sum(isinstance(s, GripperStep) for s in res.plan.steps) >= 4  # close both, open both
    assert np.max(np.abs(q_end - steps[-1].traj.q[-1])) < 1e-3
    for name, sl in (("left", slice(0, 7)), ("right", slice(7, 14))):
        arm = arms[name]
        assert len(arm.session_tm0) == len(steps)  # one EGM session per trajectory
        bounds = arm.session_tm0 + [10**12]
        for i, step in enumerate(steps):
            recs = [(tm, q) for tm, q in arm.records if bounds[i] <= tm < bounds[i + 1]]
            assert len(recs) >= step.traj.duration_s / DT - 2
            sub = JointTrajectory(step.traj.t_s, step.traj.q[:, sl], step.traj.qd[:, sl])
            ok, worst = _matches_within_one_period(recs, arm.session_tm0[i], sub)
            assert ok, f"{name} arm, step {i} ({step.label}): worst {worst:.2e} rad"
    # the two arms stream in lockstep: their sessions start on the same tick (or the next: one side's thread late by a
    # period, seen in the full suite while a two-worker bench run loaded both cores, 2026-12-25) and their records
    # cover the same ticks, but for a period one side's thread missed (seen twice under the same load)
    period = arms["left"].period_ms
    assert all(abs(a - b) <= period for a, b in zip(arms["left"].session_tm0, arms["right"].session_tm0)), \
        (arms["left"].session_tm0, arms["right"].session_tm0)
    left, right = ({tm for tm, _ in arms[a].records} for a in ("left", "right"))
    assert len(left ^ right) <= max(2, len(left) // 100), sorted(left ^ right)[:10]
    cmds = [c[2]["value"] for c in rws.calls if c[1].endswith("TRobSG/command_input")]
    assert "4" in cmds and "3" in cmds  # grip in (hold force) and move-to-open were sent
