"""Drag (paper "Drag"; code facts 4.5): both arms grasp and pull the garment a fixed distance away from the centre of
its mask, perpendicular to the line through the two grasps, using friction with the table to smooth it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skills.arms import assign_to_arm, require_in_workspace
from skills.base import Skill, SkillContext
from skills.geometry import as_planar, PlanarPose, top_down
from skills.grasp import DRAG_GRASP, GraspParams, GraspWaypoints, grasp_waypoints, held_place
from skills.types import FULL_SPEED, MotionPlan, Speed


@dataclass(frozen=True)
class DragAction:
    pose_1: PlanarPose
    pose_2: PlanarPose
    mask_centre_xy: tuple[float, float]  # world (x, y) of the garment mask's centroid

    @classmethod
    def from_generic(cls, a) -> "DragAction":
        d = getattr(a, "details", None) or {}
        return cls(as_planar(a.pose_1), as_planar(a.pose_2), tuple(d["mask_centre_xy"]))


@dataclass(frozen=True)
class DragParams:
    grasp: GraspParams = DRAG_GRASP  # 4 mm above the surface, no depth offset
    distance_m: float = 0.046  # reference: 50 full-res px ~ 4.6 cm (derived)
    carry_height_m: float = 0.02  # [2 cm above the pick, 2 cm above the place, the place]
    place_min_z_m: float = 0.05  # reference clamps drag places to z >= 0.05
    speed: Speed = FULL_SPEED  # the reference drags at full speed, not drag_speed
    zone_m: float = 0.015  # the reference's z15: the drag's waypoints passed without stopping (0: stop at each)
    settle_after_release_s: float = 0.3
    retreat_up_m: float = 0.04
    compensate_push_in: bool = True  # the pick point moves by distance_m (reference: the held point, 18 mm on)


def drag_direction(p1: np.ndarray, p2: np.ndarray, centre: np.ndarray) -> np.ndarray:
    """Unit (2,) perpendicular to p1 -> p2 pointing away from ``centre``; degenerate lines use mid - centre."""
    mid = 0.5 * (p1 + p2)
    d = p2 - p1
    away = mid - centre
    if np.linalg.norm(d) < 1e-6:
        n = away
    else:
        n = np.array([-d[1], d[0]])
        if np.dot(n, away) < 0:
            n = -n
    norm = np.linalg.norm(n)
    return n / norm if norm > 1e-9 else np.array([-1.0, 0.0])  # toward the robot when all else fails


class Drag(Skill):
    name = "drag"
    action_type = DragAction
    params_type = DragParams

    def plan(self, action: DragAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        p = self.params
        b = self.builder(action, ctx, q_start)
        n = drag_direction(action.pose_1.xy, action.pose_2.xy, np.asarray(action.mask_centre_xy, dtype=float))
        left, right, _ = assign_to_arm(action.pose_1, action.pose_2)
        picks = {"left": left, "right": right}
        grasps, places, goals = {}, {}, {}
        for arm, pick in picks.items():
            require_in_workspace(f"{arm} pick", pick)
            places[arm] = pick.moved(*(n * p.distance_m))
            grasps[arm] = grasp_waypoints(pick, p.grasp)
            goals[arm] = held_place(pick, places[arm], grasps[arm], p.compensate_push_in)
            require_in_workspace(f"{arm} place", goals[arm])
        b.plan.notes.update(direction=n, places=places)
        b.grasp(grasps, p.grasp, label="drag: grasp")
        b.move("drag", p.speed, zone_m=p.zone_m,
               **{a: carry(grasps[a], goals[a], p.carry_height_m, p.place_min_z_m) for a in picks})
        for arm in ("left", "right"):
            b.gripper(arm, False, label="release")
        b.wait(p.settle_after_release_s, "cloth settles")
        tcp = b.tcp()
        up = {}
        for arm in ("left", "right"):
            T = tcp[arm].copy()
            T[2, 3] += p.retreat_up_m
            up[arm] = T
        b.move("retreat up", FULL_SPEED, free_space=True, **up)
        return b.plan


def carry(g: GraspWaypoints, goal: PlanarPose, height_m: float, min_z_m: float) -> list[np.ndarray]:
    """[``height_m`` above the grasp, ``height_m`` above the goal, the goal] keeping the grasp's yaw, tool vertical."""
    yaw = float(np.arctan2(g.approach[1, 0], g.approach[0, 0]))
    x, y, z = g.push[:3, 3]
    z_goal = max(goal.z, min_z_m)
    return [top_down(x, y, z + height_m, yaw), top_down(goal.x, goal.y, z_goal + height_m, yaw),
            top_down(goal.x, goal.y, z_goal, yaw)]
