"""Fold-line geometry (paper, Folding Pipeline; facts 5.3), all in network pixels.

For a directed line: p_ent / p_exit are where the (infinite) line enters and leaves the garment contour; the mask
splits into the base (side of rot90(end - start)) and the fold-on-top part (left of the travel direction on screen).
The two picks are the fold-on-top contour points maximising the area of the quadrilateral (p_ent, p1, p2, p_exit),
restricted to points whose pick AND mirrored place lie in the reachable image region (the reference's fixed image
quadrilateral and its mirror). Pick angles are the inward contour normals (image-angle convention of
perception.camera); places are the picks mirrored across the line, keeping the pick angle (as the reference did).
Picks closer than ``merge_px`` become one single-arm pick. Problems come back as ``FoldPlan.reason``, never raised.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.camera import direction_to_image_angle, full_to_net_points
from perception.segmentation import segmentation_from_mask
from perception.types import FoldLine, FoldPlan, Segmentation

# Reference reachable image quadrilateral (full-frame px, facts 5.3 item 4), in network pixels.
REACHABLE_QUAD_NET = full_to_net_points(np.array([(110, 84), (1000, 104), (1000, 610), (110, 560)], float))
NET_PX_PER_FULL_PX = 256 / 875


@dataclass(frozen=True)
class FoldParams:
    merge_px: float = 30 * NET_PX_PER_FULL_PX  # picks closer than this merge into one single-arm pick (ref: 30 full px)
    reachable_quad: tuple = tuple(map(tuple, REACHABLE_QUAD_NET))  # picks and places must lie inside; () = anywhere
    min_fold_area_px: int = 15  # a smaller fold-on-top part is "nothing_to_fold"
    line_margin_px: float = 2.0  # contour points this close to the line are the cut, not a garment edge
    max_candidates: int = 300  # contour points searched pairwise (O(n^2))
    normal_radius_px: int = 6  # disc around a pick whose garment centroid gives the inward normal
    snap_px: float = 10.0  # snap picks to the nearest outline corner within this distance (the reference mapped its
    #                       winners to the nearest CHAIN_APPROX_SIMPLE vertex, i.e. to corners; 0 = off)
    snap_epsilon_px: float = 1.5  # cv2.approxPolyDP tolerance that defines the corners
    # Instead of the largest quadrilateral: the two picks on the fold part's far edge at these fractions of the
    # garment's width on the line (each the outline point farthest from the line within edge_pick_window_px of its
    # place across, moved toward the line until it and its mirror are inside reachable_quad, by at most
    # edge_pick_max_inset_px, else the quadrilateral), so the edge is carried square to the line; () = the
    # quadrilateral (the reference)
    edge_picks: tuple = ()
    edge_pick_window_px: float = 3.0
    edge_pick_max_inset_px: float = 20.0


def line_contour_intersections(contour: np.ndarray, line: FoldLine) -> np.ndarray:
    """Line parameters t (px along the unit direction from ``line.start``) where the infinite line crosses the
    closed polygon ``contour`` (N, 2); sorted."""
    if len(contour) < 3:
        return np.zeros(0)
    a = contour
    b = np.roll(contour, -1, axis=0)
    sa, sb = line.side(a), line.side(b)
    cross = (sa * sb < 0) | ((sa == 0) & (sb != 0))
    if not cross.any():
        return np.zeros(0)
    f = sa[cross] / (sa[cross] - sb[cross])
    p = a[cross] + f[:, None] * (b[cross] - a[cross])
    return np.sort((p - np.asarray(line.start)) @ line.direction)


def split_mask(mask: np.ndarray, line: FoldLine) -> tuple[np.ndarray, np.ndarray]:
    """(base, fold_on_top) bool masks: pixel centres with side > 0 are base, the rest of the garment folds over."""
    h, w = mask.shape
    u, v = np.meshgrid(np.arange(w, dtype=float), np.arange(h, dtype=float))
    n = line.base_normal
    side = (u - line.start[0]) * n[0] + (v - line.start[1]) * n[1]
    return mask & (side > 0), mask & (side <= 0)


def apply_fold(mask: np.ndarray, line: FoldLine) -> np.ndarray:
    """The garment's silhouette after an ideal fold: base united with the fold-on-top part mirrored across the line."""
    base, fold = split_mask(mask, line)
    h, w = mask.shape
    n = line.base_normal
    # Reflection as an affine x' = x - 2 ((x - s) . n) n  =  (I - 2 n n^T) x + 2 (s . n) n
    R = np.eye(2) - 2 * np.outer(n, n)
    t = 2 * (np.asarray(line.start) @ n) * n
    warped = cv2.warpAffine(fold.astype(np.uint8), np.c_[R, t], (w, h), flags=cv2.INTER_NEAREST) > 0
    return base | warped


def inward_normal_angles(contour: np.ndarray, idx: np.ndarray, mask: np.ndarray, radius_px: int = 6) -> np.ndarray:
    """Image angles of the inward normals at ``contour[idx]``: the direction from the point to the centroid of the
    mask pixels within ``radius_px`` (the normal on a straight edge, the bisector at a corner or sleeve tip, never
    pointing out of the garment; a tangent from contour neighbours turns sideways at sharp tips)."""
    h, w = mask.shape
    r = int(radius_px)
    dy, dx = np.mgrid[-r:r + 1, -r:r + 1]
    disc = dx ** 2 + dy ** 2 <= r * r
    out = np.zeros(len(idx))
    for k, i in enumerate(np.atleast_1d(idx)):
        u, v = np.rint(contour[i]).astype(int)
        uu, vv = u + dx, v + dy
        ok = disc & (uu >= 0) & (uu < w) & (vv >= 0) & (vv < h)
        inside = np.zeros_like(ok)
        inside[ok] = mask[vv[ok], uu[ok]]
        d = np.array([dx[inside].mean(), dy[inside].mean()]) if inside.any() else np.array([0.0, -1.0])
        out[k] = direction_to_image_angle(d)
    return out


def _inside_polygon(pts: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """Even-odd ray casting, vectorised: (N, 2) points in the closed polygon (M, 2)."""
    x, y = pts[:, 0:1], pts[:, 1:2]
    a, b = poly, np.roll(poly, -1, axis=0)
    crosses = (a[:, 1] > y) != (b[:, 1] > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        xi = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
    return (np.count_nonzero(crosses & (x < xi), axis=1) % 2) == 1


def best_pick_pair(a: np.ndarray, b: np.ndarray, C: np.ndarray, idx: np.ndarray,
                   max_candidates: int) -> tuple[np.ndarray, float]:
    """Contour indices (2,) among ``idx`` (evenly thinned to ``max_candidates``) maximising the quadrilateral
    (a, p1, p2, b), and its area."""
    if len(idx) > max_candidates:
        idx = idx[np.linspace(0, len(idx) - 1, max_candidates).astype(int)]
    i, j, area = max_quadrilateral(a, b, C[idx])
    return np.array([idx[i], idx[j]]), area


def edge_pick_points(C: np.ndarray, line: FoldLine, extent: tuple[float, float], fractions: tuple, window_px: float,
                     quad: np.ndarray | None, max_inset_px: float,
                     line_margin_px: float) -> tuple[np.ndarray, np.ndarray] | None:
    """Picks on the fold part's far edge: for each fraction f of ``extent`` (line parameters, px from
    ``line.start``: where the line enters and leaves the garment, so parts sticking out sideways beyond the folded
    width, as a shoulder the side folds left out, are not held), the outline point of ``C`` within ``window_px`` of
    that position (else the nearest) farthest from the line, moved straight toward the line until it and its mirror
    image lie inside ``quad`` (a hold just inside an edge beyond reach; at most ``max_inset_px``). Returns (picks
    (2, 2), the outline indices they came from) or None when an inset would exceed ``max_inset_px`` or reach the
    line."""
    along = (C - np.asarray(line.start)) @ line.direction
    lo, hi = map(float, extent)
    far = np.abs(line.side(C))
    toward = line.base_normal  # the fold part lies at side < 0: +normal points at the line
    idx, picks = [], []
    for f in fractions:
        gap = np.abs(along - (lo + float(f) * (hi - lo)))
        near = np.nonzero(gap <= max(window_px, float(gap.min()) + 1e-9))[0]
        k = int(near[int(np.argmax(far[near]))])
        p = C[k].astype(float)
        if quad is not None:
            steps = np.arange(0.0, max_inset_px + 0.5, 0.5)
            Q = p[None] + steps[:, None] * toward[None]
            ok = _inside_polygon(Q, quad) & _inside_polygon(line.mirror(Q), quad) & (line.side(Q) < -line_margin_px)
            if not ok.any():
                return None
            p = Q[int(np.argmax(ok))]
        idx.append(k)
        picks.append(p)
    return np.array(picks), np.array(idx)


def max_quadrilateral(a: np.ndarray, b: np.ndarray, cand: np.ndarray) -> tuple[int, int, float]:
    """Indices (i, j) into ``cand`` (N, 2) maximising |area(a, cand[i], cand[j], b)|, and that area."""
    d1 = cand - a  # diagonal a -> h2 uses cand[j]; diagonal h1 -> b uses cand[i]
    d2 = b - cand
    area = 0.5 * np.abs(d1[None, :, 0] * d2[:, None, 1] - d1[None, :, 1] * d2[:, None, 0])  # [i, j]
    k = int(np.argmax(area))
    i, j = divmod(k, len(cand))
    return i, j, float(area[i, j])


def snap_to_corners(C: np.ndarray, pick_idx: np.ndarray, snap_px: float, eps_px: float, line: FoldLine,
                    line_margin_px: float) -> np.ndarray:
    """Move each pick index to the nearest polygon-approximation vertex of ``C`` within ``snap_px`` (not on the cut)."""
    approx = cv2.approxPolyDP(C.astype(np.float32).reshape(-1, 1, 2), eps_px, True).reshape(-1, 2)
    approx = approx[np.abs(line.side(approx)) > line_margin_px]
    if len(approx) == 0:
        return pick_idx
    out = pick_idx.copy()
    for k, i in enumerate(pick_idx):
        dist = np.linalg.norm(approx - C[i], axis=1)
        m = int(np.argmin(dist))
        if dist[m] <= snap_px:
            out[k] = int(np.argmin(np.linalg.norm(C - approx[m], axis=1)))
    return out


def circular_mean(angles) -> float:
    a = np.asarray(angles, float)
    return float(np.mod(np.arctan2(np.sin(a).mean(), np.cos(a).mean()), 2 * np.pi))


def plan_fold(seg: Segmentation, line: FoldLine, params: FoldParams = FoldParams()) -> FoldPlan:
    """Picks, places and angles for folding ``seg`` along ``line`` (network pixels)."""
    if seg.empty:
        return FoldPlan(reason="empty_mask")
    ts = line_contour_intersections(seg.contour, line)
    if len(ts) < 2:
        return FoldPlan(reason="line_misses_garment")
    d = line.direction
    p_ent = np.asarray(line.start) + ts[0] * d
    p_exit = np.asarray(line.start) + ts[-1] * d
    base, fold = split_mask(seg.mask, line)
    extra = {"entry": tuple(map(float, p_ent)), "exit": tuple(map(float, p_exit)),
             "base_area_px": int(base.sum()), "fold_area_px": int(fold.sum())}
    if extra["fold_area_px"] < params.min_fold_area_px:
        return FoldPlan(reason="nothing_to_fold", extra=extra)
    if extra["base_area_px"] < params.min_fold_area_px:
        return FoldPlan(reason="nothing_left_as_base", extra=extra)
    part = segmentation_from_mask(fold)
    C = part.contour
    keep = np.abs(line.side(C)) > params.line_margin_px
    if params.reachable_quad:
        quad = np.asarray(params.reachable_quad, float)
        keep &= _inside_polygon(C, quad) & _inside_polygon(line.mirror(C), quad)
    idx = np.nonzero(keep)[0]
    if len(idx) == 0:
        return FoldPlan(reason="fold_part_unreachable", extra=extra)
    edge = None
    if params.edge_picks:
        edge = edge_pick_points(C, line, (ts[0], ts[-1]), params.edge_picks, params.edge_pick_window_px,
                                np.asarray(params.reachable_quad, float) if params.reachable_quad else None,
                                params.edge_pick_max_inset_px, params.line_margin_px)
    if edge is not None:
        picks, pick_idx = edge
        area = 0.0
        extra["edge_picks"] = True
    else:
        pick_idx, area = best_pick_pair(p_ent, p_exit, C, idx, params.max_candidates)
        if params.snap_px > 0:
            pick_idx = snap_to_corners(C, pick_idx, params.snap_px, params.snap_epsilon_px, line,
                                       params.line_margin_px)
        picks = C[pick_idx]
    angles = inward_normal_angles(C, pick_idx, part.mask, params.normal_radius_px)
    extra["quad_area_px"] = area
    if np.linalg.norm(picks[0] - picks[1]) < params.merge_px:
        p = picks.mean(axis=0)
        a = circular_mean(angles)
        place = line.mirror(p[None])[0]
        return FoldPlan((tuple(map(float, p)),), (tuple(map(float, place)),), (a,), True, "", (a,), extra)
    order = np.argsort(picks[:, 0])  # image-left pick first (the left arm works on the image-left side)
    picks, angles = picks[order], angles[order]
    # the one-arm alternative (both picks on one arm's side): the fold part's edge point nearest the picks' middle
    j = idx[int(np.argmin(np.linalg.norm(C[idx] - picks.mean(axis=0), axis=1)))]
    single = C[j]
    extra.update(single_pick=tuple(map(float, single)), single_place=tuple(map(float, line.mirror(single[None])[0])),
                 single_angle=float(inward_normal_angles(C, np.array([j]), part.mask, params.normal_radius_px)[0]))
    places = line.mirror(picks)
    as_pts = lambda a: tuple((float(p[0]), float(p[1])) for p in a)  # noqa: E731
    return FoldPlan(as_pts(picks), as_pts(places), tuple(map(float, angles)), False, "", tuple(map(float, angles)),
                    extra)
