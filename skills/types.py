"""Plain data the primitives exchange: speeds, Cartesian segments, the MotionPlan and the SkillResult.

A :class:`MotionPlan` is inspectable without a robot: its ``steps`` are limit-checked joint trajectories interleaved
with gripper events, hold checks and waits; each trajectory step keeps the Cartesian waypoints it was planned from,
and ``grasp_poses`` lists the grasp targets per arm. :meth:`skills.base.Skill.run` executes it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from world.types import JointTrajectory


@dataclass(frozen=True)
class Speed:
    """A TCP speed limit: linear m/s and angular rad/s (the reference's RAPID speed pairs)."""

    linear_mps: float
    angular_radps: float


# Reference speeds (code facts 3.1, manipulation/experiment.py).
FULL_SPEED = Speed(0.6, 1.2 * np.pi)
HALF_SPEED = Speed(0.12, 0.24 * np.pi)
FLING_SPEED = Speed(1.0, 1.0 * np.pi)
DRAG_SPEED = Speed(0.1, 0.2 * np.pi)
STRETCH_SPEED = Speed(0.06, 0.1 * np.pi)
MOVE_CLOTHES_SPEED = Speed(0.22, 0.3 * np.pi)


class Reason(str, Enum):
    """Why a primitive did not succeed ("" on success)."""

    NONE = ""
    IK_FAILED = "ik_failed"
    UNREACHABLE = "unreachable"
    COLLISION = "collision"
    GRASP_FAILED = "grasp_failed"
    CLOTH_UNSTABLE = "cloth_unstable"
    TIMEOUT = "timeout"
    REFUSED = "refused"  # the backend refused a trajectory (a bug: plans are always checked)
    HARDWARE = "hardware"
    CANCELLED = "cancelled"  # the caller cancelled between steps (executive)


@dataclass(frozen=True, eq=False)
class CartesianSegment:
    """Waypoints (4x4 TCP poses, world frame) per arm, traversed at one speed, both arms synchronised.

    An arm missing from ``waypoints`` keeps its joints still. Both arms' lists have equal length when both move
    (the reference's SyncMoveOn requirement). ``stop_on_tension_n`` asks the robot to stop once the cloth
    tension exceeds it (the fling's stretch). ``zone_m`` > 0 blends the inner waypoints (the reference's RAPID
    zones, z20 = 0.02 m): the robot passes them on a rounded corner without stopping (``skills.motion.planner``).
    """

    waypoints: dict[str, tuple[np.ndarray, ...]]
    speed: Speed
    label: str
    stop_on_tension_n: float | None = None
    zone_m: float = 0.0


@dataclass(frozen=True, eq=False)
class TrajectoryStep:
    traj: JointTrajectory
    segment: CartesianSegment | None  # None for a joint-space move (home)
    label: str
    stop_on_tension_n: float | None = None


@dataclass(frozen=True, eq=False)
class GripperStep:
    arm: str
    closed: bool
    require_hold: bool = False  # closing must end with the gripper holding cloth, else grasp_failed
    label: str = ""
    all_layers: bool = False  # a grasp meant to take every layer of a folded stack (Robot.set_gripper)


@dataclass(frozen=True, eq=False)
class CheckHoldStep:
    """Re-check that the given arms still hold cloth (after a lift); fails with grasp_failed otherwise."""

    arms: tuple[str, ...]
    label: str = ""


@dataclass(frozen=True, eq=False)
class WaitStep:
    duration_s: float
    label: str = ""


@dataclass(frozen=True, eq=False)
class ReplanStep:
    """Plan the rest here, from the measured joint state (``Skill.replan_tail``): the fling's strokes after a
    stretch whose nominal continuation could not be planned in advance."""

    label: str = ""


Step = TrajectoryStep | GripperStep | CheckHoldStep | WaitStep | ReplanStep


@dataclass
class MotionPlan:
    """Everything a primitive will do, planned before anything moves."""

    skill: str
    q_start: np.ndarray  # (14,)
    steps: list[Step] = field(default_factory=list)
    grasp_poses: dict[str, list[np.ndarray]] = field(default_factory=dict)  # arm -> 4x4 grasp targets
    notes: dict = field(default_factory=dict)  # skill-specific facts (assigned arms, widths, places)

    @property
    def trajectories(self) -> list[TrajectoryStep]:
        return [s for s in self.steps if isinstance(s, TrajectoryStep)]

    @property
    def q_end(self) -> np.ndarray:
        trajs = self.trajectories
        return trajs[-1].traj.q[-1].copy() if trajs else self.q_start.copy()

    @property
    def motion_duration_s(self) -> float:
        """Planned robot time in motion (excludes gripper and waits)."""
        return float(sum(s.traj.duration_s for s in self.trajectories))

    def waypoints(self, arm: str) -> list[np.ndarray]:
        """All Cartesian waypoints of ``arm`` in execution order (4x4 each)."""
        out: list[np.ndarray] = []
        for s in self.trajectories:
            if s.segment is not None:
                out.extend(s.segment.waypoints.get(arm, ()))
        return out

    def summary(self) -> str:
        lines = [f"MotionPlan[{self.skill}] {len(self.steps)} steps, motion {self.motion_duration_s:.2f} s"]
        for s in self.steps:
            if isinstance(s, TrajectoryStep):
                lines.append(f"  move    {s.label:<24} {s.traj.duration_s:6.2f} s")
            elif isinstance(s, GripperStep):
                lines.append(f"  gripper {s.arm:<5} {'close' if s.closed else 'open':<5} {s.label}")
            elif isinstance(s, CheckHoldStep):
                lines.append(f"  check   holding {','.join(s.arms)}")
            elif isinstance(s, ReplanStep):
                lines.append(f"  replan  {s.label}")
            else:
                lines.append(f"  wait    {s.duration_s:.2f} s {s.label}")
        return "\n".join(lines)


PHASES = ("plan", "motion", "gripper", "settle")


@dataclass
class SkillResult:
    """Outcome of one primitive. ``phase_s`` is robot time per phase (plan, motion, gripper, settle)."""

    skill: str
    ok: bool
    reason: Reason = Reason.NONE
    message: str = ""
    holding: dict[str, bool] = field(default_factory=lambda: {"left": False, "right": False})
    phase_s: dict[str, float] = field(default_factory=lambda: dict.fromkeys(PHASES, 0.0))
    plan_wall_s: float = 0.0  # wall-clock time spent planning (robot time does not pass in simulation)
    plan: MotionPlan | None = None
    details: dict = field(default_factory=dict)

    @property
    def status(self) -> str:
        return "success" if self.ok else "failure"

    @property
    def robot_time_s(self) -> float:
        return float(sum(self.phase_s.values()))
