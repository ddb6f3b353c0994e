"""Building a MotionPlan: Cartesian segments -> the motion layer -> checked joint trajectories.

:class:`MotionBackend` is the part of ``skills.motion`` the primitives use; :func:`motion_backend` adapts the motion
layer's planner to it (one place to change if that API moves). :class:`PlanBuilder` chains segments: each one is
planned from the joint state the previous one ends in, so the whole plan exists before anything moves.
"""

from __future__ import annotations

import logging
from functools import lru_cache
from typing import Protocol

import numpy as np

from skills.errors import SkillFailure
from skills.grasp import GraspParams, GraspWaypoints
from skills.types import (CartesianSegment, CheckHoldStep, GripperStep, MotionPlan, Reason, Speed,
                          TrajectoryStep, WaitStep)
from world.types import HOME_Q, JointTrajectory, arm_slice


class MotionBackend(Protocol):
    """What the primitives need from the motion layer. Every returned trajectory is limit-checked."""

    def plan_segment(self, segment: CartesianSegment, q_start: np.ndarray) -> JointTrajectory: ...

    def plan_joint(self, q_goal: np.ndarray, q_start: np.ndarray, speed: Speed, label: str) -> JointTrajectory: ...

    def fk(self, q: np.ndarray) -> dict[str, np.ndarray]:  # arm -> (4, 4) T_world_tcp
        ...

    def ik(self, targets: dict[str, np.ndarray], seed: np.ndarray) -> np.ndarray:  # (14,) or raises
        ...


def failure_from_exception(exc: Exception, label: str) -> SkillFailure:
    """Map a motion-layer error to a SkillFailure reason by its type name (IK, collision, reach, limits)."""
    if isinstance(exc, SkillFailure):
        return exc
    names = " ".join(c.__name__.lower() for c in type(exc).__mro__)
    text = f"{names} {getattr(exc, 'kind', '')} {exc}".lower()
    if "collision" in text or "colliding" in text:
        reason = Reason.COLLISION
    elif "reach" in text or "workspace" in text:
        reason = Reason.UNREACHABLE
    else:
        reason = Reason.IK_FAILED
    return SkillFailure(reason, f"{label}: {exc}", error=exc)


PLANNING_REASONS = (Reason.IK_FAILED, Reason.COLLISION, Reason.UNREACHABLE)  # refused before anything moved
log = logging.getLogger(__name__)


class PlanBuilder:
    """Accumulates the steps of one MotionPlan, planning each segment from the previous segment's end."""

    def __init__(self, skill: str, motion: MotionBackend, q_start: np.ndarray):
        self.motion = motion
        self.plan = MotionPlan(skill=skill, q_start=np.asarray(q_start, dtype=float).copy())
        self.q = self.plan.q_start.copy()

    def first_that_plans(self, attempts, what: str = "variant", stop=None):
        """Call each zero-argument ``attempts[k]`` (which adds steps to this builder) until one plans. A refused one
        (IK failed, collision, unreachable) is rolled back -- steps, joint state, grasp poses -- before the next;
        ``stop(failure)`` True ends the search early. Returns (k, its value, the first refusal or None); raises the
        first refusal when none plans, any other failure at once."""
        n0, q0 = len(self.plan.steps), self.q.copy()
        poses0 = {arm: list(v) for arm, v in self.plan.grasp_poses.items()}
        first = None
        for k, attempt in enumerate(attempts):
            try:
                return k, attempt(), first
            except SkillFailure as f:
                if f.reason not in PLANNING_REASONS:
                    raise
                first = first or f
                log.debug("%s %d rejected: %s", what, k, f)
                del self.plan.steps[n0:]
                self.q = q0.copy()
                self.plan.grasp_poses = {arm: list(v) for arm, v in poses0.items()}
                if stop is not None and stop(f):
                    break
        if first is None:
            raise ValueError(f"{what}: nothing to try")
        raise first

    def tcp(self) -> dict[str, np.ndarray]:
        """TCP poses at the current end of the plan."""
        return self.motion.fk(self.q)

    def move(self, label: str, speed: Speed, stop_on_tension_n: float | None = None, free_space: bool = False,
             zone_m: float = 0.0, **waypoints: list[np.ndarray] | np.ndarray) -> TrajectoryStep | None:
        """A synchronised Cartesian move; keyword per arm (``left=[T1, T2]``), a single 4x4 is one waypoint.
        ``zone_m``: the inner waypoints are passed on corners rounded within this distance, without stopping.

        ``free_space``: nothing constrains the path between the poses (approaches, retreats, moves above the
        cloth), so if the straight TCP lines cannot be tracked (IK stuck on a branch, a collision on the way) the
        move falls back to IK at the last waypoints + a joint-space line.
        """
        wps = {arm: tuple([w] if np.ndim(w) == 2 else list(w)) for arm, w in waypoints.items() if w is not None}
        seg = CartesianSegment(wps, speed, label, stop_on_tension_n, zone_m)
        if not free_space:
            return self.add_segment(seg)
        try:
            return self.add_segment(seg)
        except SkillFailure as f:
            if f.reason not in (Reason.IK_FAILED, Reason.COLLISION):
                raise
            goal = {arm: w[-1] for arm, w in wps.items()}
            home_seed = self.q.copy()
            for arm in goal:
                home_seed[arm_slice(arm)] = HOME_Q[arm_slice(arm)]
            q_goal, err = None, None
            for seed in (self.q, home_seed):  # the current branch first, then the home posture's
                try:
                    q_goal = self.motion.ik(goal, seed)
                    break
                except Exception as exc:
                    err = exc
            if q_goal is None:
                raise failure_from_exception(err, f"{label} (joint-space fallback IK)") from err
            step = self.joint(f"{label} (joint space)", q_goal, speed)
            if step is not None:
                self.plan.steps[-1] = TrajectoryStep(step.traj, seg, step.label)
            return step

    def add_segment(self, seg: CartesianSegment) -> TrajectoryStep | None:
        try:
            traj = self.motion.plan_segment(seg, self.q)
        except NothingToPlan:
            return None
        except Exception as exc:  # the motion layer's errors become reasons here, nowhere else
            raise failure_from_exception(exc, seg.label) from exc
        step = TrajectoryStep(traj, seg, seg.label, seg.stop_on_tension_n)
        self.plan.steps.append(step)
        self.q = traj.q[-1].copy()
        return step

    def joint(self, label: str, q_goal: np.ndarray, speed: Speed) -> TrajectoryStep | None:
        return self._joint_step(self.motion.plan_joint, label, q_goal, speed)

    def _joint_step(self, plan_fn, label: str, q_goal: np.ndarray, speed: Speed) -> TrajectoryStep | None:
        try:
            traj = plan_fn(np.asarray(q_goal, dtype=float), self.q, speed, label)
        except NothingToPlan:
            return None
        except Exception as exc:
            raise failure_from_exception(exc, label) from exc
        step = TrajectoryStep(traj, None, label)
        self.plan.steps.append(step)
        self.q = traj.q[-1].copy()
        return step

    def joint_around(self, label: str, q_goal: np.ndarray, speed: Speed) -> TrajectoryStep | None:
        """Like :meth:`joint`, on a collision-free joint path found by sampling when the straight line is refused
        (the motion backend's optional ``plan_joint_around``)."""
        plan_around = getattr(self.motion, "plan_joint_around", None)
        if plan_around is None:
            raise SkillFailure(Reason.UNREACHABLE, f"{label}: the motion backend plans no joint paths around obstacles")
        return self._joint_step(plan_around, label, q_goal, speed)

    def gripper(self, arm: str, closed: bool, require_hold: bool = False, label: str = "",
                all_layers: bool = False) -> None:
        self.plan.steps.append(GripperStep(arm, closed, require_hold, label, all_layers))

    def check_hold(self, *arms: str, label: str = "") -> None:
        self.plan.steps.append(CheckHoldStep(tuple(arms), label))

    def wait(self, duration_s: float, label: str = "") -> None:
        if duration_s > 0:
            self.plan.steps.append(WaitStep(float(duration_s), label))

    def grasp(self, grasps: dict[str, GraspWaypoints], p: GraspParams, label: str = "grasp",
              synchronised_approach: bool = True) -> None:
        """The common grasp for one or both arms: approach, tilt + push-in, close (must hold), settle."""
        if synchronised_approach:
            self.move(f"{label}: approach", p.approach_speed, free_space=True,
                      **{a: g.approach for a, g in grasps.items()})
            self.move(f"{label}: tilt + push in", p.grasp_speed, **{a: [g.tilt, g.push] for a, g in grasps.items()})
        else:  # one arm after the other (the reference's pick-and-place grasps each arm separately)
            for arm, g in grasps.items():
                self.move(f"{label}: approach {arm}", p.approach_speed, free_space=True, **{arm: g.approach})
            for arm, g in grasps.items():
                self.move(f"{label}: tilt + push in {arm}", p.grasp_speed, **{arm: [g.tilt, g.push]})
        for arm, g in grasps.items():  # recorded once the grasp planned (a rejected variant leaves no pose behind)
            self.plan.grasp_poses.setdefault(arm, []).append(g.push)
        for arm in grasps:
            self.gripper(arm, True, require_hold=True, label=label, all_layers=p.all_layers)
        self.wait(p.close_wait_s, "after closing")


class NothingToPlan(Exception):
    """A segment whose waypoints all equal the current poses (skipped by the builder)."""


class MotionLayerBackend:
    """:class:`MotionBackend` over ``skills.motion.MotionPlanner``: one CartesianSegment becomes one planned
    trajectory of straight-line Waypoints (the robot rests at each, or passes it in the segment's zone); an arm
    with fewer waypoints holds its last."""

    def __init__(self, planner):
        from skills.motion import planner as mp
        from skills.motion import speeds as ms

        self.planner, self._Waypoint, self._Speed = planner, mp.Waypoint, ms.Speed

    def _speed(self, s: Speed):
        return self._Speed(s.linear_mps, s.angular_radps, getattr(s, "name", ""))

    def fk(self, q: np.ndarray) -> dict[str, np.ndarray]:
        return self.planner.fk(q)

    def ik(self, targets: dict[str, np.ndarray], seed: np.ndarray) -> np.ndarray:
        return self.planner.ik(targets, seed).q

    SPEED_RETRY_SCALES = (1.0, 0.9, 0.8)  # a timing that overshoots a speed limit is retried slower

    def plan_segment(self, segment: CartesianSegment, q_start: np.ndarray) -> JointTrajectory:
        """The segment's waypoints as one checked trajectory. A timing that overshoots a speed limit is retried
        slower; a blended segment that still cannot be planned (its rounded corners cut another way past a
        collision or the workspace's edge) is planned once more stopping at every waypoint."""
        try:
            return self._plan_segment(segment, q_start, segment.zone_m)
        except Exception as e:
            # a limit the timed path breaks (it has a kind); IK along the lines is the same with or without zones
            if segment.zone_m <= 0 or isinstance(e, NothingToPlan) or not getattr(e, "kind", ""):
                raise
            log.debug("blended %r refused (%s); planned again with stops", segment.label, e)
            return self._plan_segment(segment, q_start, 0.0)

    def _plan_segment(self, segment: CartesianSegment, q_start: np.ndarray, zone_m: float) -> JointTrajectory:
        n = max(len(w) for w in segment.waypoints.values())
        for k, scale in enumerate(self.SPEED_RETRY_SCALES):
            speed = self._speed(Speed(segment.speed.linear_mps * scale, segment.speed.angular_radps * scale))
            wps = [self._Waypoint(**{a: (w[i] if i < len(w) else None) for a, w in segment.waypoints.items()},
                                  speed=speed, label=f"{segment.label} [{i}]",
                                  zone_m=zone_m if i < n - 1 else 0.0) for i in range(n)]
            try:
                return self.planner.plan_cartesian(wps, q_start, label=segment.label)
            except Exception as e:
                if "nothing to plan" in str(e):
                    raise NothingToPlan(str(e)) from e
                overshoot = getattr(e, "kind", "") in ("tcp_speed", "joint_velocity", "joint_acceleration")
                if not overshoot or k == len(self.SPEED_RETRY_SCALES) - 1:
                    raise

    def plan_joint(self, q_goal: np.ndarray, q_start: np.ndarray, speed: Speed, label: str) -> JointTrajectory:
        return self._joint(self.planner.plan_joint, q_goal, q_start, speed, label)

    def plan_joint_around(self, q_goal: np.ndarray, q_start: np.ndarray, speed: Speed, label: str) -> JointTrajectory:
        """A joint path around self-collisions (RRT-Connect, ``MotionPlanner.plan_joint_around``); optional in the
        protocol: backends without it make ``PlanBuilder.joint_around`` refuse."""
        return self._joint(self.planner.plan_joint_around, q_goal, q_start, speed, label)

    def _joint(self, plan_fn, q_goal, q_start, speed: Speed, label: str) -> JointTrajectory:
        try:
            return plan_fn(q_goal, q_start, self._speed(speed), label=label)
        except Exception as e:
            if "nothing to plan" in str(e):
                raise NothingToPlan(str(e)) from e
            raise


@lru_cache(maxsize=1)
def default_motion_backend() -> "MotionLayerBackend":
    """The process-wide backend used when a context brings none (``ctx.motion is None``)."""
    return make_motion_backend()


def make_motion_backend(dt_s: float = 0.004, ik_posture_weight: float | None = None) -> MotionLayerBackend:
    """The real motion layer (PlaCo + TOPP-RA): the shared per-process planner.

    ``ik_posture_weight`` (default None = shared planner unchanged) gives this backend its own planner whose IK
    posture task has that weight. Before the motion layer's posture-free polish phase, its IK (posture 1e-5) missed
    the 0.1 mm tolerance at the towel's far corners (0.12-0.17 mm measured 2026-12-15; 1e-6 gave 0.02-0.05 mm).
    """
    from skills.motion.planner import MotionPlanner, planner_for

    if ik_posture_weight is None:
        return MotionLayerBackend(planner_for(dt_s=dt_s))
    from skills.motion.ik import IK

    planner = MotionPlanner(dt_s=dt_s)
    planner.ik_solver = IK(str(planner.urdf), posture_weight=ik_posture_weight)
    return MotionLayerBackend(planner)
