"""Move, drag and hold-point heuristics (facts 4.5, 5.4, 5.5), in network pixels.

All angles are push-in directions in the image-angle convention of perception.camera. (The reference's move
heuristic returned the OUTWARD normal and then grasped with reversed signs; that is the same physical motion as the
inward normal with the normal grasp, so every heuristic here returns inward angles.)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.camera import direction_to_image_angle, full_to_net_points
from perception.folding import (NET_PX_PER_FULL_PX, best_pick_pair, circular_mean, inward_normal_angles,
                                line_contour_intersections)
from perception.segmentation import segmentation_from_mask
from perception.types import FoldLine, FoldPlan, Point, Segmentation
from world.types import NET_H, NET_W

_P = NET_PX_PER_FULL_PX


def _net(u_full: float, v_full: float) -> Point:
    p = full_to_net_points(np.array([u_full, v_full], float))
    return float(p[0]), float(p[1])


def _pts(a) -> tuple[Point, ...]:
    return tuple((float(p[0]), float(p[1])) for p in np.atleast_2d(a))


# ----------------------------------------------------------------------------------------------------------- move
@dataclass(frozen=True)
class MoveParams:
    target: Point = _net(1032 / 2 + 90, 772 / 2 - 40)  # "centre before robot" (full (606, 346)), ~world (0.41, -0.01)
    x_only: bool = False  # keep the centroid's u: move only toward/away from the robot (image v = world x)
    y_only: bool = False  # keep the centroid's v
    margin: tuple[float, float, float, float] = (*_net(110, 60), *_net(1032 - 10, 772 - 90))  # u0, v0, u1, v1
    merge_px: float = 30 * _P
    min_shift_px: float = 1.0  # a smaller shift is "already_at_target"
    max_candidates: int = 300


def plan_move(seg: Segmentation, params: MoveParams = MoveParams()) -> FoldPlan:
    """Two picks on the garment half facing the target, maximising the quadrilateral with the two boundary points
    on the perpendicular through the centroid; places = picks shifted by (target - centroid)."""
    if seg.empty:
        return FoldPlan(reason="empty_mask")
    c = np.asarray(seg.centroid)
    target = np.asarray(params.target, float).copy()
    if params.x_only:
        target[0] = c[0]
    if params.y_only:
        target[1] = c[1]
    shift = target - c
    dist = float(np.linalg.norm(shift))
    extra = {"target": tuple(map(float, target)), "shift": tuple(map(float, shift))}
    if dist < params.min_shift_px:
        return FoldPlan(reason="already_at_target", extra=extra)
    toward = shift / dist
    perp = np.array([-toward[1], toward[0]])
    ts = line_contour_intersections(seg.contour, FoldLine(tuple(c), tuple(c + perp)))
    if len(ts) < 2:
        return FoldPlan(reason="degenerate_mask", extra=extra)
    a, b = c + ts[0] * perp, c + ts[-1] * perp
    h, w = seg.mask.shape
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    half = seg.mask & ((u - c[0]) * toward[0] + (v - c[1]) * toward[1] >= 0)
    part = segmentation_from_mask(half)
    if part.empty:
        return FoldPlan(reason="degenerate_mask", extra=extra)
    C = part.contour
    u0, v0, u1, v1 = params.margin
    keep = ((C - c) @ toward > 2.0) & (C[:, 0] >= u0) & (C[:, 0] <= u1) & (C[:, 1] >= v0) & (C[:, 1] <= v1)
    idx = np.nonzero(keep)[0]
    if len(idx) == 0:
        return FoldPlan(reason="garment_outside_margin", extra=extra)
    pick_idx, _ = best_pick_pair(a, b, C, idx, params.max_candidates)
    picks = C[pick_idx]
    angles = inward_normal_angles(C, pick_idx, part.mask)
    if np.linalg.norm(picks[0] - picks[1]) < params.merge_px:
        p, ang = picks.mean(axis=0), circular_mean(angles)
        return FoldPlan(_pts(p), _pts(p + shift), (ang,), True, "", (ang,), extra)
    order = np.argsort(picks[:, 0])
    picks, angles = picks[order], angles[order]
    return FoldPlan(_pts(picks), _pts(picks + shift), tuple(map(float, angles)), False, "",
                    tuple(map(float, angles)), extra)


# ----------------------------------------------------------------------------------------------------------- drag
DRAG_DISTANCE_PX = 50 * _P  # reference: 50 full px (~4.6 cm)


def drag_places(p1: Point, p2: Point, centroid: Point, distance_px: float = DRAG_DISTANCE_PX,
                shape: tuple[int, int] = (NET_H, NET_W)) -> tuple[Point, Point]:
    """Places for a drag: both picks pushed ``distance_px`` perpendicular to the line p1-p2, away from the centroid,
    clipped to the image. Works for any line direction (no slope, so no division by zero). If the picks coincide the
    push goes straight away from the centroid; if the centroid lies on the line there is no "away", and the push
    goes toward the image top (or right for a horizontal normal) -- an arbitrary but deterministic choice."""
    a, b, c = (np.asarray(x, float) for x in (p1, p2, centroid))
    d = b - a
    if np.linalg.norm(d) < 1e-9:
        n = a - c
        if np.linalg.norm(n) < 1e-9:
            n = np.array([0.0, -1.0])
    else:
        n = np.array([-d[1], d[0]])
        side = n @ ((a + b) / 2 - c)
        if abs(side) < 1e-9:
            side = -n[1] if abs(n[1]) > 1e-9 else n[0]  # toward image top, else image right
        n = n * np.sign(side)
    n = n / np.linalg.norm(n)
    h, w = shape
    lo, hi = np.zeros(2), np.array([w - 1.0, h - 1.0])
    pa, pb = np.clip(a + distance_px * n, lo, hi), np.clip(b + distance_px * n, lo, hi)
    return (float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1]))


# ----------------------------------------------------------------------------------------------------------- hold
@dataclass(frozen=True)
class Hold:
    """Where the second arm presses the garment during a single-arm pick-and-place; ``point`` None = no hold."""

    point: Point | None
    angle: float = 0.0
    reason: str = ""


@dataclass(frozen=True)
class HoldParams:
    min_dist_px: float = 110 * _P  # no hold if less garment than this lies behind the pick (~10 cm)
    near_weight: float = 0.6
    margin: tuple[float, float, float, float] = (*_net(140, 162), *_net(1032 - 20, 772 - 100))  # u0, v0, u1, v1


def hold_point(seg: Segmentation, pick: Point, place: Point, params: HoldParams = HoldParams()) -> Hold:
    """Hold point on the extension of the place->pick line behind the pick (facts 5.4)."""
    p, q = np.asarray(pick, float), np.asarray(place, float)
    if seg.empty:
        return Hold(None, reason="empty_mask")
    d = q - p
    if np.linalg.norm(d) < 1e-9:
        return Hold(None, reason="pick_equals_place")
    u = d / np.linalg.norm(d)
    ts = line_contour_intersections(seg.contour, FoldLine(tuple(p), tuple(p + u)))
    if len(ts) < 2:
        return Hold(None, reason="line_misses_garment")
    near_dist, far_dist = -ts[-1], -ts[0]  # signed distance along -u: <= 0 ahead, >= 0 behind the pick
    if far_dist < params.min_dist_px:
        return Hold(None, reason="too_little_garment_behind_pick")
    hold_dist = np.clip(params.near_weight * near_dist + (1 - params.near_weight) * far_dist, params.min_dist_px,
                        far_dist + 3 * _P)
    h = p - hold_dist * u
    u0, v0, u1, v1 = params.margin
    # Perpendicular to the pull (reference: world yaw atan2(u_x, u_y) + pi/2 == image angle of the pull + pi/2).
    angle = float(np.mod(direction_to_image_angle(u) + np.pi / 2, 2 * np.pi))
    if not (u0 <= h[0] <= u1 and v0 <= h[1] <= v1):
        return Hold(None, angle, "hold_outside_margin")
    return Hold((float(h[0]), float(h[1])), angle)
