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
from skills.fold import Fold, FoldAction, FoldParams
from skills.fold_reach import is_long_fold, long_fold_span
from skills.home import Home, HomeAction
from skills.move import Move, MoveAction
from skills.pixels import LONG_FOLD_REACH_BOX_M, pose_from_pixel, world_centroid, xy_from_pixel
from skills.turn import plan_turn  # noqa: F401  (re-exported: the turn before the first line)
from skills.types import Reason, SkillResult

log = logging.getLogger(__name__)
PLANNING_REASONS = (Reason.UNREACHABLE, Reason.IK_FAILED, Reason.COLLISION)


@dataclass(frozen=True)
class InstructionFoldParams:
    move_before_fold: bool = True  # the reference's should_move_for_folding check before every line
    move_target_full_px: tuple[float, float] = (1032 / 2 + 90, 772 / 2 - 30)  # reference x_offset = -30 for folds
    # picks of the move no lower in the image than this full-frame row (the reference's 2-second fold uses
    # margin_bottom = 260, i.e. row 512; its instruction fold 682): a hem grasp at x ~ 0.2 m dragged toward the
    # robot is out of our IK's reach
    move_margin_bottom_full_px: float = 772 - 260
    shift_on_unreachable: bool = True
    shift_step_m: float = 0.05  # one corrective move when no fold candidate plans
    far_pick_x_m: float = 0.52  # a pick beyond this x: shift toward the robot ...
    near_place_x_m: float = 0.24  # ... else a place nearer than this: shift away
    min_place_x_m: float | None = 0.24  # places nearer than this are moved away (see clamp_places)
    # after a single-arm fold (the other pick out of reach of both arms together), fold what is left on the fold
    # side of the line from a fresh image, up to this many times, while more than this share of the part is left
    rest_passes: int = 2
    rest_area_ratio: float = 0.25
    # before the first line: turn the garment about its centre to where it is shallowest in world x, when it lies
    # deeper in x than our arms' fold reach band (skills.pixels.FOLD_REACH_BOX_M, 0.35 m) and the turn
    # makes it at least ``turn_min_gain_m`` shallower (a smoothed towel lying along x: 0.50 -> 0.30 m); the hands
    # hold the axis the turn lays along y, ``turn_grasp_ratio`` of the garment's length along it from its middle
    # (measured on the flat towel turned 90 deg: 0.36 of 0.50 m -> coverage 0.99 / 0.92 for the two senses, 0.28 ->
    # 0.98; benchmarks/turn.py)
    turn_before_fold: bool = True
    turn_min_gain_m: float = 0.05
    turn_grasp_ratio: float = 0.33
    turn_centre_x_m: float | None = 0.40  # the turn also brings the centre to this x (None: stays), by <= 0.1 m
    # The garment's centre is brought to this world y before the first line (None: it stays): by the turn when it
    # turns, else by a y-only move (plan_y_move) when it lies more than centre_y_tolerance_m off; by <= 0.1 m.
    # Measured from flat (benchmarks/flat_fold.py, the towel 6-12 cm off the middle): a centre that far off puts one
    # gate fold's picks out of reach; centred at 0.0 the fold rule passes 11/12 vs 4/12 (lying along x, turned
    # first) and 3/12 vs 1/12 (lying across). But in towel episodes (experiments/centring.yaml, seeds 0-29) 1/30 with
    # it vs 4/30 without: off by default, as the side move (docs/evaluation.md, eighth session).
    centre_y_m: float | None = None
    centre_y_tolerance_m: float = 0.03
    # side_move_before_fold: a side fold (both picks on one side of the body: the towel's gate folds, picks at
    # |y| ~ 0.2-0.27 m) is first moved sideways (y only, by at most side_fold_max_shift_m) until its nearer pick lies
    # at side_fold_cross_y_m. Measured from flat (benchmarks/flat_fold.py, towel, 12 poses): the fold rule passes
    # 4/12 with it vs 0/12 without (highest node median 5.6 vs 6.4 cm; IoU median 0.69 vs 0.74), +13.7 s robot time
    # per towel; but in towel episodes (experiments/side_move.yaml and the bench, seeds 0-29) 2/30 with it and 2/30
    # without, +9-17 s: off by default (docs/evaluation.md, seventh session). The tree's switch is its param
    # side_move_before_fold; side_fold_cross_y_m = None turns the rule off everywhere.
    side_move_before_fold: bool = False
    side_fold_cross_y_m: float | None = 0.15
    side_fold_max_shift_m: float = 0.12
    # A long fold (its line within long_fold_max_angle_deg of world y, so each hand carries its pick along x on its
    # own side of the body: the t-shirt's third line, the towel's half fold) that does not fit the side folds' band
    # (0.22-0.57 m) where it lies plans inside skills.pixels.LONG_FOLD_REACH_BOX_M (x 0.15-0.60 m); the 0.50 m
    # shirt's half fits neither. One that does not fit the long band either is first moved along x (at most
    # long_fold_max_shift_m): to where it fits, or its line to long_fold_line_x_m, the band's middle, when it fits
    # nowhere, if that is more than long_fold_line_tolerance_m away (moving before the first line instead, while the
    # garment still lay flat, measured the same on the flat t-shirt). None: no move. long_fold_reach_only_unfit /
    # long_fold_move_only_unfit = False give every long fold the long band / the move to long_fold_line_x_m.
    # Measured (docs/evaluation.md, twelfth session): both False fold more flat towels (benchmarks/flat_fold.py, 12
    # poses: 9/12 vs 7/12, turned first 12/12) but fewer in episodes (6/30 vs 8/30, seeds 30-59; 7.9 vs 11.2 FPH,
    # the move costing ~5 s). The tree's PlanLongFoldMove runs the same rule.
    long_fold_reach: bool = True
    # The long band's x extent (m; its y extent is LONG_FOLD_REACH_BOX_M's). Measured (sixteenth session, Fold.plan,
    # two hands pushing in toward the robot, places at x 0.14-0.20 m): whole folds plan from x 0.64 m when the hands
    # are >= 16 cm apart (|y| 0.08-0.10 m), from 0.60 m only at 14 cm (|y| 0.07), not from 0.65 m; the default keeps
    # the band every pair of picks reaches. (0.15, 0.64) with edge picks (0.15, 0.85), the line at 0.40 m, no move
    # before folding and flat fold heights: the flat t-shirt 1/12 (IoU median 0.73), but the towel's saved
    # hand-overs 11/23 against 14/23 (docs/evaluation.md, sixteenth session): a comparison knob, not shipped.
    long_fold_band_x_m: tuple[float, float] = LONG_FOLD_REACH_BOX_M[0]
    long_fold_max_angle_deg: float = 30.0
    long_fold_line_x_m: float | None = 0.375
    long_fold_move_only_unfit: bool = True
    long_fold_reach_only_unfit: bool = True
    long_fold_line_tolerance_m: float = 0.02
    long_fold_max_shift_m: float = 0.10
    # Corner snapping (perception.folding.FoldParams.snap_px) for a long fold: off, measured on the flat t-shirt's
    # third line: snapping moved one pick onto the shoulder corner, 3-6 cm further than the other and outside the
    # band, and the fold sheared.
    long_fold_snap_px: float = 0.0
    # Where a long fold holds its far edge: fractions of the garment's width on the line, each pick held just inside
    # the edge where that lies beyond reach (perception.folding.FoldParams.edge_picks); () = the largest
    # quadrilateral. Off, measured on the flat t-shirt (benchmarks/flat_fold.py, 12 poses, 0/12 every way): (0.1,
    # 0.9) brings the worst keypoint median from 22.4 to 13.1 cm but the IoU median from 0.63 to 0.59, (0.03, 0.97)
    # 17.2 cm / 0.56; our side folds leave the shirt's strip 13-16 cm wide where two hands need >= 14 cm apart.
    long_fold_edge_picks: tuple = ()
    # ... only for these lines of the instruction (indices; None: every long fold). The t-shirt's are for its half
    # fold (line 2): on its saved hand-overs (a shirt lying turned, its side folds across the robot) edge picks on
    # every long fold completed 6 of 11 folds against 8 of 11 without (seventeenth session, docs/evaluation.md).
    long_fold_edge_pick_lines: tuple | None = None
    fold: FoldParams = FoldParams()

    def validate(self) -> "InstructionFoldParams":
        """Raises skills.params.BadParamsError naming the first field out of its range (what a settings file or a
        flag could get wrong without its kind being wrong: a reversed band, a fraction beyond 1)."""
        from skills.params import BadParamsError

        def pair(key, lo, hi, allow_empty=False):
            v = getattr(self, key)
            if allow_empty and len(v) == 0:
                return
            ok = len(v) == 2 and all(isinstance(c, (int, float)) and not isinstance(c, bool) for c in v)
            if not ok or not (lo <= v[0] < v[1] <= hi):
                raise BadParamsError(key, f"takes [lo, hi] with {lo} <= lo < hi <= {hi}"
                                          f"{' (or [] for none)' if allow_empty else ''}, got {list(v)!r}")

        pair("long_fold_band_x_m", 0.0, 1.0)
        pair("long_fold_edge_picks", 0.0, 1.0, allow_empty=True)
        ranges = {"turn_grasp_ratio": (0.05, 0.5), "rest_area_ratio": (0.0, 1.0), "long_fold_max_angle_deg": (0, 90),
                  "long_fold_line_tolerance_m": (0.0, 0.2), "long_fold_max_shift_m": (0.0, 0.3),
                  "side_fold_max_shift_m": (0.0, 0.3), "shift_step_m": (0.0, 0.2), "centre_y_tolerance_m": (0.0, 0.2)}
        for key, (lo, hi) in ranges.items():
            v = getattr(self, key)
            if not lo <= v <= hi:
                raise BadParamsError(key, f"takes a number in [{lo}, {hi}], got {v!r}")
        lines = self.long_fold_edge_pick_lines
        if lines is not None and not (isinstance(lines, (tuple, list)) and all(
                isinstance(i, int) and not isinstance(i, bool) and i >= 0 for i in lines)):
            raise BadParamsError("long_fold_edge_pick_lines", f"takes null (every long fold) or a list of line "
                                                              f"indices (0 = the first line), got {lines!r}")
        if not isinstance(self.rest_passes, int) or not 0 <= self.rest_passes <= 5:
            raise BadParamsError("rest_passes", f"takes an integer in [0, 5], got {self.rest_passes!r}")
        return self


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


def move_action_from_plan(plan, seg, obs) -> MoveAction:
    """Perception's move plan (network px) -> MoveAction (world poses, world shift of the mask centre)."""
    (u1, v1), (u2, v2) = plan.picks[0], plan.picks[-1]
    p1 = pose_from_pixel(u1, v1, None, obs, theta=plan.angles[0])
    p2 = pose_from_pixel(u2, v2, None, obs, theta=plan.angles[-1])
    c, t = np.array(xy_from_pixel(*seg.centroid, obs)), np.array(xy_from_pixel(*plan.extra["target"], obs))
    return MoveAction(p1, p2, tuple(map(float, t - c)))


def fold_plan_params(obs, line=None, params: InstructionFoldParams = InstructionFoldParams(), seg=None,
                     index: int | None = None):
    """Perception's fold planning with picks and places inside our arms' reach (``skills.pixels.fold_reach_quad``):
    for a long fold (``is_long_fold``, with ``params.long_fold_reach``) the long band (``LONG_FOLD_REACH_BOX_M``, its
    x extent ``params.long_fold_band_x_m``), ``params.long_fold_snap_px`` and the edge picks (for line ``index``
    when ``long_fold_edge_pick_lines`` names it, or names none) -- with ``long_fold_reach_only_unfit`` and ``seg``
    given, only when the fold does not fit ``FOLD_REACH_BOX_M`` where it lies -- else ``FOLD_REACH_BOX_M``."""
    from perception.folding import FoldParams as PlanParams
    from skills.pixels import FOLD_REACH_BOX_M, fold_reach_quad

    long = line is not None and params.long_fold_reach and is_long_fold(line, obs, params.long_fold_max_angle_deg)
    if long and params.long_fold_reach_only_unfit and seg is not None:
        span = long_fold_span(line, seg, obs)
        x0, x1 = FOLD_REACH_BOX_M[0]
        long = span is None or not (x0 <= span[0] - span[1] and span[0] + span[1] <= x1)
    if long:
        box = (tuple(params.long_fold_band_x_m), LONG_FOLD_REACH_BOX_M[1])
        only = params.long_fold_edge_pick_lines
        edge = tuple(params.long_fold_edge_picks) if only is None or index in tuple(only) else ()
        return PlanParams(reachable_quad=fold_reach_quad(obs, box), snap_px=params.long_fold_snap_px, edge_picks=edge)
    return PlanParams(reachable_quad=fold_reach_quad(obs, FOLD_REACH_BOX_M))


def side_fold_shift_m(y1: float, y2: float, params: InstructionFoldParams = InstructionFoldParams()) -> float:
    """World-y shift (m) of the garment before a fold whose two picks lie at world y ``y1``, ``y2``: a side fold
    (both on one side of the body) whose nearer pick lies beyond ``params.side_fold_cross_y_m`` is brought to it,
    by at most ``side_fold_max_shift_m``; 0.0 for any other fold or when the rule is off."""
    lim = params.side_fold_cross_y_m
    if lim is None or y1 * y2 <= 0 or min(abs(y1), abs(y2)) <= lim:
        return 0.0
    return -float(np.sign(y1)) * min(min(abs(y1), abs(y2)) - lim, params.side_fold_max_shift_m)


def fold_candidates(plan, index: int, obs) -> list[FoldAction]:
    """[bimanual, one arm at each pick] for perception's FoldPlan of line ``index``."""
    poses = [pose_from_pixel(u, v, None, obs, theta=a) for (u, v), a in zip(plan.picks, plan.angles)]
    places = [pose_from_pixel(u, v, None, obs, theta=a) for (u, v), a in zip(plan.places, plan.angles)]
    if len(poses) == 1:
        return [FoldAction(poses[0], places[0], fold_index=index)]
    # then one arm at the fold part's edge point nearest the picks' middle (carries the part straight), then one arm
    # at each pick alone
    out = [FoldAction(poses[0], places[0], poses[1], places[1], index)]
    if "single_pick" in plan.extra:
        a = plan.extra["single_angle"]
        out.append(FoldAction(pose_from_pixel(*plan.extra["single_pick"], None, obs, theta=a),
                              pose_from_pixel(*plan.extra["single_place"], None, obs, theta=a), fold_index=index))
    out += [FoldAction(p, q, fold_index=index) for p, q in zip(poses, places)]
    return out


class InstructionFolder:
    """Runs an instruction's lines on ``ctx`` (needs ``ctx.world.camera``); see the module docstring."""

    def __init__(self, params: InstructionFoldParams = InstructionFoldParams(), after_line=None):
        self.params = params
        # called as after_line(index, alternative, LineReport) once each line is done and the arms are home (e.g.
        # benchmarks/flat_fold.py --per-line measures the cloth there)
        self.after_line = after_line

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
            plan = plan_fold(seg, line, fold_plan_params(obs, line, self.params, seg, index))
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
        target = self.fold_move_target()
        fold = Fold(p.fold)
        for i in range(len(lines)):
            rep = LineReport(i)
            reports.append(rep)
            obs, seg = _observe(ctx)
            if p.move_before_fold and too_far_for_folding(seg):
                res, (du, dv) = self._move(ctx, seg, obs, target)
                if res is not None:
                    rep.moves.append(res)
                lines[i:] = [_shift_line(ln, du, dv) for ln in lines[i:]]
                obs, seg = _observe(ctx)
            obs, seg = self._long_fold_move(ctx, lines, i, seg, obs, rep)
            for attempt in range(2):
                plan = plan_fold(seg, lines[i], fold_plan_params(obs, lines[i], p, seg, i))
                if not plan.ok:
                    rep.message = f"no fold plan for line {i}: {plan.reason}"
                    break
                cands = [self.clamp_places(c) for c in fold_candidates(plan, i, obs)]
                dy = self.side_shift_for(cands[0]) if attempt == 0 and p.side_move_before_fold else 0.0
                action = self.plan_y_move(seg, obs, dy) if dy else None
                if action is not None:  # a side fold beyond the far arm's reach: move the garment sideways first
                    c0 = np.asarray(seg.centroid, float)
                    res = Move().run(action, ctx)
                    Home().run(HomeAction(), ctx)
                    log.info("side fold, move by %.3f m in y: %s %s", dy, res.status, res.message[:200])
                    rep.moves.append(res)
                    obs, seg = _observe(ctx)
                    du, dv = np.asarray(seg.centroid, float) - c0  # the lines follow the garment as it moved
                    lines[i:] = [_shift_line(ln, float(du), float(dv)) for ln in lines[i:]]
                    plan = plan_fold(seg, lines[i], fold_plan_params(obs, lines[i], p, seg, i))
                    if not plan.ok:
                        rep.message = f"no fold plan for line {i} after the side move: {plan.reason}"
                        break
                    cands = [self.clamp_places(c) for c in fold_candidates(plan, i, obs)]
                rep.result = fold.run_first(cands, ctx)
                if rep.result.ok and rep.result.details.get("candidate", 0) >= 1:
                    # one arm folded one pick: re-image and fold what is still on the fold side of the line
                    rep.extra.extend(self._fold_rest(ctx, fold, lines[i], i, int(plan.extra["fold_area_px"])))
                if rep.result.ok or rep.result.reason not in PLANNING_REASONS or attempt or not p.shift_on_unreachable:
                    break
                dx = self.shift_for(cands[0])
                if dx == 0.0:
                    break
                res, (du, dv) = self._move(ctx, seg, obs, self.shift_target(seg, obs, dx))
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


def instruction_params(instruction, overrides=None, base: InstructionFoldParams = InstructionFoldParams(),
                       where: str = "override") -> InstructionFoldParams:
    """``base`` with the instruction file's fold settings (its ``params``: fields of InstructionFoldParams, ``fold``
    nested for FoldParams), then ``overrides`` (a mapping of the same, e.g. a command line's) on top: defaults <
    the garment's instruction < the user's explicit choice. A bad setting in the file raises InstructionError
    naming the file, its line and the key; one in ``overrides`` raises skills.params.BadParamsError naming
    ``where``."""
    from perception.errors import InstructionError
    from skills.params import BadParamsError, with_overrides

    try:  # (instruction None: no file, the defaults)
        params = with_overrides(base, getattr(instruction, "params", None) or {}, "params").validate()
    except BadParamsError as e:
        lines = getattr(instruction, "param_lines", None) or {}
        sub = e.key.split(".", 1)[1] if e.key.startswith("params.") else e.key
        line = lines.get(sub) or lines.get(sub.split(".")[0]) or lines.get("<params>")
        where = f"{instruction.source}:{line}" if line else instruction.source
        raise InstructionError(where, e.key if e.key.startswith("params.") else f"params.{e.key}", e.problem) from None
    if not overrides:
        return params
    out = with_overrides(params, overrides, where)
    try:
        return out.validate()
    except BadParamsError as e:
        raise BadParamsError(f"{where}.{e.key}", e.problem) from None


def fold_instruction(ctx: SkillContext, instruction: str = "tshirt", params: InstructionFoldParams | None = None,
                     after_line=None) -> InstructionFoldReport:
    """Fold ``instruction``'s lines; ``params`` None: the defaults with the instruction file's own settings
    (``instruction_params``)."""
    if params is None:
        from perception.instructions import load_instruction

        params = instruction_params(load_instruction(instruction))
    return InstructionFolder(params, after_line).run(ctx, instruction)
