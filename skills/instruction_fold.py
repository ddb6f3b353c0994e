"""Fold a garment along an instruction's lines with the primitives (the reference's ``execute_fold`` loop, code
facts 5.3 step 10), camera and perception in the loop: what ``python -m skills run fold --instruction NAME`` runs.

Per line: re-image; if the garment touches the far edge (``too_far_for_folding``: bbox top < 80 full px and centroid
above 0.65 of the frame), move it toward the robot (x only, the reference's move target with x_offset = -30) and
shift the remaining lines by the same image translation; plan the fold with perception's folding heuristic; execute
the first of [bimanual, one arm at each pick] that plans (``Fold.run_first``); after a single-arm fold the
other pick's single-arm fold follows. If none plans
(``unreachable`` / ``ik_failed`` / ``collision``: nothing moved), shift the garment ``shift_step_m`` toward the robot
when a pick is beyond ``far_pick_x_m``, or away when a place is nearer than ``near_place_x_m``, and try once more.
Moving a folded garment drags its top layer (no cloth self-collision by default), so a shift is the last resort:
when only a single-arm candidate plans, the other pick is folded by its arm right after it.

The executive's tree does the same with its own leaves (executive/, trees/fold_lines.yaml); this loop is the
skills-level demonstration and test, usable without the executive.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from skills.base import SkillContext
from skills.fold import Fold, FoldAction
from skills.fold_settings import (InstructionFoldParams, fold_skill_params,  # noqa: F401  (re-exported)
                                  instruction_params)
from skills.fold_actions import fold_candidates, fold_plan_params, move_action_from_plan, side_fold_shift_m
from skills.fold_reach import is_long_fold, long_fold_span
from skills.home import Home, HomeAction
from skills.move import Move, MoveAction
from skills.pixels import pose_from_pixel, world_centroid, xy_from_pixel
from skills.turn import plan_turn  # noqa: F401  (re-exported: the turn before the first line)
from skills.types import Reason, SkillResult

log = logging.getLogger(__name__)
PLANNING_REASONS = (Reason.UNREACHABLE, Reason.IK_FAILED, Reason.COLLISION)


@dataclass
class LineReport:
    index: int
    result: SkillResult | None = None
    moves: list[SkillResult] = field(default_factory=list)
    extra: list[SkillResult] = field(default_factory=list)  # the second single-arm fold after a single-arm one
    message: str = ""

    @property
    def ok(self) -> bool:
        return self.result is not None and self.result.ok


@dataclass
class InstructionFoldReport:
    instruction: str
    alternative: int
    lines: list[LineReport]
    area_px: list[int]  # garment mask area before the first line and after each line (network px)
    robot_time_s: float
    frames: list = field(default_factory=list)  # grey (H, W) u8 view before the first line and after each line
    turn: SkillResult | None = None  # the turn before the first line (None: none was needed)
    centring: SkillResult | None = None  # else the y-only move to InstructionFoldParams.centre_y_m (None: none)

    @property
    def ok(self) -> bool:
        return len(self.lines) > 0 and all(r.ok for r in self.lines)


def _observe(ctx):
    from perception.segmentation import segment_observation

    obs = ctx.world.camera.capture()
    return obs, segment_observation(obs)


def _shift_line(line, du: float, dv: float):
    from perception.types import FoldLine

    return FoldLine((line.start[0] + du, line.start[1] + dv), (line.end[0] + du, line.end[1] + dv))


class InstructionFolder:
    """Runs an instruction's lines on ``ctx`` (needs ``ctx.world.camera``); see the module docstring."""

    def __init__(self, params: InstructionFoldParams = InstructionFoldParams(), after_line=None):
        self.params = params
        # called as after_line(index, alternative, LineReport) once each line is done and the arms are home (e.g.
        # benchmarks/flat_fold.py --per-line measures the cloth there)
        self.after_line = after_line

    def line_folder(self, alternative: int, index: int) -> "InstructionFolder":
        """This folder with line ``index`` of ``alternative``'s own settings (``InstructionFoldParams.for_line``)."""
        p = self.params.for_line(alternative, index)
        return self if p == self.params else InstructionFolder(p, self.after_line)

    def plan_x_move(self, seg, obs, target_net) -> tuple[MoveAction | None, tuple[float, float], str]:
        """The move that drags the garment's centroid to ``target_net`` along image v only (world x), picks inside
        the reference's margins: (action, planned image shift, '') or (None, (0, 0), why not)."""
        from perception.camera import full_to_net_points
        from perception.heuristics import MoveParams as PMoveParams, plan_move

        u0, v0 = full_to_net_points(np.array([110.0, 60.0]))
        u1, v1 = full_to_net_points(np.array([1022.0, self.params.move_margin_bottom_full_px]))
        plan = plan_move(seg, PMoveParams(target=target_net, x_only=True,
                                          margin=(float(u0), float(v0), float(u1), float(v1))))
        if not plan.ok:
            return None, (0.0, 0.0), str(plan.reason)
        return move_action_from_plan(plan, seg, obs), tuple(map(float, plan.extra["shift"])), ""

    def fold_move_target(self) -> tuple[float, float]:
        """The reference's move target before a fold line (network px)."""
        from perception.camera import full_to_net_points

        return tuple(map(float, full_to_net_points(np.array(self.params.move_target_full_px, float))))

    def _move(self, ctx, seg, obs, target_net) -> tuple[SkillResult | None, tuple[float, float]]:
        action, shift, _ = self.plan_x_move(seg, obs, target_net)
        if action is None:
            return None, (0.0, 0.0)
        res = Move().run(action, ctx)
        Home().run(HomeAction(), ctx)
        log.info("move by %s px: %s %s %s", shift, res.status, res.reason.value, res.message[:300])
        return res, shift if res.ok else (0.0, 0.0)

    def clamp_places(self, action: FoldAction) -> FoldAction:
        """Places nearer the robot than ``min_place_x_m`` move away (both by the same dx, so the fold stays parallel
        to its line): near the body the carry cannot rise and a low release there drags the stack toward the robot,
        out of the view (measured on the t-shirt's third line). The crease moves by dx / 2. Only for folds whose every
        pick is carried >= 15 cm toward the robot (side folds carry sideways and keep their places)."""
        if self.params.min_place_x_m is None:
            return action
        pairs = [(a, q) for a, q in ((action.pick_1, action.place_1), (action.pick_2, action.place_2)) if q is not None]
        dx = self.params.min_place_x_m - min(q.x for _, q in pairs)
        if dx <= 0 or any(a.x - q.x < 0.15 for a, q in pairs):  # only folds carried toward the robot
            return action
        return FoldAction(action.pick_1, action.place_1.moved(dx, 0.0), action.pick_2,
                          None if action.place_2 is None else action.place_2.moved(dx, 0.0), action.fold_index)

    def _fold_rest(self, ctx, fold: Fold, line, index: int, first_area_px: int) -> list[SkillResult]:
        """After a single-arm fold of a line: up to ``rest_passes`` more folds of the part still on the fold side,
        each planned on a fresh image, until less than ``rest_area_ratio`` of the first fold part is left."""
        from perception.folding import plan_fold

        out = []
        for _ in range(self.params.rest_passes):
            Home().run(HomeAction(), ctx)
            obs, seg = _observe(ctx)
            plan = plan_fold(seg, line, fold_plan_params(obs, line, self.params, seg))
            if not plan.ok or plan.extra["fold_area_px"] < self.params.rest_area_ratio * first_area_px:
                break
            res = fold.run_first([self.clamp_places(c) for c in fold_candidates(plan, index, obs)], ctx)
            out.append(res)
            if not res.ok or res.details.get("candidate", 0) == 0:
                break
        return out

    def side_shift_for(self, action: FoldAction) -> float:
        """World-y shift (m) that brings a side fold's picks within ``side_fold_cross_y_m`` (0: none needed)."""
        if action.pick_2 is None:
            return 0.0
        return side_fold_shift_m(action.pick_1.y, action.pick_2.y, self.params)

    def plan_y_move(self, seg, obs, dy_m: float, inset_px: float = 4.0, side_px: float = 20.0) -> MoveAction | None:
        """The move that drags the garment ``dy_m`` along world y (None when the mask is too thin to hold): the
        hands hold its far and near edges ``side_px`` either side of the centroid's image column (near the body's
        middle, where each arm reaches; grasps on the side facing the target would need the cross reach the side
        fold lacks), pushing in toward the centroid. The skills loop then shifts the lines by the centroid's
        measured image shift; the tree (``PlanSideMoveForFold``) by the planned one, as after its other moves."""
        from perception.camera import direction_to_image_angle

        c = np.asarray(seg.centroid, float)
        poses = []
        # far edge image-left of the centroid (the left arm), near edge image-right (the right arm): apart in y, so
        # the two arms do not meet (both on the centroid's column collide)
        for du, far in ((-side_px, True), (side_px, False)):
            u = int(round(c[0] + du))
            rows = np.nonzero(seg.mask[:, u])[0] if 0 <= u < seg.mask.shape[1] else np.zeros(0, int)
            if len(rows) < 2 * inset_px + 2:
                return None
            v = float(rows[0]) + inset_px if far else float(rows[-1]) - inset_px
            theta = float(direction_to_image_angle(c - np.array([u, v])))
            poses.append(pose_from_pixel(u, v, None, obs, theta=theta))
        return MoveAction(poses[0], poses[1], (0.0, float(dy_m)))

    def plan_before_fold(self, seg, obs) -> tuple[list[MoveAction], str]:
        """The move before the first line: the turns (``plan_turn``: the short way round, then the other sense), else
        the centring move (``plan_centring``); ([], why neither)."""
        turns, why = plan_turn(seg, obs, self.params)
        if turns:
            return turns, ""
        m, why_not = self.plan_centring(seg, obs)
        return ([m], "") if m is not None else ([], f"{why}; no centring: {why_not}")

    def plan_centring(self, seg, obs) -> tuple[MoveAction | None, str]:
        """The y-only move that brings the garment's centre to ``centre_y_m`` before the first line, when no turn
        does it: (action, '') or (None, why none)."""
        p = self.params
        if p.centre_y_m is None:
            return None, "centring before folding is off (centre_y_m None)"
        y = world_centroid(seg, obs)[1]
        dy = p.centre_y_m - y
        if abs(dy) <= p.centre_y_tolerance_m:
            return None, f"the centre lies at y = {y:.3f} m, within {p.centre_y_tolerance_m} m of {p.centre_y_m} m"
        action = self.plan_y_move(seg, obs, float(np.clip(dy, -0.1, 0.1)))
        return (action, "") if action is not None else (None, "the mask is too thin beside its centre to hold")

    def shift_for(self, action: FoldAction) -> float:
        """World-x shift (m) after no candidate planned: toward the robot if a pick is far, away if a place is near."""
        p = self.params
        picks = [q for q in (action.pick_1, action.pick_2) if q is not None]
        places = [q for q in (action.place_1, action.place_2) if q is not None]
        if max(q.x for q in picks) > p.far_pick_x_m:
            return -p.shift_step_m
        return p.shift_step_m if min(q.x for q in places) < p.near_place_x_m else 0.0

    def long_fold_shift_m(self, line, seg, obs) -> float:
        """World-x shift (m) before a long fold over ``line`` that brings the line's x L (where it crosses the
        garment's centre) to ``long_fold_line_x_m``. With ``long_fold_move_only_unfit``, only when the fold does not
        fit the long band (``params.long_fold_band_x_m``): the part folded over spans d from the line (its
        farthest outline point), so picks and places span [L - d, L + d]; a fold that fits the band somewhere goes
        to the nearest L where it does, one too wide for it (the 0.50 m shirt's half) to ``long_fold_line_x_m``.
        0.0: not a long fold, within the tolerance, or the rule is off."""
        p = self.params
        if p.long_fold_line_x_m is None or seg.empty or not is_long_fold(line, obs, p.long_fold_max_angle_deg):
            return 0.0
        span = long_fold_span(line, seg, obs)
        if span is None:
            return 0.0
        L, d = span
        x0, x1 = p.long_fold_band_x_m
        fits = 2 * d <= x1 - x0
        goal = float(np.clip(L, x0 + d, x1 - d)) if fits and p.long_fold_move_only_unfit else p.long_fold_line_x_m
        dx = goal - L
        return 0.0 if abs(dx) <= p.long_fold_line_tolerance_m else float(np.clip(dx, -p.long_fold_max_shift_m,
                                                                                  p.long_fold_max_shift_m))

    def _long_fold_move(self, ctx, lines: list, i: int, seg, obs, rep) -> tuple:
        """Before line ``i``: the x-only move ``long_fold_shift_m`` asks for, if any; the lines from ``i`` follow
        the garment. Returns the (fresh, if it moved) (obs, seg)."""
        dx = self.long_fold_shift_m(lines[i], seg, obs)
        if not dx:
            return obs, seg
        res, (du, dv) = self._move(ctx, seg, obs, self.shift_target(seg, obs, dx))
        log.info("before long fold line %d: x shift %.3f m to fit the reach band", i, dx)
        if res is not None:
            rep.moves.append(res)
        lines[i:] = [_shift_line(ln, du, dv) for ln in lines[i:]]
        return _observe(ctx)

    def shift_target(self, seg, obs, dx_m: float) -> tuple[float, float]:
        """Network pixel the centroid must go to for a world-x shift of ``dx_m`` (x only)."""
        from perception.camera import world_to_pixel

        c = np.array(xy_from_pixel(*seg.centroid, obs))
        p = world_to_pixel(np.array([[c[0] + dx_m, c[1], 0.04]]), obs.intrinsics, obs.T_world_camera)[0]
        return float(seg.centroid[0]), float(p[1])

    def run(self, ctx: SkillContext, instruction: str = "tshirt") -> InstructionFoldReport:
        from perception.checks import too_far_for_folding
        from perception.folding import plan_fold
        from perception.instructions import load_instruction
        from perception.registration import choose_alternative, register

        p = self.params
        t0 = ctx.robot.now()
        Home().run(HomeAction(), ctx)
        obs, seg = _observe(ctx)
        turn = centring = None
        if p.turn_before_fold:  # (off: folded as it lies, as in the trees)
            moves, why = self.plan_before_fold(seg, obs)
            if moves:
                res = Move().run_first(moves, ctx)
                Home().run(HomeAction(), ctx)
                what = "turn" if moves[0].turn_rad else "centring"
                log.info("%s before folding: %s %s %s", what, res.status, res.reason.value, res.message[:300])
                turn, centring = (res, None) if moves[0].turn_rad else (None, res)
                obs, seg = _observe(ctx)
            else:
                log.info("no turn before folding: %s", why)
        inst = load_instruction(instruction)
        reg = register(seg, inst)
        alt_index, alt = choose_alternative(inst, reg)
        lines = list(alt.lines)
        reports, areas, frames = [], [int(seg.area_px)], [obs.gray]
        for i in range(len(lines)):
            rep = LineReport(i)
            lf = self.line_folder(alt_index, i)  # this line's settings: the instruction's, then its own
            lp = lf.params
            fold = Fold(lp.fold)
            reports.append(rep)
            obs, seg = _observe(ctx)
            if lp.move_before_fold and too_far_for_folding(seg):
                res, (du, dv) = lf._move(ctx, seg, obs, lf.fold_move_target())
                if res is not None:
                    rep.moves.append(res)
                lines[i:] = [_shift_line(ln, du, dv) for ln in lines[i:]]
                obs, seg = _observe(ctx)
            obs, seg = lf._long_fold_move(ctx, lines, i, seg, obs, rep)
            for attempt in range(2):
                plan = plan_fold(seg, lines[i], fold_plan_params(obs, lines[i], lp, seg))
                if not plan.ok:
                    rep.message = f"no fold plan for line {i}: {plan.reason}"
                    break
                cands = [lf.clamp_places(c) for c in fold_candidates(plan, i, obs)]
                dy = lf.side_shift_for(cands[0]) if attempt == 0 and lp.side_move_before_fold else 0.0
                action = lf.plan_y_move(seg, obs, dy) if dy else None
                if action is not None:  # a side fold beyond the far arm's reach: move the garment sideways first
                    c0 = np.asarray(seg.centroid, float)
                    res = Move().run(action, ctx)
                    Home().run(HomeAction(), ctx)
                    log.info("side fold, move by %.3f m in y: %s %s", dy, res.status, res.message[:200])
                    rep.moves.append(res)
                    obs, seg = _observe(ctx)
                    du, dv = np.asarray(seg.centroid, float) - c0  # the lines follow the garment as it moved
                    lines[i:] = [_shift_line(ln, float(du), float(dv)) for ln in lines[i:]]
                    plan = plan_fold(seg, lines[i], fold_plan_params(obs, lines[i], lp, seg))
                    if not plan.ok:
                        rep.message = f"no fold plan for line {i} after the side move: {plan.reason}"
                        break
                    cands = [lf.clamp_places(c) for c in fold_candidates(plan, i, obs)]
                rep.result = fold.run_first(cands, ctx)
                if rep.result.ok and rep.result.details.get("candidate", 0) >= 1:
                    # one arm folded one pick: re-image and fold what is still on the fold side of the line
                    rep.extra.extend(lf._fold_rest(ctx, fold, lines[i], i, int(plan.extra["fold_area_px"])))
                if rep.result.ok or rep.result.reason not in PLANNING_REASONS or attempt or not lp.shift_on_unreachable:
                    break
                dx = lf.shift_for(cands[0])
                if dx == 0.0:
                    break
                res, (du, dv) = lf._move(ctx, seg, obs, lf.shift_target(seg, obs, dx))
                if res is None or not res.ok:
                    break
                rep.moves.append(res)
                lines[i:] = [_shift_line(ln, du, dv) for ln in lines[i:]]
                obs, seg = _observe(ctx)
            if rep.result is not None and not rep.result.ok:
                rep.message = f"{rep.result.reason.value}: {rep.result.message[:200]}"
            Home().run(HomeAction(), ctx)
            obs, seg = _observe(ctx)
            areas.append(int(seg.area_px))
            frames.append(obs.gray)
            if self.after_line is not None:
                self.after_line(i, alt_index, rep)
            if not rep.ok:
                break
        return InstructionFoldReport(inst.name, alt_index, reports, areas, ctx.robot.now() - t0, frames, turn,
                                     centring)


def fold_instruction(ctx: SkillContext, instruction: str = "tshirt", params: InstructionFoldParams | None = None,
                     after_line=None) -> InstructionFoldReport:
    """Fold ``instruction``'s lines; ``params`` None: the defaults with the instruction file's own settings
    (``instruction_params``)."""
    if params is None:
        from perception.instructions import load_instruction

        params = instruction_params(load_instruction(instruction))
    return InstructionFolder(params, after_line).run(ctx, instruction)
