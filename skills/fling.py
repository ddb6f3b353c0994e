"""Fling (paper "Fling"; code facts 4.1): grasp two points, lift, stretch until tension, fling forward then backward
while lowering toward the table, release.

Reference quirk fixed here: the reference passes 4 speeds for 5 fling waypoints and ``zip`` drops the last one, so the
executed fling ends at x = 0.26 m. We execute all five (``include_final_waypoint=True``); set it False to replay the
reference exactly.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from skills.arms import assign_to_arm, crossed, require_in_workspace
from skills.base import Skill, SkillContext, motion_of
from skills.errors import SkillFailure
from skills.geometry import as_planar, PlanarPose, top_down
from skills.grasp import GraspParams, grasp_waypoints
from skills.planning import PlanBuilder
from world.types import WORKSPACE_M
from skills.types import DRAG_SPEED, FLING_SPEED, FULL_SPEED, STRETCH_SPEED, MotionPlan, Reason, ReplanStep, Speed, Step

Waypoint = tuple[float, float, float, Speed]  # (x m, z m, pitch b rad, speed)


@dataclass(frozen=True)
class FlingAction:
    """Two grasp poses (either order; arms are assigned by distance to the shoulders)."""

    pose_1: PlanarPose
    pose_2: PlanarPose

    @classmethod
    def from_generic(cls, a) -> "FlingAction":
        return cls(as_planar(a.pose_1), as_planar(a.pose_2))


@dataclass(frozen=True)
class FlingParams:
    grasp: GraspParams = GraspParams()  # the common grasp, 7 mm deeper on bunched cloth
    min_width_m: float = 0.14  # hand distance used for lifting is the grasp distance clamped to [min, max]
    max_width_m: float = 0.30
    uncross_height_m: float = 0.02  # crossed arms first go this high above the grasp midpoint, at y = mid +- d/2
    crossed_margin_m: float = 0.05  # arms count as crossed if left y < right y + this
    lift: tuple[tuple[float, float, float], ...] = ((0.45, 0.35, 0.0), (0.50, 0.50, 0.2))  # (x, z, b)
    lift_speed: Speed = FULL_SPEED
    # the reference's RAPID zones: the lift's waypoints blended within z20, the fast strokes within z50 (0: stop at
    # every waypoint, as before 2026-12-25)
    lift_zone_m: float = 0.02
    stroke_zone_m: float = 0.05
    settle_before_stretch_s: float = 0.1  # reference sleeps 0.1 s before stretching
    stretch_x_m: float = 0.50
    stretch_z_m: float = 0.50
    stretch_b_rad: float = 0.2
    stretch_extra_m: float = 0.25  # each hand moves out to min(d/2 + extra, max_half) ...
    stretch_max_half_width_m: float = 0.35
    stretch_speed: Speed = STRETCH_SPEED  # 6 cm/s
    # stop stretching at this hand-hand pull. The reference's ContactL threshold (torque 0.025) has no newton value;
    # 0.6 N is where the simulated t-shirt held by its shoulders reaches its flat width at 6 cm/s (measured).
    tension_threshold_n: float = 0.6
    no_tension_half_width_m: float = 0.12  # no tension before the max width: reference goes back to +-0.12 m
    fling: tuple[Waypoint, ...] = field(default_factory=lambda: (
        (0.76, 0.60, 1.5, FLING_SPEED), (0.52, 0.38, 1.1, FLING_SPEED), (0.30, 0.07, 0.4, FLING_SPEED),
        (0.26, 0.07, 0.4, DRAG_SPEED), (0.15, 0.07, 0.0, DRAG_SPEED)))
    include_final_waypoint: bool = True  # the reference silently drops the 5th waypoint (see module doc)
    reach_backoff_m: float = 0.03  # far stroke out of reach (wide stretch): cap its x this much closer per try
    reach_backoff_tries: int = 3
    settle_after_release_s: float = 0.5  # let the cloth land before the next image
    retreat_up_m: float = 0.05  # lift the open grippers clear of the cloth ...
    retreat_min_x_m: float = 0.25  # ... and forward to at least this x (at x = 0.15 a lift hits the body)


# The shared TCP workspace box (world.types.WORKSPACE_M, checked on every trajectory sample by the motion layer)
# tops out at z = 0.60 m, exactly the reference's highest fling waypoint; the timed trajectory passes it by a
# fraction of a millimetre, so waypoints are capped 1 cm below the box.
# The same box bounds x to 0.12-0.68 m; the reference's far fling waypoint (0.76 m) and the fling-to-fold's near
# lay-down waypoints (0.10 m) lie outside it, so strokes are clamped 1 cm inside the box too.
MAX_HAND_Z_M = WORKSPACE_M["z"][1] - 0.01
MIN_HAND_X_M, MAX_HAND_X_M = WORKSPACE_M["x"][0] + 0.01, WORKSPACE_M["x"][1] - 0.01


def hand_pose(x: float, y: float, z: float, b: float) -> np.ndarray:
    """Reference lift/fling orientation: a = pi, pitch b, c = pi (tool x toward the robot); x, z capped (above)."""
    return top_down(float(np.clip(x, MIN_HAND_X_M, MAX_HAND_X_M)), y, min(z, MAX_HAND_Z_M), np.pi, b)


class Fling(Skill):
    name = "fling"
    action_type = FlingAction
    params_type = FlingParams

    def plan(self, action: FlingAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        b = self.builder(action, ctx, q_start)
        left, right = grasp_lift_stretch(b, action.pose_1, action.pose_2, self.params, self.name)
        b.plan.notes.update(left=left, right=right)
        plan_nominal_tail(b, lambda tb: self.no_tension_tail(tb))
        return b.plan

    def no_tension_tail(self, b: PlanBuilder) -> None:
        """The stretch reached its maximum width without tension: narrow to +-no_tension_half_width_m, fling."""
        p, y = self.params, self.params.no_tension_half_width_m
        b.move("no tension: narrow", FULL_SPEED, left=hand_pose(p.stretch_x_m, y, p.stretch_z_m, p.stretch_b_rad),
               right=hand_pose(p.stretch_x_m, -y, p.stretch_z_m, p.stretch_b_rad))
        self.fling_tail(b, y, -y)

    def fling_tail(self, b: PlanBuilder, y_left: float, y_right: float) -> None:
        """Fling strokes at the stretched hand positions, then release. If a wide stretch puts the far stroke out of
        reach, the far waypoints come back ``reach_backoff_m`` at a time (at most ``reach_backoff_tries``); as a last
        resort the strokes end at the reference's 4th waypoint (the final one is what fails near the body)."""
        p = self.params
        tries = [(k, p.include_final_waypoint) for k in range(p.reach_backoff_tries + 1)]
        if p.include_final_waypoint:  # last resort: the reference's stroke list (its final waypoint dropped)
            tries.append((0, False))
        for n, (k, final) in enumerate(tries):
            wps = list(p.fling if final else p.fling[:-1])
            tail = PlanBuilder(b.plan.skill, b.motion, b.q)
            cap = min(p.fling[0][0], MAX_HAND_X_M) - k * p.reach_backoff_m
            shifted = [(min(x, cap), z, pb, v) for x, z, pb, v in wps]
            try:
                for speed, group in _group_by_speed(shifted):
                    tail.move(f"fling @ {speed.linear_mps:.2f} m/s", speed, zone_m=p.stroke_zone_m,
                              left=[hand_pose(x, y_left, z, pb) for x, z, pb in group],
                              right=[hand_pose(x, y_right, z, pb) for x, z, pb in group])
            except SkillFailure as f:
                if f.reason not in (Reason.IK_FAILED, Reason.UNREACHABLE) or n == len(tries) - 1:
                    raise
                continue
            b.plan.steps.extend(tail.plan.steps)
            b.q = tail.q
            b.plan.notes.update(fling_backoff_m=k * p.reach_backoff_m, fling_final_waypoint=final)
            break
        release(b, p.settle_after_release_s, p.retreat_up_m, min_x_m=p.retreat_min_x_m)

    def replan_tail(self, plan: MotionPlan, index: int, q_now: np.ndarray, ctx: SkillContext) -> list[Step]:
        """After the stretch: fling at the measured hand positions if it stopped on tension (the reference reads
        the poses after its contact move), else the no-tension fallback."""
        b = PlanBuilder(plan.skill, motion_of(ctx), q_now)
        if stretched_on_tension(b, plan):
            tcp = b.tcp()
            plan.notes["stretched_y"] = (float(tcp["left"][1, 3]), float(tcp["right"][1, 3]))
            self.fling_tail(b, tcp["left"][1, 3], tcp["right"][1, 3])
        else:
            self.no_tension_tail(b)
        return b.plan.steps


def stretched_on_tension(b: PlanBuilder, plan: MotionPlan, tol_m: float = 0.005) -> bool:
    """True unless both hands ended within ``tol_m`` of the stretch's maximum width (reference: 5 mm)."""
    tcp, y = b.tcp(), plan.notes["stretch_half_width_m"]
    return not (abs(tcp["left"][1, 3] - y) < tol_m and abs(tcp["right"][1, 3] + y) < tol_m)


def plan_nominal_tail(b: PlanBuilder, build) -> None:
    """Append the continuation planned as if the stretch ran to its end; if that cannot be planned now (the real
    stop is not known yet), leave a ReplanStep so it is planned from the measured state."""
    tail = PlanBuilder(b.plan.skill, b.motion, b.q)
    try:
        build(tail)
    except SkillFailure as f:
        b.plan.notes["nominal_tail"] = f"{f.reason.value}: {f.detail}"
        b.plan.steps.append(ReplanStep("strokes from the measured stretch"))
        return
    b.plan.steps.extend(tail.plan.steps)
    b.q = tail.q


def grasp_lift_stretch(b: PlanBuilder, pose_1: PlanarPose, pose_2: PlanarPose, p: FlingParams,
                       label: str) -> tuple[PlanarPose, PlanarPose]:
    """Steps 1-4 shared by fling and fling-to-fold. Returns the (left, right) grasp poses."""
    require_in_workspace("pose_1", pose_1)
    require_in_workspace("pose_2", pose_2)
    left, right, _ = assign_to_arm(pose_1, pose_2)
    d = float(np.clip(np.linalg.norm(left.xy - right.xy), p.min_width_m, p.max_width_m))
    gl, gr = grasp_waypoints(left, p.grasp), grasp_waypoints(right, p.grasp)
    b.grasp({"left": gl, "right": gr}, p.grasp, label=f"{label}: grasp")
    lifts_l, lifts_r = [], []
    if crossed(left, right, p.crossed_margin_m):
        mid = 0.5 * (left.xy + right.xy)
        z = max(left.z, right.z) + p.uncross_height_m
        lifts_l.append(hand_pose(mid[0], mid[1] + d / 2, z, 0.0))
        lifts_r.append(hand_pose(mid[0], mid[1] - d / 2, z, 0.0))
    for x, z, pb in p.lift:
        lifts_l.append(hand_pose(x, d / 2, z, pb))
        lifts_r.append(hand_pose(x, -d / 2, z, pb))
    b.move(f"{label}: lift", p.lift_speed, free_space=True, zone_m=p.lift_zone_m, left=lifts_l, right=lifts_r)
    b.check_hold("left", "right", label="after lift")
    b.wait(p.settle_before_stretch_s, "before stretch")
    y = min(d / 2 + p.stretch_extra_m, p.stretch_max_half_width_m)
    b.move(f"{label}: stretch", p.stretch_speed, stop_on_tension_n=p.tension_threshold_n,
           left=hand_pose(p.stretch_x_m, y, p.stretch_z_m, p.stretch_b_rad),
           right=hand_pose(p.stretch_x_m, -y, p.stretch_z_m, p.stretch_b_rad))
    b.plan.notes.update(width_m=d, stretch_half_width_m=y)
    return left, right


def release(b: PlanBuilder, settle_s: float, retreat_up_m: float, arms=("left", "right"),
            min_x_m: float = 0.0) -> None:
    """Open the grippers, let the cloth settle, lift the open grippers (and bring them to x >= ``min_x_m``)."""
    for arm in arms:
        b.gripper(arm, False, label="release")
    b.wait(settle_s, "cloth lands")
    if retreat_up_m > 0:
        tcp = b.tcp()
        up = {}
        for arm in arms:
            T = tcp[arm].copy()
            T[2, 3] += retreat_up_m
            T[0, 3] = max(T[0, 3], min_x_m)
            up[arm] = T
        b.move("retreat up", FULL_SPEED, free_space=True, **up)


def _group_by_speed(wps: list[Waypoint]) -> list[tuple[Speed, list[tuple[float, float, float]]]]:
    groups: list[tuple[Speed, list]] = []
    for x, z, pb, speed in wps:
        if groups and groups[-1][0] == speed:
            groups[-1][1].append((x, z, pb))
        else:
            groups.append((speed, [(x, z, pb)]))
    return groups
