"""Template-guided smoothing geometry for the image-only heuristic (no ground truth).

The garment's flat template (its instruction, ``perception.instructions``) is registered RIGIDLY onto the current
mask: rotation + translation at the template's own scale (the camera is fixed, so a flat garment has the template's
size; a free scale, as in ``perception.registration``, would shrink the template onto a folded garment and hide
what is missing). For a fixed template area the IoU is monotone in the intersection, so the search maximises the
intersection: for each of ``n_rotations`` rotations one correlation of the mask with the rotated template gives
every translation at once (half resolution), then a full-resolution polish around the best.

What the mask does not cover of the registered template (``missing``, in view only) is where a part is folded
under or over; the mask outside the template (``excess``) is a part lying where the flat garment has none.
:func:`plan_unfold` turns the largest missing part into a pick-and-place: the pick is the mirror image of the
missing part's far end across its crease (the boundary it shares with the mask; a flap folded over lies there) and
the place is that far end, so the flap is laid back where the template says it belongs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

TAU = 2.0 * math.pi


@dataclass(frozen=True)
class RigidFit:
    """The template placed on the mask: ``A`` (2, 3) maps template (net) pixels to the current view."""

    A: np.ndarray
    angle_rad: float
    shift_px: tuple[float, float]
    warped: np.ndarray  # bool (H, W): the template in the current view
    iou: float


@dataclass(frozen=True)
class Unfold:
    """One template-guided pick-and-place, net pixels. ``push`` is the pick's push-in direction (unit (du, dv))."""

    pick: tuple[float, float]
    place: tuple[float, float]
    push: tuple[float, float]
    missing_px: int  # area of the missing part it fixes
    kind: str  # "mirror" (pick the flap's mirrored end) or "edge" (pick the mask edge nearest the far end)


def _affine(c_t: np.ndarray, angle: float, target: np.ndarray, scale: float = 1.0) -> np.ndarray:
    """(2, 3): rotate the template about ``c_t`` by ``angle`` (clockwise on screen) and put c_t on ``target``."""
    c, s = math.cos(angle) * scale, math.sin(angle) * scale
    R = np.array([[c, -s], [s, c]])
    return np.hstack([R, (target - R @ c_t)[:, None]])


def _warp(template: np.ndarray, A: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    return cv2.warpAffine(template.astype(np.uint8), A, (shape[1], shape[0]), flags=cv2.INTER_NEAREST) > 0


def fit_template(mask: np.ndarray, template: np.ndarray, n_rotations: int = 36, search_px: int = 60,
                 scale: float = 1.0) -> RigidFit:
    """Rigid (rotation + translation) placement of ``template`` (bool, net view, flat pose) maximising its overlap
    with ``mask`` (bool, same view). Deterministic."""
    mask = np.asarray(mask, bool)
    H, W = mask.shape
    ys, xs = np.nonzero(template)
    c_t = np.array([xs.mean(), ys.mean()])
    my, mx = np.nonzero(mask)
    c_m = np.array([mx.mean(), my.mean()]) if len(mx) else np.array([W / 2.0, H / 2.0])
    f = 0.5  # coarse search at half resolution
    small = cv2.resize(mask.astype(np.float32), (int(W * f), int(H * f)), interpolation=cv2.INTER_AREA)
    r = int(search_px * f)
    padded = cv2.copyMakeBorder(small, r, r, r, r, cv2.BORDER_CONSTANT, value=0.0)
    t_small = cv2.resize(template.astype(np.float32), (int(W * f), int(H * f)), interpolation=cv2.INTER_AREA)
    best = (-1.0, 0.0, np.zeros(2))
    for k in range(n_rotations):
        ang = TAU * k / n_rotations
        A = _affine(c_t * f, ang, c_m * f, scale)
        # the rotated template on a canvas the size of the small view, centred on the mask centroid
        tw = cv2.warpAffine(t_small, A, (int(W * f), int(H * f)), flags=cv2.INTER_LINEAR)
        if tw.sum() <= 0:
            continue
        score = cv2.matchTemplate(padded, tw, cv2.TM_CCORR)  # (2r+1, 2r+1): overlap for each shift
        _, val, _, loc = cv2.minMaxLoc(score)
        if val > best[0]:
            best = (val, ang, (np.array(loc, float) - r) / f)
    _, ang, shift = best
    # polish at full resolution: +- half a rotation step, +- 2 px
    best_fit, best_i = None, -1
    step = TAU / n_rotations
    for da in (-step / 2, -step / 4, 0.0, step / 4, step / 2):
        for dx in (-2, 0, 2):
            for dy in (-2, 0, 2):
                A = _affine(c_t, ang + da, c_m + shift + (dx, dy), scale)
                w = _warp(template, A, mask.shape)
                i = int(np.count_nonzero(w & mask))
                if i > best_i:
                    best_i, best_fit = i, (A, ang + da, shift + (dx, dy), w)
    A, ang, shift, w = best_fit
    union = np.count_nonzero(w | mask)
    return RigidFit(A, float(ang % TAU), (float(shift[0]), float(shift[1])), w, best_i / max(union, 1))


def missing_parts(mask: np.ndarray, fit: RigidFit, min_px: int = 120, open_px: int = 5) -> list[np.ndarray]:
    """Components (bool images) of the registered template the mask does not cover, largest first; slivers along
    the outline (registration noise) are opened away."""
    miss = (fit.warped & ~np.asarray(mask, bool)).astype(np.uint8)
    if open_px > 1:
        miss = cv2.morphologyEx(miss, cv2.MORPH_OPEN, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (open_px,) * 2))
    n, lab, stats, _ = cv2.connectedComponentsWithStats(miss, connectivity=4)
    parts = [(stats[i, cv2.CC_STAT_AREA], i) for i in range(1, n) if stats[i, cv2.CC_STAT_AREA] >= min_px]
    return [lab == i for _, i in sorted(parts, reverse=True)]


def outline_gap_px(mask: np.ndarray, fit: RigidFit) -> float:
    """How far the mask's outline and the placed template's outline lie apart at their worst (symmetric Hausdorff
    distance between the two outer contours, px): a corner folded under or pulled out of place moves a stretch of
    outline by its displacement, where the IoU barely notices it."""
    from scipy.spatial.distance import directed_hausdorff

    def outline(m):
        contours, _ = cv2.findContours(np.asarray(m, np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        return np.concatenate([c.reshape(-1, 2) for c in contours]).astype(float) if contours else np.empty((0, 2))

    a, b = outline(mask), outline(fit.warped)
    if not len(a) or not len(b):
        return float("inf")
    return float(max(directed_hausdorff(a, b)[0], directed_hausdorff(b, a)[0]))


def _nearest(points: np.ndarray, q: np.ndarray) -> np.ndarray:
    return points[int(np.argmin(np.sum((points - q) ** 2, axis=1)))]


def plan_unfold(mask: np.ndarray, part: np.ndarray, inset_px: float = 3.0, kind: str = "mirror",
                height_m: np.ndarray | None = None, layer_m: float = 0.007, near_px: float = 25.0) -> Unfold | None:
    """The pick-and-place that lays the flap of ``part`` (a missing component) back: place = the part's pixel
    farthest from the mask (its far end); pick = that end mirrored across the crease (the part's boundary with the
    mask, a fitted line), snapped into the mask, or with ``kind="edge"`` the mask pixel nearest the far end, or with
    ``kind="raised"`` the highest garment pixel within ``near_px`` of the part that lies more than ``layer_m`` above
    the mattress (``height_m``, m per pixel: a flap folded over lies on top of the garment, one layer up, and it
    curls up rather than lying flat, so its tip is seldom where the mirror puts it). None if the part does not touch
    the mask (nothing to mirror across), or, for "raised", when no pixel near it is raised (or no heights given)."""
    mask = np.asarray(mask, bool)
    H, W = mask.shape
    dist = cv2.distanceTransform((~mask).astype(np.uint8), cv2.DIST_L2, 5)
    pv, pu = np.nonzero(part)
    if len(pu) == 0:
        return None
    i = int(np.argmax(dist[pv, pu]))
    far = np.array([pu[i], pv[i]], float)
    ring = cv2.dilate(part.astype(np.uint8), np.ones((3, 3), np.uint8)).astype(bool) & mask
    rv, ru = np.nonzero(ring)
    if len(ru) < 3:
        return None
    mv, mu = np.nonzero(mask)
    mpts = np.stack([mu, mv], axis=1).astype(float)
    if kind == "edge":
        pick = _nearest(np.stack([ru, rv], axis=1).astype(float), far)
    elif kind == "raised":
        if height_m is None:
            return None
        h = np.nan_to_num(np.asarray(height_m, float), nan=0.0)
        zone = cv2.dilate(part.astype(np.uint8), cv2.getStructuringElement(
            cv2.MORPH_ELLIPSE, (2 * int(near_px) + 1,) * 2)).astype(bool) & mask & (h > layer_m)
        zv, zu = np.nonzero(zone)
        if len(zu) == 0:
            return None
        top = int(np.argmax(h[zv, zu]))
        pick = np.array([zu[top], zv[top]], float)
    else:
        crease = np.stack([ru, rv], axis=1).astype(float)
        c0 = crease.mean(axis=0)
        _, vecs = np.linalg.eigh(np.cov((crease - c0).T))
        d = vecs[:, 1]  # the crease direction
        n = np.array([-d[1], d[0]])
        mirrored = far - 2.0 * ((far - c0) @ n) * n
        pick = _nearest(mpts, mirrored)
    push = far - pick if kind != "edge" else pick - far  # mirror: under the flap's end toward the crease
    norm = float(np.linalg.norm(push))
    if norm < 1.0:
        return None
    push /= norm
    place = far - inset_px * push if kind != "edge" else far + inset_px * push  # just inside the template
    pick_in = pick + inset_px * push
    if not mask[int(np.clip(round(pick_in[1]), 0, H - 1)), int(np.clip(round(pick_in[0]), 0, W - 1))]:
        pick_in = pick
    return Unfold((float(pick_in[0]), float(pick_in[1])), (float(place[0]), float(place[1])),
                  (float(push[0]), float(push[1])), int(part.sum()), kind)


# The unfold pick-and-places' picks, tried in this order for each missing part (plan_unfold's kinds). "raised" first:
# on towels laid flat with a corner folded over (10 cm along the diagonal, 3 poses x 4 corners, sim), the unfold laid
# the corner back flat (every keypoint within 5 cm) 5 of 12 times picking the raised flap first, 3 picking the edge
# first, 0 picking the mirrored far end first; with the corner folded 14 cm none was laid flat, but the mirror pick
# pulled the whole towel over (coverage 0.91 -> 0.56-0.74), the raised pick much less (0.84-0.92).
UNFOLD_KINDS = ("raised", "edge", "mirror")


def check_unfold_kinds(kinds) -> tuple[str, ...]:
    """``kinds`` as a tuple of plan_unfold kinds (each at most once), or a ValueError naming the valid ones."""
    valid = ("raised", "edge", "mirror")
    if isinstance(kinds, str) or not isinstance(kinds, (list, tuple)) or not kinds \
            or any(k not in valid for k in kinds) or len(set(kinds)) != len(kinds):
        raise ValueError(f"unfold_kinds must be a non-empty list of distinct kinds from {', '.join(valid)}, "
                         f"got {kinds!r}")
    return tuple(kinds)


def top_points(template: np.ndarray) -> np.ndarray:
    """(2, 2) the template's highest pixel (smallest v) left and right of its centroid: a t-shirt's shoulders (its
    sleeves' upper edges at the collar), the grasp pair a shirt flings flattest from."""
    v, u = np.nonzero(template)
    cu = u.mean()
    out = []
    for side in (u < cu, u >= cu):
        i = np.flatnonzero(side)[np.argmin(v[side] + 0.05 * np.abs(u[side] - cu))]
        out.append((u[i], v[i]))
    return np.array(out, float)


def fling_points(mask: np.ndarray, fit: RigidFit, points: np.ndarray) -> np.ndarray:
    """(2, 2) the mask pixels nearest the template's grasp ``points`` placed by ``fit``."""
    mv, mu = np.nonzero(mask)
    mpts = np.stack([mu, mv], axis=1).astype(float)
    placed = points @ fit.A[:, :2].T + fit.A[:, 2]
    return np.array([_nearest(mpts, q) for q in placed])


class TemplateSmoothingPolicy:
    """``models.heuristic.HeuristicSmoothingPolicy`` with template-guided pick-and-places: between ``fling_below``
    and ``done_coverage`` the candidates are, best first, the unfolds of the registered template's missing parts
    (largest first; for each, its picks in ``unfold_kinds`` order, UNFOLD_KINDS by default), then the plain heuristic's
    pulls. Image (grey and depth) + template only."""

    name = "heuristic_template"

    def __init__(self, params, template: np.ndarray, min_missing_px: int = 120, fling_template: bool = False,
                 min_fling_iou: float = 0.4, min_fling_spread: float = 0.9,
                 unfold_kinds: tuple[str, ...] = UNFOLD_KINDS, min_f2f_iou: float = 0.6):
        from models.heuristic import HeuristicSmoothingPolicy

        self.unfold_kinds = check_unfold_kinds(unfold_kinds)
        self.base = HeuristicSmoothingPolicy(params)
        self.params, self.template, self.min_missing_px = params, np.asarray(template, bool), min_missing_px
        self.fling_template, self.min_fling_iou, self.min_fling_spread = fling_template, min_fling_iou, min_fling_spread
        self._top = top_points(self.template)
        from models.heuristic_f2f import sleeve_grasp_pairs

        self.f2f_pairs = sleeve_grasp_pairs(self.template)  # (label, (sleeve, corner)) per sleeve grasp and side
        self.min_f2f_iou = min_f2f_iou  # fling-to-fold only on a shirt the template fits this well (rigid IoU)
        self.last_fit: RigidFit | None = None

    def propose(self, obs, reach=None, *, primitive=None):
        from dataclasses import replace

        from models.action import Action, PixelPose, Primitive
        from models.heuristic import _arms, _reachable
        from models.policy import Proposal, full_masks
        from perception.camera import angle_to_rotation_index
        from perception.segmentation import coverage, segment_observation

        prop = self.base.propose(obs, reach, primitive=primitive)
        seg = segment_observation(obs)
        if seg.empty or prop.primitive == Primitive.DONE:
            return prop
        cov = coverage(seg, self.params.flat_area_px)
        fling = primitive == Primitive.FLING or (primitive is None and cov < self.params.fling_below)
        if primitive not in (None, Primitive.PICK_AND_PLACE, Primitive.FLING) or (fling and not self.fling_template):
            return prop
        fit = self.last_fit = fit_template(seg.mask, self.template)
        H, W = seg.mask.shape
        reach = full_masks(1, H, W) if reach is None else np.asarray(reach)
        if fling:
            return self._fling(seg, fit, cov, reach, prop)
        cands = []
        height = None
        if "raised" in self.unfold_kinds:
            from perception.segmentation import height_above_mattress
            height = height_above_mattress(obs.depth_m, obs.intrinsics, obs.T_world_camera)
        for part in missing_parts(seg.mask, fit, self.min_missing_px)[:3]:
            for kind in self.unfold_kinds:
                u = plan_unfold(seg.mask, part, kind=kind, height_m=height)
                if u is None:
                    continue
                h = int(angle_to_rotation_index(math.atan2(u.push[0], -u.push[1])))
                pick = PixelPose(int(round(u.pick[0])), int(round(u.pick[1])), h)
                place = PixelPose(int(round(u.place[0])), int(round(u.place[1])), h)
                cands.append(Action(Primitive.PICK_AND_PLACE, pick, place,
                                    1.0 - cov, _arms(pick, pick)))
        # one arm picks and places: the arm of the pick's side must reach both
        cands = [a for a in cands if all(_reachable(reach, p, a.arms[0]) for p in (a.pose1, a.pose2))]
        rest = list(prop)
        allc = [replace(a, rank=i) for i, a in enumerate(cands + rest)]
        info = {**prop.info, "template_iou": fit.iou, "unfolds": len(cands)}
        return Proposal(Primitive.PICK_AND_PLACE, None, iter(allc), len(allc), info)

    def propose_fling_to_fold(self, obs, reach=None):
        """Fling-to-fold candidates where the placed template shows a sleeve and its side's bottom corner, or None
        (``models.heuristic_f2f.propose_fling_to_fold``)."""
        from models.heuristic_f2f import propose_fling_to_fold

        return propose_fling_to_fold(self, obs, reach)

    def _fling(self, seg, fit, cov, reach, prop):
        """The template's top points (shoulders) first when the fit is good enough, then the plain flings."""
        from dataclasses import replace

        from models.action import Action, Primitive
        from models.heuristic import _arms, _pose, _reachable
        from models.policy import Proposal

        cands = []
        if fit.iou >= self.min_fling_iou:
            c = np.asarray(seg.centroid, float)
            a, b = fling_points(seg.mask, fit, self._top)
            if np.hypot(*(a - b)) >= self.min_fling_spread * np.hypot(*(self._top[0] - self._top[1])):
                p1, p2 = _pose(a, c - a, self.params.inset_px), _pose(b, c - b, self.params.inset_px)
                act = Action(Primitive.FLING, p1, p2, 1.0 - cov, _arms(p1, p2), source="template_top")
                if all(_reachable(reach, p, m) for p, m in zip((p1, p2), act.arms)):
                    cands.append(act)
        allc = [replace(x, rank=i) for i, x in enumerate(cands + list(prop))]
        info = {**prop.info, "template_iou": fit.iou, "template_fling": bool(cands)}
        return Proposal(Primitive.FLING, None, iter(allc), len(allc), info)
