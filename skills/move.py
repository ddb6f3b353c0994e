"""Move (paper "Move"; code facts 4.6): drag the garment so the centre of its mask lands on a target point, usually
closer to the robot so later grasps are reachable. Perception's move heuristic gives the two picks (on the half of
the garment facing the target) and the shift; the places are the picks plus the shift.

Yaw convention: as everywhere in skills, each pose's yaw is the physical push-in direction. The reference's move
heuristic returns the outward normal and its grasp reverses the tilt sign; here that reversal belongs to whoever
turns the heuristic's output into poses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skills.arms import assign_to_arm, require_in_workspace
from skills.base import Skill, SkillContext
from skills.drag import carry
from skills.geometry import as_planar, PlanarPose
from skills.grasp import DRAG_GRASP, GraspParams, grasp_waypoints, held_place
from skills.types import FULL_SPEED, MotionPlan, Speed


@dataclass(frozen=True)
class MoveAction:
    pose_1: PlanarPose
    pose_2: PlanarPose
    shift_xy: tuple[float, float]  # world (dx, dy): target - current mask centre

    @classmethod
    def from_generic(cls, a) -> "MoveAction":
        d = getattr(a, "details", None) or {}
        return cls(as_planar(a.pose_1), as_planar(a.pose_2), tuple(d["shift_xy"]))


@dataclass(frozen=True)
class MoveParams:
    grasp: GraspParams = DRAG_GRASP
    carry_height_m: float = 0.02
    place_min_z_m: float = 0.047  # reference clamps move places to z >= 0.047
    speed: Speed = FULL_SPEED
    settle_after_release_s: float = 0.3
    retreat_up_m: float = 0.04
    compensate_push_in: bool = True  # the pick points move by exactly shift_xy (reference: 18 mm more)


class Move(Skill):
    name = "move"
    action_type = MoveAction
    params_type = MoveParams

    def plan(self, action: MoveAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        p = self.params
        b = self.builder(action, ctx, q_start)
        shift = np.asarray(action.shift_xy, dtype=float)
        left, right, _ = assign_to_arm(action.pose_1, action.pose_2)
        picks = {"left": left, "right": right}
        grasps, places, goals = {}, {}, {}
        for arm, pick in picks.items():
            require_in_workspace(f"{arm} pick", pick)
            places[arm] = pick.moved(*shift)
            grasps[arm] = grasp_waypoints(pick, p.grasp)
            goals[arm] = held_place(pick, places[arm], grasps[arm], p.compensate_push_in)
            require_in_workspace(f"{arm} place", goals[arm])
        b.plan.notes.update(shift_xy=shift, places=places)
        b.grasp(grasps, p.grasp, label="move: grasp")
        b.move("move: drag to target", p.speed,
               **{a: carry(grasps[a], goals[a], p.carry_height_m, p.place_min_z_m) for a in picks})
        for arm in picks:
            b.gripper(arm, False, label="release")
        b.wait(p.settle_after_release_s, "cloth settles")
        tcp = b.tcp()
        up = {}
        for arm in picks:
            T = tcp[arm].copy()
            T[2, 3] += p.retreat_up_m
            up[arm] = T
        b.move("retreat up", FULL_SPEED, free_space=True, **up)
        return b.plan
