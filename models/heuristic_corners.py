"""Corner flings for rectangular garments (the towel), image only: grasp the two ends of a straight mask edge as
long as one of the flat garment's edges.

A fling holds the garment best by two adjacent corners (pybullet_cloth.md §4: the towel flung by the two corners of
a short edge lands at coverage 0.74 +- 0.07, by two random points at 0.34). In a half-smoothed towel such an edge
is usually visible: a folded-over rectangle keeps at least one of its sides, straight and at full length. The mask
outline is simplified to a polygon (``cv2.approxPolyDP``), and every polygon side whose length is within
``length_tol`` of a side of the flat template (same camera, so the same size in pixels) gives a corner pair; the
pairs closest to a template side come first. Right-angle corners lying flat (:func:`right_angle_corners`) come before
those, a short edge's two corners first: held by a long edge or the diagonal the towel lands against the robot and
less spread (:func:`right_angle_pairs`).

:class:`CornerFlingPolicy` is ``models.heuristic.HeuristicSmoothingPolicy`` with those pairs as its first fling
candidates (only the reachable ones; ``info["corner_pairs_unreachable"]`` counts the others, so a caller can move the
garment closer instead), then the plain heuristic's.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import NamedTuple

import cv2
import numpy as np

from models.action import Action, Primitive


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


# A corner's grasp pushes along its bisector, or turned by these (deg) when that does not reach (the skill tries the
# candidates in order): a far corner's bisector often points away from the robot, where the tilted grasp has no IK.
PUSH_TURNS_DEG = ((0.0, 0.0), (25.0, 25.0), (-25.0, -25.0), (25.0, -25.0), (-25.0, 25.0))


def _turned(d, deg: float) -> np.ndarray:
    c, s = np.cos(np.radians(deg)), np.sin(np.radians(deg))
    return np.array([c * d[0] - s * d[1], s * d[0] + c * d[1]])


class CornerFlingPolicy:
    """``HeuristicSmoothingPolicy`` whose flings start with the mask's corner pairs (module docstring)."""

    name = "heuristic_corners"

    def __init__(self, params, template: np.ndarray, length_tol: float = 0.12, corner_fling_below: float = 0.92,
                 right_angles: bool = True, corner_inset_px: float = 0.0, unfolds: bool = False,
                 done_gap_px: float | None = None, max_shape_fixes: int = 2, unfold_kinds: tuple[str, ...] | None = None,
                 pair_edge_deg: float | None = None, short_edges_first: bool = True,
                 done_max_raised: float | None = None):
        from models.heuristic import HeuristicSmoothingPolicy
        from models.heuristic_template import UNFOLD_KINDS, TemplateSmoothingPolicy

        # unfolds: the pick-and-places of a spread towel lay back what the rigidly placed template shows missing (a
        # corner folded over: models.heuristic_template.plan_unfold), before the plain rule's pull of the most
        # folded-in side; flings are the same either way
        self.unfolds = unfolds
        self.unfold_kinds = UNFOLD_KINDS if unfold_kinds is None else unfold_kinds
        self.base = TemplateSmoothingPolicy(params, template, unfold_kinds=self.unfold_kinds) if unfolds \
            else HeuristicSmoothingPolicy(params)
        # done_gap_px: Sufficiently Smoothed also needs the mask's outline within this many px of the rigidly placed
        # template's (models.heuristic_template.outline_gap_px); coverage alone passes a towel whose corner was
        # pulled or folded out of place. Past it, at most max_shape_fixes times an episode: the template's unfolds,
        # else a fling by two right-angle corners, else done.
        self.template, self.done_gap_px, self.max_shape_fixes = np.asarray(template, bool), done_gap_px, max_shape_fixes
        self.shape_fixes = 0
        # done_max_raised: Sufficiently Smoothed also needs at most this fraction of the mask standing more than
        # perception.segmentation.RAISED_ABOVE_M above the garment's median height (depth): a spread towel whose fold
        # or ridge stands up is fixed as a shape error is (the same max_shape_fixes, the same candidates)
        self.done_max_raised = done_max_raised
        self.right_angles = right_angles
        # right-angle corners paired only along an edge (right_angle_pairs' edge_deg; None: any two, the default:
        # on the second fling of 19 crumpled towels, benchmarks/fling.py --flings 2, 20 deg left the median landing
        # at 0.566 and dropped one diagonal pair of two, passing another whose edges were bent)
        self.pair_edge_deg = pair_edge_deg
        # the corner pairs of a short edge first, then a long edge's, then the rest (right_angle_pairs' ranking; the
        # template-length sides likewise, short sides first): held by a short edge a towel lands spread and centred
        self.short_edges_first = short_edges_first
        # A corner is grasped at its vertex, not params.inset_px inside: the cloth a gripper holds lies around the
        # grasp point, and a corner tip left beyond it folds over on the fling's final drag (benchmarks/fling.py,
        # seeds whose grasps met two corners: worst corner 4.5-6.8 cm at 0 px vs 7.9-14.4 cm at 4 px).
        self.corner_inset_px = corner_inset_px
        self.params, self.length_tol, self.corner_fling_below = params, length_tol, corner_fling_below
        self.sides_px = template_sides_px(template)

    def propose(self, obs, reach=None, *, primitive=None):
        from models.policy import Proposal
        from perception.segmentation import segment_observation

        prop = self.base.propose(obs, reach, primitive=primitive)
        cov = float(prop.info.get("coverage", 0.0))
        seg = segment_observation(obs)
        if prop.primitive == Primitive.DONE and primitive is None and not seg.empty:
            fix = self._shape_fix(obs, seg, reach, prop) if self.done_gap_px is not None else None
            if fix is None and self.done_max_raised is not None:
                fix = self._raised_fix(obs, seg, reach, prop)
            if fix is not None:
                return fix
        if seg.empty or prop.primitive == Primitive.DONE or primitive not in (None, Primitive.FLING):
            return prop
        corners, unreachable, n_right = self.corner_flings(seg, reach, 1.0 - cov, obs)
        if prop.primitive != Primitive.FLING:  # the plain rule says pick-and-place: a corner fling first if spread
            if primitive is not None or cov >= self.corner_fling_below or not corners:
                return prop
            prop = self.base.propose(obs, reach, primitive=Primitive.FLING)
        allc = [replace(a, rank=i) for i, a in enumerate(corners + list(prop))]
        info = {**prop.info, "corner_pairs": len(corners), "right_angle_pairs": n_right,
                "corner_pairs_unreachable": unreachable}
        return Proposal(Primitive.FLING, None, iter(allc), len(allc), info)

    def _shape_fix(self, obs, seg, reach, done):
        """When the spread garment's outline is off the template's by more than ``done_gap_px``: a proposal that fixes
        it (the template's unfolds, else right-angle corner flings), or None to accept Sufficiently Smoothed."""
        from models.heuristic_template import fit_template, outline_gap_px

        gap = outline_gap_px(seg.mask, fit_template(seg.mask, self.template))
        done.info["outline_gap_px"] = gap
        if gap <= self.done_gap_px or self.shape_fixes >= self.max_shape_fixes:
            return None
        return self._fix(obs, seg, reach, done, "shape_fix")

    def _raised_fix(self, obs, seg, reach, done):
        """When more than ``done_max_raised`` of the spread garment's mask stands up (depth): a proposal that fixes it
        (as ``_shape_fix``), or None to accept Sufficiently Smoothed."""
        from perception.segmentation import raised_fraction

        raised = raised_fraction(seg.mask, obs)
        done.info["raised_fraction"] = raised
        if raised <= self.done_max_raised or self.shape_fixes >= self.max_shape_fixes:
            return None
        return self._fix(obs, seg, reach, done, "raised_fix")

    def _fix(self, obs, seg, reach, done, kind: str):
        """The template's unfolds, else flings by two right-angle corners (at most ``max_shape_fixes`` an episode,
        counted together), or None when there is none."""
        from models.heuristic_template import TemplateSmoothingPolicy
        from models.policy import Proposal

        unfolder = self.base if self.unfolds else TemplateSmoothingPolicy(self.params, self.template,
                                                                          unfold_kinds=self.unfold_kinds)
        unfold = unfolder.propose(obs, reach, primitive=Primitive.PICK_AND_PLACE)
        n = int(unfold.info.get("unfolds", 0))
        cands = list(unfold)[:n]
        if not cands:
            flings, _, n_right = self.corner_flings(seg, reach, 1.0 - float(done.info.get("coverage", 0.0)), obs)
            cands = flings[:n_right]
        if not cands:
            return None
        self.shape_fixes += 1
        info = {**done.info, kind: self.shape_fixes}
        return Proposal(cands[0].primitive, None, iter([replace(a, rank=i) for i, a in enumerate(cands)]),
                        len(cands), info)

    def corner_flings(self, seg, reach=None, score: float = 1.0, obs=None) -> tuple[list[Action], int, int]:
        """The corner flings of the segmented garment whose grasps are reachable, and how many were left out as
        unreachable: first the pairs of right-angle corners lying flat (:func:`right_angle_corners`, when ``obs``
        gives the depth), each grasped at its vertex pushed along its bisector; then the ends of straight sides as
        long as a template side (:func:`corner_pairs`), pushed towards the centroid; then, when no two right-angle
        corners make an edge, one corner and the far end of its edge (:func:`edge_partner`). With
        ``short_edges_first``, right-angle pairs that are no one edge (a diagonal) come last, after all those. The
        third number: how many of the reachable flings, from the first on, are right-angle pairs."""
        from models.heuristic import _arms, _pose, _reachable
        from models.policy import full_masks

        H, W = seg.mask.shape
        reach = full_masks(1, H, W) if reach is None else np.asarray(reach)
        c = np.asarray(seg.centroid, float)
        edges, others, sides, partners = [], [], [], []  # (a, push a, b, push b, inset at b, source)
        found = []
        if obs is not None and self.right_angles:
            from perception.segmentation import height_above_mattress

            height = height_above_mattress(obs.depth_m, obs.intrinsics, obs.T_world_camera)
            found = right_angle_corners(seg.mask, height)
            short_px = self.sides_px[0] if self.short_edges_first else None
            for a, b in right_angle_pairs(found, edge_deg=self.pair_edge_deg, short_px=short_px):
                kind = pair_kind(a, b, short_px if short_px is not None else self.sides_px[0])
                last = short_px is not None and kind == "other"
                for ta, tb in PUSH_TURNS_DEG:  # the push need not be the bisector: any way into the corner holds it
                    (others if last else edges).append((np.asarray(a.uv), _turned(a.inward, ta), np.asarray(b.uv),
                                                        _turned(b.inward, tb), self.corner_inset_px, f"corners:{kind}"))
        pairs = corner_pairs(seg.mask, self.sides_px, self.length_tol)
        if self.short_edges_first:  # stable: the best match first among each side's
            pairs.sort(key=lambda p: int(abs(p.length_px / self.sides_px[0] - 1.0) > self.length_tol))
        for pair in pairs:
            a, b = np.asarray(pair.a), np.asarray(pair.b)
            sides.append((a, c - a, b, c - b, self.corner_inset_px, "template_side"))
        if not edges:  # no two corners make an edge: fling a corner by the edge it starts
            for corner in found[:2]:
                e = edge_partner(seg.mask, corner, self.sides_px[0])
                if e is not None:  # a whole edge's far end is a corner, grasped at the vertex; else inside
                    partners.append((np.asarray(corner.uv), np.asarray(corner.inward), e.uv, c - e.uv,
                                     self.corner_inset_px if e.whole else self.params.inset_px,
                                     "corner_and_edge:whole" if e.whole else "corner_and_edge"))
        corners, unreachable, right, leading = [], 0, 0, True
        for group, is_right in ((edges, True), (sides, False), (partners, False), (others, True)):
            for a, da, b, db, inset_b, source in group:
                p1, p2 = _pose(a, da, self.corner_inset_px), _pose(b, db, inset_b)
                act = Action(Primitive.FLING, p1, p2, score, _arms(p1, p2), source=source)
                if all(_reachable(reach, p, arm) for p, arm in zip((p1, p2), act.arms)):
                    corners.append(act)
                    leading = leading and is_right
                    right += leading
                else:
                    unreachable += 1
        return corners, unreachable, right
