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
garment closer instead), then the plain heuristic's. The mask geometry (corners, edges, their ranking) is
``models.corner_geometry``.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from models.action import Action, Primitive
from models.corner_geometry import (corner_pairs, edge_partner, pair_kind, right_angle_corners,
                                    right_angle_pairs, template_sides_px)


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
