"""Move (paper "Move"; code facts 4.6): drag the garment so the centre of its mask lands on a target point, usually
closer to the robot so later grasps are reachable. Perception's move heuristic gives the two picks (on the half of
the garment facing the target) and the shift; the places are the picks plus the shift.

A move can also turn the garment (``MoveAction.turn_rad`` about ``centre_xy``; not in the paper): both hands carry
their points along the arc, 2 cm above the mattress, the wrists turning with the garment, and each arm takes the
pick that ends on its side. The fold uses it to lay a garment across the robot before folding (a towel lying along
x is longer than our arms' fold reach band; ``skills.instruction_fold.plan_turn``).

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
from skills.geometry import as_planar, PlanarPose, top_down
from skills.grasp import MOVE_GRASP, GraspParams, grasp_waypoints, held_place
from skills.types import FULL_SPEED, MotionPlan, Speed


@dataclass(frozen=True)
class MoveAction:
    pose_1: PlanarPose
    pose_2: PlanarPose
    shift_xy: tuple[float, float]  # world (dx, dy): target - current mask centre
    turn_rad: float = 0.0  # the garment also turns by this angle (counter-clockwise seen from above) ...
    centre_xy: tuple[float, float] | None = None  # ... about this world point (None: midway between the picks)

    @classmethod
    def from_generic(cls, a) -> "MoveAction":
        d = getattr(a, "details", None) or {}
        c = d.get("centre_xy")
        return cls(as_planar(a.pose_1), as_planar(a.pose_2), tuple(d["shift_xy"]), float(d.get("turn_rad", 0.0)),
                   None if c is None else tuple(c))

    def carry_point(self, xy, fraction: float = 1.0) -> np.ndarray:
        """Where the garment point at world ``xy`` goes: turned by ``turn_rad`` about the centre, then shifted
        (``fraction`` of both: the point's way there)."""
        xy = np.asarray(xy, dtype=float)
        c = (np.asarray(self.centre_xy, dtype=float) if self.centre_xy is not None
             else 0.5 * (self.pose_1.xy + self.pose_2.xy))
        a = fraction * self.turn_rad
        ca, sa = np.cos(a), np.sin(a)
        d = xy - c
        return (c + np.array([ca * d[0] - sa * d[1], sa * d[0] + ca * d[1]])
                + fraction * np.asarray(self.shift_xy, dtype=float))


@dataclass(frozen=True)
class MoveParams:
    grasp: GraspParams = MOVE_GRASP
    carry_height_m: float = 0.02
    place_min_z_m: float = 0.047  # reference clamps move places to z >= 0.047
    speed: Speed = FULL_SPEED
    zone_m: float = 0.015  # the reference's z15 for its drags: waypoints passed without stopping (0: stop at each)
    settle_after_release_s: float = 0.3
    retreat_up_m: float = 0.04
    compensate_push_in: bool = True  # the pick points move by exactly shift_xy (reference: 18 mm more)
    # a turn is carried along the arc, in steps of at most this angle (a straight carry would bring the hands
    # closer mid-way, and the slack cloth between them bunches up)
    turn_step_rad: float = 0.4
    turn_wrists: bool = True  # the wrists turn with the garment (the held patch keeps its place in the garment)


class Move(Skill):
    name = "move"
    action_type = MoveAction
    params_type = MoveParams

    def plan(self, action: MoveAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        p = self.params
        b = self.builder(action, ctx, q_start)
        shift = np.asarray(action.shift_xy, dtype=float)
        if action.turn_rad == 0.0:
            left, right, _ = assign_to_arm(action.pose_1, action.pose_2)
        else:  # a turn ends with each hand where the other began: pair the arms by where the picks end
            ends = [PlanarPose(*map(float, action.carry_point(q.xy)), q.yaw) for q in (action.pose_1, action.pose_2)]
            swapped = assign_to_arm(*ends)[2]
            left, right = (action.pose_2, action.pose_1) if swapped else (action.pose_1, action.pose_2)
        picks = {"left": left, "right": right}
        grasps, places, goals = {}, {}, {}
        for arm, pick in picks.items():
            require_in_workspace(f"{arm} pick", pick)
            grasps[arm] = grasp_waypoints(pick, p.grasp)
            places[arm], goals[arm] = self._place_and_goal(action, pick, grasps[arm])
            require_in_workspace(f"{arm} place", goals[arm])
        b.plan.notes.update(shift_xy=shift, turn_rad=float(action.turn_rad), places=places)
        b.grasp(grasps, p.grasp, label="move: grasp")
        if action.turn_rad == 0.0:
            paths = {a: carry(grasps[a], goals[a], p.carry_height_m, p.place_min_z_m) for a in picks}
        else:
            paths = {a: self._turn_path(action, grasps[a], goals[a]) for a in picks}
        b.move("move: drag to target", p.speed, zone_m=p.zone_m, **paths)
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

    def _place_and_goal(self, action: MoveAction, pick: PlanarPose, g) -> tuple[PlanarPose, PlanarPose]:
        """(where the pick lands, where the TCP goes). The gripper holds the cloth point at the end of its push-in,
        not the pick; with ``compensate_push_in`` that point follows the garment's motion, so the pick itself lands
        on its place (the reference: 18 mm beyond it)."""
        if action.turn_rad == 0.0:
            place = pick.moved(*action.shift_xy)
            return place, held_place(pick, place, g, self.params.compensate_push_in)
        yaw = pick.yaw + (action.turn_rad if self.params.turn_wrists else 0.0)
        xy = action.carry_point(pick.xy)
        place = PlanarPose(float(xy[0]), float(xy[1]), yaw, pick.z)
        if not self.params.compensate_push_in:
            return place, place
        held = action.carry_point(g.push[:2, 3])
        return place, PlanarPose(float(held[0]), float(held[1]), yaw, pick.z)

    def _turn_path(self, action: MoveAction, g, goal: PlanarPose) -> list[np.ndarray]:
        """The carry of a turning move: up, along the arc at the carry height, down onto ``goal``."""
        p = self.params
        yaw0 = float(np.arctan2(g.approach[1, 0], g.approach[0, 0]))
        z_up = float(g.push[2, 3]) + p.carry_height_m
        n = max(1, int(np.ceil(abs(action.turn_rad) / p.turn_step_rad)))
        path = []
        for k in range(n + 1):
            f = k / n
            xy = action.carry_point(g.push[:2, 3], f) if k < n else goal.xy
            yaw = yaw0 + (f * action.turn_rad if p.turn_wrists else 0.0)
            path.append(top_down(float(xy[0]), float(xy[1]), z_up, yaw))
        down = path[-1].copy()
        down[2, 3] = max(goal.z, p.place_min_z_m)
        return path + [down]
