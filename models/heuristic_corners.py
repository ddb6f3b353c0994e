"""Corner flings for rectangular garments (the towel), image only: grasp the two ends of a straight mask edge as
long as one of the flat garment's edges.

A fling holds the garment best by two adjacent corners (pybullet_cloth.md §4: the towel flung by the two corners of
a short edge lands at coverage 0.74 +- 0.07, by two random points at 0.34). In a half-smoothed towel such an edge
is usually visible: a folded-over rectangle keeps at least one of its sides, straight and at full length. The mask
outline is simplified to a polygon (``cv2.approxPolyDP``), and every polygon side whose length is within
``length_tol`` of a side of the flat template (same camera, so the same size in pixels) gives a corner pair; the
pairs closest to a template side come first.

:class:`CornerFlingPolicy` is ``models.heuristic.HeuristicSmoothingPolicy`` with those pairs as its first fling
candidates (only the reachable ones; ``info["corner_pairs_unreachable"]`` counts the others, so a caller can move the
garment closer instead), then the plain heuristic's.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import cv2
import numpy as np

from models.action import Action, Primitive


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


def _on_border(a: np.ndarray, b: np.ndarray, H: int, W: int, border_px: int) -> bool:
    near = [(a[k] <= border_px and b[k] <= border_px) or (a[k] >= lim - 1 - border_px and b[k] >= lim - 1 - border_px)
            for k, lim in ((0, W), (1, H))]
    return any(near)


class CornerFlingPolicy:
    """``HeuristicSmoothingPolicy`` whose flings start with the mask's corner pairs (module docstring)."""

    name = "heuristic_corners"

    def __init__(self, params, template: np.ndarray, length_tol: float = 0.12, corner_fling_below: float = 0.8):
        from models.heuristic import HeuristicSmoothingPolicy

        self.base = HeuristicSmoothingPolicy(params)
        self.params, self.length_tol, self.corner_fling_below = params, length_tol, corner_fling_below
        self.sides_px = template_sides_px(template)

    def propose(self, obs, reach=None, *, primitive=None):
        from models.policy import Proposal
        from perception.segmentation import segment_observation

        prop = self.base.propose(obs, reach, primitive=primitive)
        cov = float(prop.info.get("coverage", 0.0))
        seg = segment_observation(obs)
        if seg.empty or prop.primitive == Primitive.DONE or primitive not in (None, Primitive.FLING):
            return prop
        corners, unreachable = self.corner_flings(seg, reach, 1.0 - cov)
        if prop.primitive != Primitive.FLING:  # the plain rule says pick-and-place: a corner fling first if spread
            if primitive is not None or cov >= self.corner_fling_below or not corners:
                return prop
            prop = self.base.propose(obs, reach, primitive=Primitive.FLING)
        allc = [replace(a, rank=i) for i, a in enumerate(corners + list(prop))]
        info = {**prop.info, "corner_pairs": len(corners), "corner_pairs_unreachable": unreachable}
        return Proposal(Primitive.FLING, None, iter(allc), len(allc), info)

    def corner_flings(self, seg, reach=None, score: float = 1.0) -> tuple[list[Action], int]:
        """The corner-pair flings of the segmented garment whose grasps are reachable, best match first, and how
        many pairs were left out as unreachable."""
        from models.heuristic import _arms, _pose, _reachable
        from models.policy import full_masks

        H, W = seg.mask.shape
        reach = full_masks(1, H, W) if reach is None else np.asarray(reach)
        c = np.asarray(seg.centroid, float)
        corners, unreachable = [], 0
        for pair in corner_pairs(seg.mask, self.sides_px, self.length_tol):
            a, b = np.asarray(pair.a), np.asarray(pair.b)
            p1, p2 = _pose(a, c - a, self.params.inset_px), _pose(b, c - b, self.params.inset_px)
            act = Action(Primitive.FLING, p1, p2, score, _arms(p1, p2))
            if all(_reachable(reach, p, arm) for p, arm in zip((p1, p2), act.arms)):
                corners.append(act)
            else:
                unreachable += 1
        return corners, unreachable
