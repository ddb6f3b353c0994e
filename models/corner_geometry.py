"""The corners and edges of a rectangular garment's mask (the towel), image and depth only: the outline's polygon,
its straight sides as long as the flat template's (:func:`corner_pairs`), the right-angle corners lying flat
(:func:`right_angle_corners`) and their pairs ranked short edge first (:func:`right_angle_pairs`,
:func:`pair_kind`), and the far end of a corner's edge (:func:`edge_partner`). Used by the corner flings
(``models.heuristic_corners``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import cv2
import numpy as np


# right_angle_pairs' ranking: the ends of one edge leave each corner within this angle of one of its sides (a 0.50 x
# 0.30 m rectangle's diagonal leaves them 31 and 59 deg off), and a short edge is at most this times the flat short side
PAIR_RANK_EDGE_DEG = 20.0
SHORT_EDGE_TOL = 1.2
PAIR_KINDS = ("short", "long", "other")


@dataclass(frozen=True)
class CornerPair:
    """Two corners (net pixels, (u, v)) at the ends of one straight mask side of ``length_px``."""

    a: tuple[float, float]
    b: tuple[float, float]
    length_px: float
    match: float  # |length / nearest template side - 1|


def polygon(mask: np.ndarray, eps_px: float = 3.0) -> np.ndarray:
    """(K, 2) float: the largest outer contour of ``mask`` simplified to a polygon (u, v)."""
    contours, _ = cv2.findContours(np.asarray(mask, np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.zeros((0, 2))
    c = max(contours, key=cv2.contourArea)
    return cv2.approxPolyDP(c, eps_px, True)[:, 0, :].astype(float)


def template_sides_px(template: np.ndarray) -> tuple[float, float]:
    """The flat template's two side lengths (net pixels) from its minimum-area rectangle, shorter first."""
    v, u = np.nonzero(np.asarray(template, bool))
    if len(u) < 3:
        raise ValueError("template has fewer than 3 pixels")
    (_, _), (w, h), _ = cv2.minAreaRect(np.stack([u, v], axis=1).astype(np.float32))
    return (float(min(w, h)), float(max(w, h)))


def corner_pairs(mask: np.ndarray, sides_px: tuple[float, ...], length_tol: float = 0.12, eps_px: float = 3.0,
                 border_px: int = 2) -> list[CornerPair]:
    """Polygon sides of ``mask`` within ``length_tol`` of one of ``sides_px``, best match first. Sides along the
    image border are skipped (a garment cut by the view has a straight edge there that is no garment edge)."""
    poly = polygon(mask, eps_px)
    H, W = np.asarray(mask).shape
    out = []
    for i in range(len(poly)):
        a, b = poly[i], poly[(i + 1) % len(poly)]
        if _on_border(a, b, H, W, border_px):
            continue
        length = float(np.hypot(*(b - a)))
        match = min(abs(length / s - 1.0) for s in sides_px)
        if match <= length_tol:
            out.append(CornerPair((float(a[0]), float(a[1])), (float(b[0]), float(b[1])), length, match))
    return sorted(out, key=lambda p: p.match)


@dataclass(frozen=True)
class Corner:
    """A convex vertex of the mask outline that looks like a cloth corner lying flat (net pixels, (u, v))."""

    uv: tuple[float, float]
    angle_deg: float  # interior angle of the outline polygon at the vertex
    height_m: float  # the cloth's height above the mattress just inside the vertex
    inward: tuple[float, float]  # unit bisector into the mask (the grasp's push direction)
    sides: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (0.0, 0.0))  # unit, along the two edges


def right_angle_corners(mask: np.ndarray, height_m: np.ndarray, angle_tol_deg: float = 10.0,
                        max_height_m: float = 0.01, eps_px: float = 3.0, probe_px: float = 3.0,
                        border_px: int = 2) -> list[Corner]:
    """Convex outline vertices of ``mask`` with an interior angle within ``angle_tol_deg`` of 90 degrees whose cloth
    lies within ``max_height_m`` of the mattress (median of the valid heights 3x3 around the point ``probe_px``
    inside the vertex), nearest 90 degrees first.

    A rectangular garment's own corners are right angles lying on the table; a crumple's outline has few right
    angles, and those it has are mostly raised (measured on 40 crumpled and once-flung towels: 44 of 49 such
    vertices lie within 4 cm of a towel corner, 69 % of vertices with any angle 80-100 degrees)."""
    poly = polygon(mask, eps_px)
    H, W = np.asarray(mask).shape
    if len(poly) < 3:
        return []
    orient = np.sign(cv2.contourArea(poly.astype(np.float32), oriented=True))
    h = np.asarray(height_m, float)
    out = []
    for i in range(len(poly)):
        a, p, b = poly[i - 1], poly[i], poly[(i + 1) % len(poly)]
        if p[0] <= border_px or p[1] <= border_px or p[0] >= W - 1 - border_px or p[1] >= H - 1 - border_px:
            continue  # the view cuts the garment here
        e1, e2 = a - p, b - p
        n1, n2 = float(np.linalg.norm(e1)), float(np.linalg.norm(e2))
        if n1 < 1e-9 or n2 < 1e-9:
            continue
        # convex: the turn a -> p -> b has the sign of the outline's orientation (image axes, v down)
        if np.sign(e1[0] * e2[1] - e1[1] * e2[0]) != -orient:
            continue
        angle = float(np.degrees(np.arccos(np.clip(e1 @ e2 / (n1 * n2), -1.0, 1.0))))
        if abs(angle - 90.0) > angle_tol_deg:
            continue
        bis = e1 / n1 + e2 / n2
        bis = bis / max(float(np.linalg.norm(bis)), 1e-9)
        q = np.round(p + probe_px * bis).astype(int)
        win = h[max(0, q[1] - 1):q[1] + 2, max(0, q[0] - 1):q[0] + 2]
        win = win[np.isfinite(win)]
        if not win.size or float(np.median(win)) > max_height_m:
            continue
        sides = (tuple(map(float, e1 / n1)), tuple(map(float, e2 / n2)))
        out.append(Corner((float(p[0]), float(p[1])), angle, float(np.median(win)), (float(bis[0]), float(bis[1])),
                          sides))
    return sorted(out, key=lambda c: abs(c.angle_deg - 90.0))


def right_angle_pairs(corners: list[Corner], min_dist_px: float = 30.0,
                      edge_deg: float | None = None, short_px: float | None = None,
                      rank_edge_deg: float = PAIR_RANK_EDGE_DEG,
                      short_tol: float = SHORT_EDGE_TOL) -> list[tuple[Corner, Corner]]:
    """Pairs of ``corners`` at least ``min_dist_px`` apart (two grippers need room), the best first.

    With ``short_px`` (the flat garment's short side in pixels) the pairs are ranked by :func:`pair_kind`: the two
    ends of a short edge first, then of a longer edge, then the rest (a diagonal, or an edge bent out of line); the
    straightest corners first within each. Flung from flat, the towel held by a short edge's corners lands spread
    and centred (coverage 0.94-0.96, both flat), by a long edge's at 0.70-0.84 (none flat), by a diagonal at
    0.38-0.54 (``benchmarks/fling.py --start flat --oracle-pair``, docs/evaluation.md, fourteenth session). Without
    it, the straightest pair first.

    With ``edge_deg``, only pairs that look like the two ends of one garment edge: the line from each corner to the
    other runs within ``edge_deg`` of one of that corner's own sides (:func:`edge_aligned`)."""
    pairs = [(a, b) for i, a in enumerate(corners) for b in corners[i + 1:]
             if float(np.hypot(a.uv[0] - b.uv[0], a.uv[1] - b.uv[1])) >= min_dist_px
             and (edge_deg is None or edge_aligned(a, b, edge_deg))]

    def key(ab):
        straight = abs(ab[0].angle_deg - 90.0) + abs(ab[1].angle_deg - 90.0)
        if short_px is None:
            return (0, straight)
        return (PAIR_KINDS.index(pair_kind(*ab, short_px, rank_edge_deg, short_tol)), straight)

    return sorted(pairs, key=key)


def pair_kind(a: Corner, b: Corner, short_px: float, edge_deg: float = PAIR_RANK_EDGE_DEG,
              short_tol: float = SHORT_EDGE_TOL) -> str:
    """What two corners look like: ``"short"`` (the ends of one edge no longer than ``short_tol`` x the flat short
    side ``short_px``), ``"long"`` (one edge, longer) or ``"other"`` (not one straight edge: a diagonal, or an edge
    bent out of line by ``edge_deg`` or more at either end)."""
    if not edge_aligned(a, b, edge_deg):
        return "other"
    chord = float(np.hypot(a.uv[0] - b.uv[0], a.uv[1] - b.uv[1]))
    return "short" if chord <= short_tol * short_px else "long"


def edge_aligned(a: Corner, b: Corner, tol_deg: float) -> bool:
    """Whether the chord a -> b leaves ``a`` within ``tol_deg`` of one of a's sides, and b -> a leaves ``b`` within
    ``tol_deg`` of one of b's: both ends of one straight edge. (A rectangle's diagonal makes atan(short / long) with
    the sides at each end: 31 deg for the 0.50 x 0.30 m towel, 45 deg for a square.)"""
    c = np.cos(np.radians(tol_deg))
    for p, q in ((a, b), (b, a)):
        chord = np.subtract(q.uv, p.uv)
        n = float(np.linalg.norm(chord))
        if n < 1e-9 or max(float(np.dot(chord, s)) for s in p.sides) < c * n:
            return False
    return True


LOCAL_PX = 6  # edge_partner: the outline's way here is the chord from this many contour points back ...
CORNER_TURN_DEG = 45.0  # ... and turning more than this from the edge's way is a corner


class EdgeEnd(NamedTuple):
    uv: np.ndarray  # (u, v), net pixels
    whole: bool  # the outline turned there after about a whole edge: the edge's far corner


def edge_partner(mask: np.ndarray, corner: Corner, length_px: float, max_turn_deg: float = 20.0,
                 whole_tol: float = 0.15) -> EdgeEnd | None:
    """The point (u, v) a garment edge leads to from ``corner``: walking the mask outline away from the corner, each
    way, until ``length_px`` of outline, until the outline turns more than ``max_turn_deg`` from the way it left the
    corner, or until it turns a corner (its local way ``CORNER_TURN_DEG`` off). A walk that turned a corner after at least (1 - ``whole_tol``) x ``length_px`` ran along a whole edge that
    long and ends at its far corner: that one (``whole``); else the longer walk's end (an edge running into the
    crumple). A fling by a corner and this point holds one edge of the garment. With ``length_px`` the flat short
    side, a short edge is preferred to the first ``length_px`` of a long one, which both walks reach (traced
    episodes, fourteenth session: held there, a towel landed at 0.39-0.75 coverage). None if the walks are shorter
    than a third of ``length_px``."""
    cs, _ = cv2.findContours(np.asarray(mask, np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not cs:
        return None
    C = max(cs, key=cv2.contourArea)[:, 0, :].astype(float)
    i0 = int(np.argmin(np.hypot(*(C - np.asarray(corner.uv)).T)))
    walks = []  # (whole, walked, end)
    for step in (1, -1):
        j, walked, way, at_length = i0, 0.0, None, None
        whole = False
        for _ in range(len(C) - 1):  # on to (1 + whole_tol) x length_px: a turn just past it ends a whole edge
            k = (j + step) % len(C)
            d = float(np.hypot(*(C[k] - C[j])))
            v = C[k] - C[i0]
            if way is None and walked + d > 6.0:
                way = v / max(float(np.hypot(*v)), 1e-9)
            elif way is not None:
                back = C[(k - step * LOCAL_PX) % len(C)]
                local = C[k] - back
                if float(local @ way) < np.cos(np.radians(CORNER_TURN_DEG)) * float(np.hypot(*local)):
                    whole = walked >= (1.0 - whole_tol) * length_px  # a corner: the edge ends here
                    break
                if float(v @ way) < np.cos(np.radians(max_turn_deg)) * float(np.hypot(*v)):
                    break
            walked, j = walked + d, k
            if at_length is None and walked >= length_px:
                at_length = (walked, j)
            if walked >= (1.0 + whole_tol) * length_px:
                break
        if not whole and at_length is not None:
            walked, j = at_length
        walks.append((whole, walked, C[j]))
    whole, walked, end = max(walks, key=lambda w: (w[0], w[1]))
    return EdgeEnd(end, bool(whole)) if walked >= length_px / 3.0 else None


def _on_border(a: np.ndarray, b: np.ndarray, H: int, W: int, border_px: int) -> bool:
    near = [(a[k] <= border_px and b[k] <= border_px) or (a[k] >= lim - 1 - border_px and b[k] >= lim - 1 - border_px)
            for k, lim in ((0, W), (1, H))]
    return any(near)
