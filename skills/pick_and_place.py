"""Pick-and-place with a hold point (paper "Pick-and-place"; the reference's ``pick_and_hold``, code facts 4.3).

One arm picks and places; the other presses the garment down with closed fingers at a hold point on the line
extending place -> pick behind the pick (perception's hold-point heuristic computes it), so only the picked part moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from skills.arms import assign_to_arm, require_in_workspace
from skills.base import Skill, SkillContext
from skills.geometry import arc, as_planar, PlanarPose, top_down, tool
from skills.grasp import HOLD_PICK_GRASP, GraspParams, grasp_waypoints, gripper_yaw, held_place
from skills.types import FULL_SPEED, HALF_SPEED, MOVE_CLOTHES_SPEED, MotionPlan, Speed

OTHER = {"left": "right", "right": "left"}


@dataclass(frozen=True)
class PickAndPlaceAction:
    pick: PlanarPose
    place: PlanarPose  # its yaw is ignored: the picking gripper keeps its orientation
    hold: PlanarPose | None = None  # None: no hold (reference: no hold if the cloth behind the pick is < 10 cm)

    @classmethod
    def from_generic(cls, a) -> "PickAndPlaceAction":
        d = getattr(a, "details", None) or {}
        hold = d.get("hold")
        return cls(as_planar(a.pose_1), as_planar(a.pose_2), None if hold is None else as_planar(hold))


@dataclass(frozen=True)
class PickAndPlaceParams:
    grasp: GraspParams = HOLD_PICK_GRASP  # push-in tilt 0.12 rad (total 0.22), settle 0.4 s after closing
    carry_height_m: float = 0.02  # lift to this above the pick, carry to this above the place
    carry_speed: Speed = MOVE_CLOTHES_SPEED  # 0.22 m/s
    carry_zone_m: float = 0.02  # the carry's arc blended within z20 (0: stop at each of its waypoints)
    arc_apex_ratio: float = 0.5  # half-sine arc over the garment (reference: flat at 2 cm; see FoldParams)
    hold_press_m: float = 0.003  # the hold fingertips go this far below the cloth surface
    hold_roll_rad: float = 0.5  # roll of the hold gripper about tool x (sign by arm), reference 0.5
    hold_approach_m: float = 0.04
    hold_speed: Speed = HALF_SPEED
    settle_after_release_s: float = 0.3
    retreat_up_m: float = 0.05
    compensate_push_in: bool = True  # the pick point lands on the place (reference: the held point, 18 mm on)


class PickAndPlace(Skill):
    name = "pick_and_place"
    action_type = PickAndPlaceAction
    params_type = PickAndPlaceParams

    def plan(self, action: PickAndPlaceAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        p = self.params
        b = self.builder(action, ctx, q_start)
        require_in_workspace("pick", action.pick)
        require_in_workspace("place", action.place)
        hold = action.hold
        if hold is not None:
            require_in_workspace("hold", hold)
        origin = PlanarPose(0.0, 0.0, 0.0)
        first, _, swapped = assign_to_arm(action.pick, hold if hold is not None else origin)
        pick_arm = "right" if swapped else "left"
        hold_arm = OTHER[pick_arm]
        g = grasp_waypoints(action.pick, p.grasp)
        yaw_pick = float(np.arctan2(g.approach[1, 0], g.approach[0, 0]))
        goal = held_place(action.pick, action.place, g, p.compensate_push_in)
        require_in_workspace("place (held point)", goal)
        place_T = top_down(goal.x, goal.y, goal.z + p.carry_height_m, yaw_pick)
        b.plan.notes.update(pick_arm=pick_arm, hold_arm=hold_arm if hold else None, place=place_T)
        b.plan.grasp_poses[pick_arm] = [g.push]
        approach, press = {pick_arm: g.approach}, {pick_arm: [g.tilt, g.push]}
        if hold is not None:
            b.gripper(hold_arm, True, label="hold fingers closed")
            hyaw, _ = gripper_yaw(hold.yaw)
            roll = (-1.0 if pick_arm == "left" else 1.0) * p.hold_roll_rad
            H = top_down(hold.x, hold.y, hold.z, hyaw)
            down = tool(H, z=p.hold_press_m, a=roll)
            half = tool(H, z=-0.5 * p.hold_approach_m, a=roll)
            approach[hold_arm] = tool(H, z=-p.hold_approach_m)
            press[hold_arm] = [half, down]
            b.plan.grasp_poses[hold_arm] = [down]
        b.move("pick: approach (+ hold)", p.grasp.approach_speed, free_space=True, **approach)
        b.move("pick: tilt + push in (+ hold press)", p.grasp.grasp_speed, **press)
        b.gripper(pick_arm, True, require_hold=True, label="pick")
        b.wait(p.grasp.close_wait_s, "after closing")
        lift = top_down(g.push[0, 3], g.push[1, 3], action.pick.z + p.carry_height_m, yaw_pick)
        apex = p.arc_apex_ratio * float(np.linalg.norm(place_T[:2, 3] - lift[:2, 3]))
        path = [lift, *(arc(lift, place_T, apex) if apex > 0.005 else []), place_T]
        b.move("carry", p.carry_speed, zone_m=p.carry_zone_m, **{pick_arm: path})
        b.gripper(pick_arm, False, label="place")
        if hold is not None:
            b.gripper(hold_arm, False, label="release hold")
        b.wait(p.settle_after_release_s, "cloth settles")
        tcp = b.tcp()
        up = {}
        for arm in ([pick_arm, hold_arm] if hold is not None else [pick_arm]):
            T = tcp[arm].copy()
            T[2, 3] += p.retreat_up_m
            up[arm] = T
        b.move("retreat up", FULL_SPEED, free_space=True, **up)
        return b.plan
