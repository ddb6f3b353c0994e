"""The primitive workflow: ``Skill.run(action, ctx)`` = plan -> execute -> SkillResult.

Subclasses implement :meth:`Skill.plan` (pure planning, no robot motion) and may override
:meth:`Skill.replan_tail` (the fling adapts to where the stretch stopped). ``run`` executes the plan on
``ctx.robot`` and times each phase in robot time (``robot.now()``): plan, motion, gripper, settle. Expected failures
(unreachable, IK, collision, lost grasp, unstable cloth, timeout) come back as a failed SkillResult, never raised.
"""

from __future__ import annotations

import abc
import logging
import time
from dataclasses import dataclass, field
from typing import Any, ClassVar, Sequence

import numpy as np

from skills.errors import BadActionError, SkillFailure
from skills.planning import PLANNING_REASONS, MotionBackend, PlanBuilder
from skills.types import (CheckHoldStep, GripperStep, MotionPlan, Reason, ReplanStep, SkillResult, Step,
                          TrajectoryStep, WaitStep)
from world.errors import ClothUnstableError, WorldError
from world.interfaces import Robot, World
from world.types import ARMS

log = logging.getLogger(__name__)
_START_TOL_RAD = 1e-3  # Robot.execute contract: a trajectory starts within 1e-3 rad of the joint state
RETRYABLE = PLANNING_REASONS  # planning failures: try the next candidate


@dataclass
class SkillContext:
    """What a primitive needs at run time."""

    robot: Robot
    motion: MotionBackend
    rng: np.random.Generator = field(default_factory=lambda: np.random.default_rng(0))
    world: World | None = None
    garment: str = "tshirt"


def motion_of(ctx) -> MotionBackend:
    """``ctx.motion``, or the process-wide motion layer if the context brings none."""
    m = getattr(ctx, "motion", None)
    if m is None:
        from skills.planning import default_motion_backend

        m = default_motion_backend()
    return m


class Skill(abc.ABC):
    """Base of every primitive. ``params`` is the primitive's frozen params dataclass."""

    name: ClassVar[str]
    action_type: ClassVar[type]
    params_type: ClassVar[type]

    def __init__(self, params: Any = None):
        self.params = params if params is not None else self.params_type()

    # ---- to implement -------------------------------------------------------------------------------------------
    @abc.abstractmethod
    def plan(self, action: Any, ctx: SkillContext, q_start: np.ndarray | None = None) -> MotionPlan:
        """The full MotionPlan from ``q_start`` (default: the robot's joint state); nothing moves.

        Raises SkillFailure for an expected failure. Implementations start with ``b = self.builder(...)``, append
        steps and return ``b.plan``.
        """

    def replan_tail(self, plan: MotionPlan, index: int, q_now: np.ndarray,
                                ctx: SkillContext) -> list[Step]:
        """Steps to run after step ``index`` (a stretch that stopped early on tension, or a ReplanStep) from the
        measured ``q_now``; default: replan the remaining Cartesian segments from ``q_now``."""
        b = PlanBuilder(plan.skill, motion_of(ctx), q_now)
        for s in plan.steps[index + 1:]:
            if isinstance(s, TrajectoryStep) and s.segment is not None:
                b.add_segment(s.segment)
            elif isinstance(s, TrajectoryStep):
                b.joint(s.label, s.traj.q[-1], _joint_speed(s))
            else:
                b.plan.steps.append(s)
        return b.plan.steps

    # ---- the workflow -------------------------------------------------------------------------------------------
    def coerce_action(self, action: Any) -> Any:
        """The typed action for ``action``: itself, or one built from a generic action object (the executive's
        ``Action``: ``pose_1``/``pose_2`` as PlanarPose or (x, y, yaw[, z]) tuples, extras in ``details``)."""
        if isinstance(action, self.action_type):
            return action
        make = getattr(self.action_type, "from_generic", None)
        if make is not None and hasattr(action, "pose_1"):
            try:
                return make(action)
            except (TypeError, ValueError, KeyError) as e:
                raise BadActionError(self.name, self.action_type, action) from e
        raise BadActionError(self.name, self.action_type, action)

    def builder(self, action: Any, ctx: SkillContext, q_start: np.ndarray | None = None) -> PlanBuilder:
        """A PlanBuilder starting at ``q_start`` (default: the robot's joint state), after checking the action type."""
        if not isinstance(action, self.action_type):
            raise BadActionError(self.name, self.action_type, action)
        q0 = ctx.robot.joint_positions() if q_start is None else np.asarray(q_start, dtype=float)
        return PlanBuilder(self.name, motion_of(ctx), q0)

    def run(self, action: Any, ctx: SkillContext) -> SkillResult:
        """Plan ``action`` and execute it; every expected failure comes back as a failed SkillResult."""
        return self.run_first([action], ctx)

    def run_first(self, actions: Sequence[Any], ctx: SkillContext) -> SkillResult:
        """Plan the candidates in order and execute the first that plans (the next-candidate loop).

        A candidate that fails planning with ik_failed, unreachable or collision costs no robot motion; the next
        one is tried. ``details["candidate"]`` is the index executed, ``details["rejected"]`` the reasons before it.
        """
        robot = ctx.robot
        result = SkillResult(skill=self.name, ok=False)
        t0, w0 = robot.now(), time.perf_counter()
        plan, failure, rejected = None, None, []
        for k, action in enumerate(actions):
            action = self.coerce_action(action)
            try:
                plan = self.plan(action, ctx)
                result.details["candidate"] = k
                break
            except SkillFailure as f:
                failure = f
                rejected.append(f"{f.reason.value}: {f.detail}")
                if f.reason not in RETRYABLE:
                    break
        result.details["rejected"] = rejected
        result.phase_s["plan"] = robot.now() - t0
        result.plan_wall_s = time.perf_counter() - w0
        if plan is None:
            return self._finish(result, ctx, failure or SkillFailure(Reason.UNREACHABLE, "no candidate given"))
        result.plan = plan
        try:
            self._execute(plan, ctx, result)
        except SkillFailure as f:
            self._recover(ctx, result, f)
            return self._finish(result, ctx, f)
        except ClothUnstableError as e:
            return self._finish(result, ctx, SkillFailure(Reason.CLOTH_UNSTABLE, str(e)))
        except WorldError as e:
            return self._finish(result, ctx, SkillFailure(Reason.HARDWARE, str(e)))
        result.ok = True
        return self._finish(result, ctx, None)

    # ---- internals ----------------------------------------------------------------------------------------------
    def _execute(self, plan: MotionPlan, ctx: SkillContext, result: SkillResult) -> None:
        robot, ph = ctx.robot, result.phase_s
        steps, i = plan.steps, 0
        cancelled = getattr(ctx, "cancelled", None)
        while i < len(steps):
            s = steps[i]
            if callable(cancelled) and cancelled():
                raise SkillFailure(Reason.CANCELLED, f"cancelled before {type(s).__name__} {s.label!r}")
            t = robot.now()
            if isinstance(s, TrajectoryStep):
                res = robot.execute(s.traj, stop_on_tension_n=s.stop_on_tension_n)
                ph["motion"] += robot.now() - t
                if not res.ok:
                    reason = res.reason if res.reason in Reason._value2member_map_ else Reason.HARDWARE
                    raise SkillFailure(Reason(reason or Reason.HARDWARE), f"{s.label}: execution failed ({res.reason})",
                                       details=res.details)
                q_now = robot.joint_positions()
                if np.max(np.abs(q_now - s.traj.q[-1])) > _START_TOL_RAD:
                    if s.stop_on_tension_n is None:
                        raise SkillFailure(Reason.HARDWARE, f"{s.label}: stopped away from its end")
                    result.details.setdefault("early_stops", []).append(s.label)
                    steps = plan.steps = self._replan(plan, steps, i, ctx, result)
            elif isinstance(s, GripperStep):
                held = robot.set_gripper(s.arm, s.closed, all_layers=s.all_layers)
                ph["gripper"] += robot.now() - t
                if s.closed and s.require_hold and not held:
                    raise SkillFailure(Reason.GRASP_FAILED, f"{s.arm} gripper closed on nothing ({s.label})",
                                       arm=s.arm)
            elif isinstance(s, CheckHoldStep):
                lost = [a for a in s.arms if not robot.holding(a)]
                if lost:
                    raise SkillFailure(Reason.GRASP_FAILED, f"cloth slipped from {', '.join(lost)} ({s.label})",
                                       arms=lost)
            elif isinstance(s, WaitStep):
                robot.wait(s.duration_s)
                ph["settle"] += robot.now() - t
            elif isinstance(s, ReplanStep):
                steps = plan.steps = self._replan(plan, steps, i, ctx, result)
            i += 1

    def _replan(self, plan: MotionPlan, steps: list, i: int, ctx: SkillContext, result: SkillResult) -> list:
        """steps[: i + 1] + the replanned tail; if that cannot be planned, drop the cloth (open both grippers) so
        the robot does not stand holding it, and fail with the planning reason."""
        robot, t, w = ctx.robot, ctx.robot.now(), time.perf_counter()
        try:
            tail = self.replan_tail(plan, i, robot.joint_positions(), ctx)
        except SkillFailure:
            result.phase_s["plan"] += robot.now() - t
            result.plan_wall_s += time.perf_counter() - w
            for arm in ARMS:
                t = robot.now()
                robot.set_gripper(arm, False)
                result.phase_s["gripper"] += robot.now() - t
            raise
        result.phase_s["plan"] += robot.now() - t
        result.plan_wall_s += time.perf_counter() - w
        return steps[: i + 1] + tail

    def _recover(self, ctx: SkillContext, result: SkillResult, f: SkillFailure) -> None:
        """After a failed grasp: open the grippers and lift both TCPs 5 cm so the next try starts clear."""
        if f.reason != Reason.GRASP_FAILED:
            return
        robot, ph = ctx.robot, result.phase_s
        try:
            for arm in ARMS:
                t = robot.now()
                robot.set_gripper(arm, False)
                ph["gripper"] += robot.now() - t
            b = PlanBuilder(self.name, motion_of(ctx), robot.joint_positions())
            tcp = b.tcp()
            lifted = {}
            for arm in ARMS:
                T = tcp[arm].copy()
                T[2, 3] += 0.05
                lifted[arm] = T
            from skills.types import HALF_SPEED
            step = b.move("recover: lift", HALF_SPEED, **lifted)
            if step is not None:
                t = robot.now()
                robot.execute(step.traj)
                ph["motion"] += robot.now() - t
        except (SkillFailure, WorldError) as e:  # recovery is best effort
            log.warning("%s: recovery after grasp failure failed: %s", self.name, e)

    def _finish(self, result: SkillResult, ctx: SkillContext, f: SkillFailure | None) -> SkillResult:
        if f is not None:
            result.ok, result.reason, result.message = False, f.reason, f.detail
            log.info("%s failed: %s", self.name, f)
        for arm in ARMS:
            try:
                result.holding[arm] = bool(ctx.robot.holding(arm))
            except WorldError:
                result.holding[arm] = False
        return result


def _joint_speed(s: TrajectoryStep):
    from skills.types import FULL_SPEED
    return FULL_SPEED
