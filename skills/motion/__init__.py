"""Motion layer: PlaCo IK, TOPP-RA timing, limit checks, reachability masks (see docs/motion.md).

Used by the skills and by every world backend (sim and hardware)::

    from skills.motion import planner_for, Waypoint, FULL_SPEED
    from world.types import HOME_Q
    mp = planner_for(dt_s=0.004)                        # the shared per-process planner (or MotionPlanner(...))
    T = mp.fk(HOME_Q)                                   # {"left": 4x4, "right": 4x4} TCP poses
    traj = mp.plan_cartesian([Waypoint(left=T_l, right=T_r, speed=FULL_SPEED)], q_start=HOME_Q)
    traj.is_checked                                     # True: limits, workspace, collisions verified

Errors: :class:`IKError` (target, residual), :class:`PlanRefused` (bad input, no continuous IK, no timing),
:class:`LimitViolation` (a sample breaks a limit; which sample, which joint/limit), all :class:`MotionError`.
"""

from skills.motion.errors import IKError, LimitViolation, MotionError, PlanRefused
from skills.motion.ik import IKResult
from skills.motion.planner import MotionPlanner, PlannedMotion, Waypoint, planner_for
from skills.motion.poses import grasp_sequence, planar_pose
from skills.motion.speeds import (ACCEL_LIMITS, DRAG_SPEED, FLING_SPEED, FULL_SPEED, HALF_SPEED, MOVE_CLOTH_SPEED,
                                  SPEEDS, STRETCH_SPEED, TIMING_SAFETY, Speed)

__all__ = [
    "MotionPlanner", "Waypoint", "PlannedMotion", "planner_for", "IKResult",
    "IKError", "LimitViolation", "MotionError", "PlanRefused",
    "Speed", "SPEEDS", "FULL_SPEED", "HALF_SPEED", "FLING_SPEED", "DRAG_SPEED", "STRETCH_SPEED", "MOVE_CLOTH_SPEED",
    "ACCEL_LIMITS", "TIMING_SAFETY", "grasp_sequence", "planar_pose",
]
