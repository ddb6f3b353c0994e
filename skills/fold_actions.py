"""From perception's plans (network pixels) to the primitives' actions (world poses), inside our arms' reach: the
fold's planning parameters per line, its candidates (bimanual, then one arm), the move before a line, and the side
fold's y shift. Used by the skills' fold loop (``skills.instruction_fold``) and the executive's leaves."""

from __future__ import annotations

import numpy as np

from skills.fold import FoldAction
from skills.fold_reach import is_long_fold, long_fold_span
from skills.fold_settings import InstructionFoldParams
from skills.move import MoveAction
from skills.pixels import LONG_FOLD_REACH_BOX_M, pose_from_pixel, xy_from_pixel


def move_action_from_plan(plan, seg, obs) -> MoveAction:
    """Perception's move plan (network px) -> MoveAction (world poses, world shift of the mask centre)."""
    (u1, v1), (u2, v2) = plan.picks[0], plan.picks[-1]
    p1 = pose_from_pixel(u1, v1, None, obs, theta=plan.angles[0])
    p2 = pose_from_pixel(u2, v2, None, obs, theta=plan.angles[-1])
    c, t = np.array(xy_from_pixel(*seg.centroid, obs)), np.array(xy_from_pixel(*plan.extra["target"], obs))
    return MoveAction(p1, p2, tuple(map(float, t - c)))


def fold_plan_params(obs, line=None, params: InstructionFoldParams = InstructionFoldParams(), seg=None):
    """Perception's fold planning with picks and places inside our arms' reach (``skills.pixels.fold_reach_quad``):
    for a long fold (``is_long_fold``, with ``params.long_fold_reach``) the long band (``LONG_FOLD_REACH_BOX_M``, its
    x extent ``params.long_fold_band_x_m``), ``params.long_fold_snap_px`` and ``params.long_fold_edge_picks`` --
    with ``long_fold_reach_only_unfit`` and ``seg`` given, only when the fold does not fit ``FOLD_REACH_BOX_M``
    where it lies -- else ``FOLD_REACH_BOX_M``. ``params`` are the line's own (``InstructionFoldParams.for_line``)."""
    from perception.folding import FoldParams as PlanParams
    from skills.pixels import FOLD_REACH_BOX_M, fold_reach_quad

    long = line is not None and params.long_fold_reach and is_long_fold(line, obs, params.long_fold_max_angle_deg)
    if long and params.long_fold_reach_only_unfit and seg is not None:
        span = long_fold_span(line, seg, obs)
        x0, x1 = FOLD_REACH_BOX_M[0]
        long = span is None or not (x0 <= span[0] - span[1] and span[0] + span[1] <= x1)
    if long:
        box = (tuple(params.long_fold_band_x_m), LONG_FOLD_REACH_BOX_M[1])
        return PlanParams(reachable_quad=fold_reach_quad(obs, box), snap_px=params.long_fold_snap_px,
                          edge_picks=tuple(params.long_fold_edge_picks))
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
