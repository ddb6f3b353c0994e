"""Fold (paper "Fold"; the reference's bimanual ``pick_and_place``, code facts 4.4): both arms pick the two points
perception's folding heuristic gives for one folding line and place them mirrored across it. The release height
grows with each fold of a garment (the reference: 0.04 + 0.03 i metres of approach height, since the stack gets
thicker; we grow it by 0.015 per fold, measured below).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from skills.arms import assign_to_arm, require_in_workspace
from skills.base import RETRYABLE, Skill, SkillContext
from skills.geometry import arc, as_planar, PlanarPose, tool, top_down
from skills.grasp import PLACE_GRASP, GraspParams, GraspWaypoints, grasp_waypoints, mirrored_held_place
from skills.errors import SkillFailure
from skills.types import FULL_SPEED, MotionPlan, Speed


@dataclass(frozen=True)
class FoldAction:
    """One folding line's picks and places; a single-arm fold leaves pick_2/place_2 None."""

    pick_1: PlanarPose
    place_1: PlanarPose  # place yaws are ignored: each gripper keeps its pick orientation (reference)
    pick_2: PlanarPose | None = None
    place_2: PlanarPose | None = None
    fold_index: int = 0  # i-th line of the instruction: sets the approach height

    @classmethod
    def from_generic(cls, a) -> "FoldAction":
        d = getattr(a, "details", None) or {}
        p2, q2 = a.pose_2, d.get("place_2")
        return cls(as_planar(a.pose_1), as_planar(d["place_1"]), None if p2 is None else as_planar(p2),
                   None if q2 is None else as_planar(q2), int(d.get("fold_index", 0)))


@dataclass(frozen=True)
class FoldParams:
    grasp: GraspParams = PLACE_GRASP  # approach 6 cm, 8 mm deeper on bunched cloth, settle 0.4 s
    approach_height_m: float = 0.04  # h for the first fold; h/2 above the pick, h above the place, h/2 release
    # ... plus this per fold: the reference's 0.03 (h = 0.04, 0.07, 0.10 m). We use 0.015 (0.04, 0.055, 0.07 m: the
    # later folds carried and released lower). Measured 2026-12-19 (benchmarks/flat_fold.py, 12 seeded flat poses,
    # docs/evaluation.md, eighth session): the towel passes the fold rule 7/12 vs 0/12 at 0.03 (highest node median
    # 4.6 vs 6.4 cm: the gate folds' crease corner lies down), and 10/12 vs 3/12 when it lies along x and is turned
    # first; the t-shirt 0/12 either way (IoU median 0.49 vs 0.45). The fifth session's episodes at 0.015 (6 towel
    # seeds, before the turn existed) had shown no gain, so the reference's value stayed until then.
    approach_height_step_m: float = 0.015
    carry_speed: Speed = FULL_SPEED
    # The carry's waypoints (its arc) blended within this radius (the reference carried on z20, without an arc). 0,
    # a stop at each of them, measured better from flat (nineteenth session): towel 10/12 against 7/12 at z20 (worst
    # keypoint median 3.1 against 4.9 cm), t-shirt 1/12 against 0/12 (8.2 against 11.7 cm); on the towel's 23 saved
    # hand-overs 12/23 against 14/23 (docs/evaluation.md)
    carry_zone_m: float = 0.0
    # Lift the folded part along a half-sine arc whose apex rises this fraction of the carry distance above the
    # straight carry (3 interior waypoints). The reference carried flat at h (ratio 0); in simulation a flat carry
    # drags the whole towel ~9 cm across the mattress; 0.5 folds it in place (measured, see docs/skills.md). With the
    # fold mirrored exactly (mirrored_held_place), 0.3 lays the towel's three folds best: flat towel, fold-success IoU
    # 0.85 / 0.70 / 0.62 at three flat poses vs 0.64 / 0.64 / 0.72 at 0.5 (0.2: 0.76, 0.4: 0.69 at the first pose).
    arc_apex_ratio: float = 0.3
    # If the carry (or the retreat after it) cannot be planned, try these lower arcs, then the same arcs with the
    # wrist turned during the carry so the gripper points back at the robot (yaw pi): near the body (places at
    # x ~ 0.2 m, the t-shirt's horizontal fold) the kept pick yaw is out of reach. The reference kept the pick yaw.
    fallback_apex_ratios: tuple[float, ...] = (0.2, 0.1)
    turn_wrist_fallback: bool = True
    # The carry's arc stays below a ceiling near the body, z <= c0 + slope * (x - x0) (measured with our IK: the
    # tool-down TCP reaches z = 0.146 m at x >= 0.21-0.23 m only), so a fold toward the robot keeps a high arc
    # where it can instead of flattening all of it (a flat carry drags the garment).
    # Off by default: clipping the short carries near the body flattened them too, and the t-shirt's second line
    # then failed to plan (measured); the variant order below (a lower release before a flatter arc) does the job.
    near_body_ceiling: tuple[float, float, float] | None = None  # e.g. (0.21, 0.13, 1.5): (x0 m, c0 m, slope)
    arc_points: int = 3  # interior poses of the arc
    # ... and last the first fold's approach height: near the body (x < 0.21 m) the YuMi cannot hold the tool
    # vertical 0.15 m above the mattress (measured with our IK), which the reference's third fold (h = 0.10) asks for.
    fallback_approach_height_m: float | None = 0.04
    settle_after_release_s: float = 0.3
    retreat_up_m: float = 0.10  # reference: 10 cm above the place
    retreat_min_x_m: float = 0.25  # ... and forward to at least this x (10 cm up at x < 0.21 m is out of reach)
    compensate_push_in: bool = True  # the held point lands on its mirror image (reference: TCP to the place)
    try_swapped_arms: bool = True  # a bimanual fold the usual pairing cannot plan is tried with the arms swapped
    # If a pairing's grasps do not plan (IK: the tilt + push-in crosses a wrist flip or a joint limit), push in at
    # these offsets from the inward normal (rad, both arms turned alike, in this order). The push only has to pass
    # under the edge; measured: the t-shirt's right side fold (seed 0) plans at none of the exact normals.
    grasp_yaw_offsets_rad: tuple[float, ...] = (0.0, 0.35, -0.35, 0.7, -0.7)
    # If still no bimanual pairing plans, roll the tool of the arm that reaches across the body (its pick on the
    # other arm's side) about tool x by these angles (rad, in this order), for its grasp, carry and retreat: the
    # reference's "reaching under the other arm" roll (optimize_angle_a_for_reachability: 0.45). Measured: the
    # towel's gate folds (both picks at y ~ 0.27 m, the near one at x ~ 0.27 m) plan two-armed with (0.25, -0.25,
    # 0.45, -0.45), where every unrolled pairing only reaches self-colliding poses; but two hands on the small quarter
    # bunch it (flat towel, 12 poses, heights step 0.03: fold rule 1/12 vs 0/12, IoU median 0.69 vs 0.74), and the
    # one-arm gate at the lower fold heights passes 7/12: off (docs/evaluation.md, eighth session).
    cross_roll_rad: tuple[float, ...] = ()
    # If no pairing plans, fold the two picks one after the other, each with the arm on its side of the body (both
    # with the same arm for a side fold). Off by default, measured: the first pick's fold drags the cloth from under
    # the second pick (its grasp closes on nothing), and the flat towel's three lines, which fold with the tree's
    # one-arm candidates (SUCCESS, 21.1 s), then fail at line 2; the crumpled towel (seed 0) passed once, failed once.
    one_arm_in_turn: bool = False


class Fold(Skill):
    name = "fold"
    action_type = FoldAction
    params_type = FoldParams

    def approach_height(self, fold_index: int) -> float:
        return self.params.approach_height_m + self.params.approach_height_step_m * fold_index

    def plan(self, action: FoldAction, ctx: SkillContext, q_start=None) -> MotionPlan:
        p = self.params
        b = self.builder(action, ctx, q_start)
        pairs = [(action.pick_1, action.place_1)]
        if action.pick_2 is not None and action.place_2 is not None:
            pairs.append((action.pick_2, action.place_2))
        for k, (pick, place) in enumerate(pairs):
            require_in_workspace(f"pick_{k + 1}", pick)
            require_in_workspace(f"place_{k + 1}", place)
        if len(pairs) == 2:
            left, right, swapped = assign_to_arm(pairs[0][0], pairs[1][0])
            by_arm = {"left": pairs[1] if swapped else pairs[0], "right": pairs[0] if swapped else pairs[1]}
            # both picks on one side of the body (a side fold): the near pick may be out of the far-side arm's
            # reach, so the other pairing is tried too (measured: the t-shirt's right side fold plans only so)
            pairings = [by_arm, {"left": by_arm["right"], "right": by_arm["left"]}] if p.try_swapped_arms else [by_arm]
        else:
            arm = "right" if pairs[0][0].y < 0 else "left"
            pairings = [{arm: pairs[0]}]
        # every pairing at the inward normal first (the swapped pairing grasps as intended), then turned push-ins
        offsets = p.grasp_yaw_offsets_rad or (0.0,)
        variants = [(by_arm, off, 0.0) for off in offsets for by_arm in pairings]
        # then the crossing arm rolled (at the inward normal): its carry is rolled too, so a rolled variant whose
        # carry fails does not end the search the way an unrolled one does
        rolls = [(by_arm, 0.0, roll) for roll in p.cross_roll_rad for by_arm in pairings
                 if crossing_arms(by_arm)] if len(pairs) == 2 else []
        try:
            return self._first_pairing(b, action, pairings, variants, rolls)
        except SkillFailure as f:
            if len(pairs) < 2 or not p.one_arm_in_turn or f.reason not in RETRYABLE:
                raise
            first = f
        try:
            b.first_that_plans([partial(self._plan_in_turn, b, action, pairs)], "fold in turn")
        except SkillFailure:
            raise first from None
        b.plan.notes.update(one_arm_in_turn=True, pairing_rejected=str(first)[:200])
        return b.plan

    def _first_pairing(self, b, action: FoldAction, pairings: list, variants: list, rolls: list) -> MotionPlan:
        """The first (pairing, push-in yaw offset, roll) of ``variants``, then of ``rolls``, that plans; the notes
        say what was rejected first. Raises the first refusal."""
        attempt = lambda vs: [partial(self._plan_pairing, b, action, *v) for v in vs]  # noqa: E731
        try:
            k, plan, first = b.first_that_plans(
                attempt(variants), "fold pairing",
                stop=lambda f: f.data.get("phase") != "grasp")  # the carry failed: other grasps would not help
        except SkillFailure as f:
            if not rolls or f.reason not in RETRYABLE:
                raise
            try:
                k, plan, _ = b.first_that_plans(attempt(rolls), "fold pairing, crossing arm rolled")
            except SkillFailure:
                raise f from None
            k, first, variants = len(variants) + k, f, variants + rolls
        if k:
            by_arm, off, roll = variants[k]
            plan.notes.update(pairing_rejected=str(first)[:200], arms_swapped=by_arm is not pairings[0],
                              grasp_yaw_offset_rad=off, cross_roll_rad=roll)
        return plan

    def _plan_in_turn(self, b, action: FoldAction, pairs: list) -> MotionPlan:
        """Each (pick, place) folded alone, one after the other, by the arm on the pick's side of the body (each at
        the first push-in yaw that plans)."""
        used = []
        for pick, place in pairs:
            used.append("right" if pick.y < 0 else "left")
            one = {used[-1]: (pick, place)}
            b.first_that_plans([partial(self._plan_pairing, b, action, one, off)
                                for off in self.params.grasp_yaw_offsets_rad or (0.0,)], "fold in turn",
                               stop=lambda f: f.data.get("phase") != "grasp")
        b.plan.notes.update(arms=tuple(used))
        return b.plan

    def _plan_pairing(self, b, action: FoldAction, by_arm: dict, yaw_offset: float = 0.0,
                      cross_roll: float = 0.0) -> MotionPlan:
        p = self.params
        h = self.approach_height(action.fold_index)
        rolls = {arm: (cross_roll if arm in crossing_arms(by_arm) else 0.0) for arm in by_arm}
        grasps = {arm: rolled(grasp_waypoints(replace(pick, yaw=pick.yaw + yaw_offset), p.grasp), rolls[arm])
                  for arm, (pick, _) in by_arm.items()}
        try:
            b.grasp(grasps, p.grasp, label="fold: grasp")
        except SkillFailure as f:
            f.data["phase"] = "grasp"  # these grasps do not plan: another pairing or push-in yaw may
            raise
        b.plan.notes.update(arms=tuple(by_arm), approach_height_m=h)
        # a higher arc first (a flat carry drags the garment), then at each arc: the wrist kept, turned, and the
        # same with the first fold's (lower) approach height
        heights = [h] + ([p.fallback_approach_height_m] if p.fallback_approach_height_m is not None
                         and p.fallback_approach_height_m < h else [])
        turns = (False, True) if p.turn_wrist_fallback else (False,)
        variants = [(r, t, hk) for r in (p.arc_apex_ratio, *p.fallback_apex_ratios) for hk in heights for t in turns]
        k, _, first = b.first_that_plans(
            [partial(self._carry_and_release, b, by_arm, grasps, hk, ratio, turn, rolls)
             for ratio, turn, hk in variants], "fold carry variant")
        if k:
            ratio, turn, hk = variants[k]
            b.plan.notes.update(carry_variant=dict(arc_apex_ratio=ratio, turn_wrist=turn, approach_height_m=hk),
                                carry_rejected=str(first)[:200])
        return b.plan

    def _carry_and_release(self, b, by_arm: dict, grasps: dict, h: float, ratio: float, turn_wrist: bool,
                           rolls: dict | None = None) -> None:
        p = self.params
        rolls = rolls or {}
        carry, goals, end_yaw = {}, {}, {}
        for arm, (pick, place) in by_arm.items():
            g = grasps[arm]
            down = partial(_rolled_top_down, roll=rolls.get(arm, 0.0))
            yaw = float(np.arctan2(g.approach[1, 0], g.approach[0, 0]))  # the wrist keeps its pick yaw (reference)
            goal = goals[arm] = mirrored_held_place(pick, place, g) if p.compensate_push_in else place
            x, y, z = g.push[:3, 3]
            yaw_end = end_yaw[arm] = (np.pi if yaw >= 0 else -np.pi) if turn_wrist else yaw
            start, over = down(x, y, z + h / 2, yaw), down(goal.x, goal.y, goal.z + h, yaw_end)
            apex = ratio * float(np.linalg.norm(over[:2, 3] - start[:2, 3]))
            mid = arc(start, over, apex, n=p.arc_points) if apex > 0.005 else []
            if p.near_body_ceiling is not None:
                x0, c0, slope = p.near_body_ceiling
                for T in mid:
                    T[2, 3] = max(min(T[2, 3], c0 + slope * (T[0, 3] - x0)), over[2, 3])
            carry[arm] = [start, *mid, over, down(goal.x, goal.y, goal.z + h / 2, yaw_end)]
        b.move("fold: carry over the line", p.carry_speed, zone_m=p.carry_zone_m, **carry)
        for arm in by_arm:
            b.gripper(arm, False, label="release")
        b.wait(p.settle_after_release_s, "cloth settles")
        up = {arm: _rolled_top_down(max(g.x, p.retreat_min_x_m), g.y, g.z + h / 2 + p.retreat_up_m, end_yaw[arm],
                                    rolls.get(arm, 0.0)) for arm, g in goals.items()}
        b.move("retreat up", FULL_SPEED, free_space=True, **up)


def crossing_arms(by_arm: dict) -> tuple[str, ...]:
    """The arms of a pairing ({arm: (pick, place)}) whose pick lies on the other arm's side of the body."""
    return tuple(a for a, (pick, _) in by_arm.items() if (pick.y < 0) == (a == "left") and pick.y != 0)


def rolled(g: GraspWaypoints, roll: float) -> GraspWaypoints:
    """``g`` with every pose rolled about its tool x (the push-in direction: the TCP and the push stay)."""
    if roll == 0.0:
        return g
    return GraspWaypoints(*(tool(T, a=roll) for T in (g.approach, g.tilt, g.push)), g.sign)


def _rolled_top_down(x: float, y: float, z: float, yaw: float, roll: float = 0.0) -> np.ndarray:
    T = top_down(x, y, z, yaw)
    return tool(T, a=roll) if roll else T
