"""A simple, image-only heuristic smoothing policy (a baseline; no network, no ground truth).

- coverage = garment mask area / ``flat_area_px`` (perception's segmentation);
- coverage >= ``done_coverage``: sufficiently smoothed;
- coverage < ``fling_below``: fling at the two mask points farthest apart along the mask's principal axis, each
  gripper pushing in towards the mask centroid;
- otherwise pick-and-place: pick the mask boundary point closest to the centroid along the minor axis (the most
  "folded-in" side) and place it ``place_px`` further out along that axis.
Candidates whose poses are unreachable for the assigned arm (masks as in :class:`~models.policy.Policy`) are skipped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from models.action import Action, PixelPose, Primitive
from models.policy import Policy, Proposal, done_proposal, full_masks
from perception.camera import angle_to_rotation_index
from perception.segmentation import coverage, segment_observation
from world.types import Observation

# Flat shirt template (data/instructions/shirt-template.png) area in the 256x192 network view: 20,929 px.
SHIRT_FLAT_AREA_PX = 20929.0


@dataclass(frozen=True)
class HeuristicParams:
    flat_area_px: float = SHIRT_FLAT_AREA_PX  # garment area when flat (net px)
    done_coverage: float = 0.85  # coverage at which to stop smoothing
    fling_below: float = 0.65  # fling while coverage is below this
    place_px: float = 30.0  # pick-and-place pull distance (net px, ~9 cm)
    inset_px: float = 2.0  # grasp this far inside the mask boundary


def _pose(p, push, inset: float) -> PixelPose:
    d = np.asarray(push, dtype=float)
    d = d / max(float(np.linalg.norm(d)), 1e-9)
    q = np.asarray(p, dtype=float) + inset * d
    return PixelPose(int(round(q[0])), int(round(q[1])), int(angle_to_rotation_index(math.atan2(d[0], -d[1]))))


def _arms(p1: PixelPose, p2: PixelPose) -> tuple[str, str]:
    return ("left", "right") if p1.u <= p2.u else ("right", "left")  # the left arm works on the image-left side


def _reachable(reach: np.ndarray, p: PixelPose, arm: str) -> bool:
    """Inside the image and inside the arm's mask ((2, R, H, W) or (2, H, W))."""
    H, W = reach.shape[-2:]
    if not (0 <= p.v < H and 0 <= p.u < W):
        return False
    m = reach[0 if arm == "left" else 1]
    return bool(m[p.h % m.shape[0], p.v, p.u] if m.ndim == 3 else m[p.v, p.u])


class HeuristicSmoothingPolicy(Policy):
    name = "heuristic"

    def __init__(self, params: HeuristicParams = HeuristicParams()):
        self.params = params

    def propose(self, obs: Observation, reach=None, *, primitive=None) -> Proposal:
        seg = segment_observation(obs)
        cov = coverage(seg, self.params.flat_area_px) if not seg.empty else 0.0
        info = {"coverage": cov}
        if seg.empty:
            return Proposal(Primitive.FLING, None, iter(()), 0, {**info, "reason": "no garment in view"})
        if primitive == Primitive.DONE or (primitive is None and cov >= self.params.done_coverage):
            prop = done_proposal(None)
            prop.info.update(info)
            return prop
        v, u = np.nonzero(seg.mask)
        pts = np.stack([u, v], axis=1).astype(float)
        c = pts.mean(axis=0)
        _, vecs = np.linalg.eigh(np.cov((pts - c).T))
        major, minor = vecs[:, 1], vecs[:, 0]
        fling = primitive == Primitive.FLING or (primitive is None and cov < self.params.fling_below)
        cands = []
        if fling:
            t, off = (pts - c) @ major, np.abs((pts - c) @ minor)
            ends = [np.flatnonzero(t <= t.min() + 2.0), np.flatnonzero(t >= t.max() - 2.0)]
            a, b = (pts[e[int(np.argmin(off[e]))]] for e in ends)  # the extreme points nearest the axis
            p1, p2 = _pose(a, c - a, self.params.inset_px), _pose(b, c - b, self.params.inset_px)
            cands.append(Action(Primitive.FLING, p1, p2, 1.0 - cov, _arms(p1, p2), source="principal_axis"))
        else:
            t = (pts - c) @ minor
            for side in (1.0, -1.0):  # the nearer side first, then the other
                on_side = pts[np.sign(t) == side] if np.any(np.sign(t) == side) else pts
                d = np.abs((on_side - c) @ minor)
                a = on_side[int(np.argmax(d))]
                out = side * minor
                pick = _pose(a, -out, self.params.inset_px)
                place = _pose(a + self.params.place_px * out, -out, 0.0)
                cands.append(Action(Primitive.PICK_AND_PLACE, pick, place, 1.0 - cov, _arms(pick, place)))
            cands.sort(key=lambda act: np.hypot(act.pose1.u - c[0], act.pose1.v - c[1]))
        H, W = seg.mask.shape
        reach = full_masks(1, H, W) if reach is None else np.asarray(reach)
        cands = [a for a in cands if all(_reachable(reach, p, m) for p, m in zip((a.pose1, a.pose2), a.arms))]
        cands = [replace(a, rank=i) for i, a in enumerate(cands)]
        return Proposal(cands[0].primitive if cands else Primitive.FLING, None, iter(cands), len(cands), info)
