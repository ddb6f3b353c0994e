"""The image-only heuristic's fling-to-fold (code facts 4.2): where to hold a t-shirt, read off its flat template,
and the candidates on the current mask (``TemplateSmoothingPolicy.propose_fling_to_fold`` delegates here)."""

from __future__ import annotations

import math

import cv2
import numpy as np

from models.heuristic_template import _nearest, fit_template, fling_points

# The fling-to-fold's sleeve grasps, in the order tried: (share of the way from the cuff's middle to the shoulder, on
# the outline). Measured on 23 saved shirts (12 flat, 11 hand-overs; docs/evaluation.md, twenty-third session): held
# at the cuff (the reference's sleeve point) the side's first fold leaves the worst keypoint 14.3 cm off at the
# median (16 of 21 planned); held halfway to the shoulder on the sleeve's top edge, 6.1 cm (4 of 11 planned).
F2F_SLEEVE_GRASPS: dict[str, tuple[float, bool]] = {"sleevetop": (0.5, True), "cuff": (0.0, False)}


def fling_to_fold_points(template: np.ndarray, toward_shoulder: float = 0.5, on_edge: bool = False
                         ) -> tuple[np.ndarray, np.ndarray]:
    """The fling-to-fold grasps of a t-shirt's flat template (bool, collar up): for the image-left side and the
    image-right side, (2, 2) = (the sleeve grasp, the bottom corner on that side), template pixels.

    The cuff is the stretch of outline furthest out along the sleeve (its axis drops 30 degrees below horizontal in
    ``world.garments``); the corner the pixel furthest out and down among those below the centroid; the shoulder
    the template's top pixel above the corner (a t-shirt's side seam is upright). The sleeve grasp lies
    ``toward_shoulder`` of the way from the cuff's middle to the shoulder (0: the cuff, as the reference's sleeve
    point; ``on_edge``: moved to the nearest outline pixel). Why not the cuff: the fling-to-fold lays the held
    edge down and folds the side over along a crease parallel to it, and from the cuff to the corner that edge
    leans about 23 degrees off the side seam, so the shoulder is left unfolded (docs/evaluation.md, twenty-third
    session)."""
    v, u = np.nonzero(template)
    cu, cv = u.mean(), v.mean()
    pts = np.stack([u, v], axis=1).astype(float)
    edge = None
    if on_edge:
        contours, _ = cv2.findContours(np.asarray(template, np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        edge = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(float)
    out = []
    for sgn in (-1.0, 1.0):
        side = (u - cu) * sgn > 0
        along = sgn * (u - cu) * math.cos(math.radians(30.0)) + (v - cv) * math.sin(math.radians(30.0))
        upper = side & (v < cv)
        cuff = pts[upper & (along >= along[upper].max() - 1.5)].mean(axis=0)
        lower = side & (v > cv)
        corner = pts[np.flatnonzero(lower)[np.argmax(sgn * (u[lower] - cu) + (v[lower] - cv))]]
        column = side & (np.abs(u - corner[0]) <= 2)
        shoulder = pts[np.flatnonzero(column)[np.argmin(v[column])]]
        grasp = cuff + toward_shoulder * (shoulder - cuff)
        if edge is not None:
            grasp = _nearest(edge, grasp)
        out.append(np.array([grasp, corner]))
    return out[0], out[1]


def sleeve_grasp_pairs(template: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """(label, (sleeve, corner)) for every sleeve grasp of ``F2F_SLEEVE_GRASPS`` and side, in the order tried: the
    better first fold first, the reference's cuff when that is out of reach."""
    return [(f"{kind}_{side}", pair) for kind, (f, edge) in F2F_SLEEVE_GRASPS.items()
            for side, pair in zip(("image-left", "image-right"), fling_to_fold_points(template, f, edge))]


def propose_fling_to_fold(policy, obs, reach=None):
    """Fling-to-fold candidates of ``policy`` (a ``TemplateSmoothingPolicy``: its template, ``f2f_pairs``,
    ``min_f2f_iou``, ``min_fling_spread``) where the template placed on the mask shows them: the fit's IoU at least
    ``min_f2f_iou`` and, per grasp, the two mask points nearest the placed sleeve and corner at least
    ``min_fling_spread`` of their template distance apart (the shirt is not bunched between them), both reachable;
    in ``F2F_SLEEVE_GRASPS`` order, then the side whose spread is nearest its template's first.
    None when neither side qualifies, or when the shirt is Sufficiently Smoothed by the usual rule (the caller
    goes on with its usual proposal): a fling-to-fold there would fling a smoothed shirt up again, and when it
    is out of reach the tree's fallback, a fling, throws it back to a pile (t-shirt seed 0: proposed at coverage
    0.72, refused by IK, flung to 0.36, the horizon spent; twenty-third session)."""
    from dataclasses import replace

    from models.action import Action, Primitive
    from models.heuristic import _arms, _pose, _reachable
    from models.policy import Proposal, full_masks
    from perception.segmentation import coverage, segment_observation

    seg = segment_observation(obs)
    if seg.empty or policy.base.propose(obs, reach).primitive == Primitive.DONE:
        return None  # a smoothed shirt is folded as it lies (see the docstring)
    fit = policy.last_fit = fit_template(seg.mask, policy.template)
    if fit.iou < policy.min_f2f_iou:
        return None
    H, W = seg.mask.shape
    reach = full_masks(1, H, W) if reach is None else np.asarray(reach)
    cov = coverage(seg, policy.params.flat_area_px)
    c = np.asarray(seg.centroid, float)
    cands = []
    for label, pair in policy.f2f_pairs:
        sleeve, corner = fling_points(seg.mask, fit, pair)
        ratio = float(np.hypot(*(sleeve - corner)) / max(np.hypot(*(pair[0] - pair[1])), 1e-9))
        if ratio < policy.min_fling_spread:
            continue
        p1, p2 = _pose(sleeve, c - sleeve, policy.params.inset_px), _pose(corner, c - corner, policy.params.inset_px)
        act = Action(Primitive.FLING_TO_FOLD, p1, p2, 1.0 - cov, _arms(p1, p2), source=f"template_f2f_{label}")
        if all(_reachable(reach, p, m) for p, m in zip((p1, p2), act.arms)):
            cands.append((label.split("_")[0], abs(ratio - 1.0), len(cands), act))
    if not cands:
        return None
    order = {k: i for i, k in enumerate(F2F_SLEEVE_GRASPS)}
    cands.sort(key=lambda c: (order[c[0]], c[1], c[2]))  # grasp kind in order, then the less bunched side
    allc = [replace(a, rank=i) for i, (_, _, _, a) in enumerate(cands)]
    return Proposal(Primitive.FLING_TO_FOLD, None, iter(allc), len(allc),
                    {"template_iou": fit.iou, "template_f2f": len(allc)})
