"""Fling-to-fold (code facts 4.2): fling while holding a sleeve and the bottom corner on the same side, lay the
garment down while pulling it toward the robot, and flip the held edge over: the first fold, straight from a fling.

The arm holding the sleeve rides ``sleeve_raise_m`` higher; the reference's 5 cm and its x offsets encode the
t-shirt's dimensions. :meth:`FlingToFoldParams.for_garment` scales the raise from a garment's flat sleeve-to-corner
height difference instead.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from skills.base import Skill, SkillContext, motion_of
from skills.fling import FlingParams, grasp_lift_stretch, hand_pose, plan_nominal_tail, release, stretched_on_tension
from skills.geometry import as_planar, PlanarPose
from skills.planning import PlanBuilder
from skills.types import FLING_SPEED, FULL_SPEED, MotionPlan, Step


@dataclass(frozen=True)
class FlingToFoldAction:
    sleeve: PlanarPose  # a sleeve tip
    corner: PlanarPose  # the bottom corner on the sleeve's side (not the diagonal one)

    @classmethod
    def from_generic(cls, a) -> "FlingToFoldAction":
        return cls(as_planar(a.pose_1), as_planar(a.pose_2))


@dataclass(frozen=True)
class FlingToFoldParams:
    fling: FlingParams = FlingParams()  # grasp, lift and stretch as in the fling
    sleeve_raise_m: float = 0.05  # the sleeve arm's extra height zS (reference zL / zR)
    y_shift_m: float = 0.05  # lay-down waypoints at stretched y + this toward the sleeve arm's side (reference: +y,
    # i.e. a left-arm sleeve; mirrored for a right-arm sleeve, as the reference mirrors the raises)
    # (x, x_uses_other_raise, z, z_uses_own_raise, b): x += z_other if flagged, z += z_own if flagged.
    lay_down: tuple[tuple[float, str, float, bool, float], ...] = field(default_factory=lambda: (
        (0.76, "", 0.55, True, 1.5), (0.52, "", 0.33, True, 1.1), (0.40, "", 0.10, True, 0.8),
        (0.20, "other", 0.07, True, 0.0), (0.10, "other", 0.07, True, 0.0), (0.20, "", 0.12, True, 0.0),
        (0.27, "own", 0.13, True, -0.8), (0.33, "own", 0.07, False, -1.1)))
    # the sleeve arm's extra x at the flip (the lay-down waypoints whose x takes the arm's own raise): 0, the
    # reference's; more lays the sleeve's end further over the body (measured: docs/evaluation.md, twenty-third session)
    sleeve_flip_extra_m: float = 0.0
    retreat: tuple[float, float, float] = (0.47, 0.20, -0.6)  # (x, z, b) after opening, at fling speed
    settle_after_release_s: float = 0.5

    @classmethod
    def for_garment(cls, sleeve_to_corner_height_m: float, **kw) -> "FlingToFoldParams":
        """The reference's 5 cm belongs to its t-shirt, whose sleeve tip sits about 10 cm above the bottom corner
        in the hanging direction; scale the raise with the garment's value (clipped to 0-10 cm)."""
        return cls(sleeve_raise_m=float(np.clip(0.5 * sleeve_to_corner_height_m, 0.0, 0.10)), **kw)


class FlingToFold(Skill):
    name = "fling_to_fold"
    action_type = FlingToFoldAction
    params_type = FlingToFoldParams

    def plan(self, action: FlingToFoldAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        b = self.builder(action, ctx, q_start)
        p = self.params
        left, right = grasp_lift_stretch(b, action.sleeve, action.corner, p.fling, self.name)
        sleeve_arm = "left" if left is action.sleeve else "right"
        b.plan.notes.update(sleeve_arm=sleeve_arm, left=left, right=right)
        plan_nominal_tail(b, lambda tb: self.no_tension_tail(tb, sleeve_arm))
        return b.plan

    def no_tension_tail(self, b: PlanBuilder, sleeve_arm: str) -> None:
        f, y = self.params.fling, self.params.fling.no_tension_half_width_m
        b.move("no tension: narrow", FULL_SPEED, left=hand_pose(f.stretch_x_m, y, f.stretch_z_m, f.stretch_b_rad),
               right=hand_pose(f.stretch_x_m, -y, f.stretch_z_m, f.stretch_b_rad))
        self.tail(b, y, -y, sleeve_arm)

    def tail(self, b: PlanBuilder, y_left: float, y_right: float, sleeve_arm: str) -> None:
        p = self.params
        raise_ = {a: (p.sleeve_raise_m if a == sleeve_arm else 0.0) for a in ("left", "right")}
        other = {"left": "right", "right": "left"}
        shift = p.y_shift_m if sleeve_arm == "left" else -p.y_shift_m
        ys = {"left": y_left + shift, "right": y_right + shift}
        wps = {}
        for arm in ("left", "right"):
            own, oth = raise_[arm], raise_[other[arm]]
            own_x = own + (p.sleeve_flip_extra_m if arm == sleeve_arm else 0.0)
            wps[arm] = [hand_pose(x + {"": 0.0, "own": own_x, "other": oth}[xo], ys[arm], z + (own if zo else 0.0), pb)
                        for x, xo, z, zo, pb in p.lay_down]
        b.move("fling-to-fold: lay down", FLING_SPEED, zone_m=p.fling.stroke_zone_m, **wps)
        release(b, p.settle_after_release_s, 0.0)
        x, z, pb = p.retreat
        b.move("retreat", FLING_SPEED, free_space=True, left=hand_pose(x, ys["left"], z, pb), right=hand_pose(x, ys["right"], z, pb))

    def replan_tail(self, plan: MotionPlan, index: int, q_now: np.ndarray, ctx: SkillContext) -> list[Step]:
        b = PlanBuilder(plan.skill, motion_of(ctx), q_now)
        if stretched_on_tension(b, plan):
            tcp = b.tcp()
            self.tail(b, tcp["left"][1, 3], tcp["right"][1, 3], plan.notes["sleeve_arm"])
        else:
            self.no_tension_tail(b, plan.notes["sleeve_arm"])
        return b.plan.steps


def with_fling(params: FlingToFoldParams, **fling_changes) -> FlingToFoldParams:
    return replace(params, fling=replace(params.fling, **fling_changes))
