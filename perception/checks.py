"""Checks on a mask: "too far from the robot" (facts 1.8 item 10, 5.5) and grasp failure from the after-image
(facts 6.2, plus a shape-based rule). Thresholds are the reference's full-frame numbers converted to the network view.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.camera import full_to_net_points
from perception.types import Segmentation
from world.types import PHOXI_FULL

_FULL_H = PHOXI_FULL.height


def _net_v(v_full: float) -> float:
    return float(full_to_net_points(np.array([0.0, v_full]))[1])


def _net_u(u_full: float) -> float:
    return float(full_to_net_points(np.array([u_full, 0.0]))[0])


# ----------------------------------------------------------------------------------------------------- too far
ACTION_BBOX_BOTTOM_V = _net_v(550)  # bbox bottom above this row ...
ACTION_CENTROID_V = _net_v(0.42 * _FULL_H)  # ... and centroid above this row: too far for the learned actions


def too_far_for_action(seg: Segmentation) -> bool:
    """Reference `should_move_for_action`: the garment is far from the robot (image bottom), so after 20
    unexecutable candidates the policy moves it closer."""
    if seg.empty:
        return False
    u0, v0, w, h = seg.bbox
    return (v0 + h) < ACTION_BBOX_BOTTOM_V and seg.centroid[1] < ACTION_CENTROID_V


@dataclass(frozen=True)
class FarThresholds:
    center_rel: float  # centroid row / full height (reference y_rel) below which ...
    top_full_px: float  # ... and bbox top (full px) above which the garment touches the far edge

    @property
    def centroid_v(self) -> float:
        return _net_v(self.center_rel * _FULL_H)

    @property
    def top_v(self) -> float:
        return _net_v(self.top_full_px)


FOLD_THRESHOLDS = FarThresholds(0.65, 80)  # before every instruction fold line
TWO_SECOND_THRESHOLDS = FarThresholds(0.62, 80)  # before the 2-second fold
F2F_THRESHOLDS = FarThresholds(0.4, 50)  # reference default, before fling-to-fold


def too_far_for_folding(seg: Segmentation, thresholds: FarThresholds = FOLD_THRESHOLDS) -> bool:
    """Reference `should_move_for_folding`: bbox top above ``top_v`` AND centroid above ``centroid_v``."""
    if seg.empty:
        return False
    return seg.bbox[1] < thresholds.top_v and seg.centroid[1] < thresholds.centroid_v


# ------------------------------------------------------------------------------------------------ grasp failure
REF_MIDDLE_U = _net_u(PHOXI_FULL.width / 2)  # the full frame's vertical centre line in the network view
REF_EXTENT_V = 0.66 * _FULL_H * (192 / 656)  # 66 % of the full frame's height, in network rows


@dataclass(frozen=True)
class GraspCheck:
    failed: bool
    rule: str
    features: dict


def grasp_failure_reference(seg: Segmentation) -> GraspCheck:
    """Reference rule (facts 6.2): the garment lies entirely on one side of the vertical centre line AND spans more
    than 66 % of the frame height (as when it hangs or drags off one arm)."""
    if seg.empty:
        return GraspCheck(False, "reference", {"empty": True})
    ys, xs = np.nonzero(seg.mask)
    one_side = bool(xs.min() > REF_MIDDLE_U or xs.max() < REF_MIDDLE_U)
    extent = float(ys.max() - ys.min())
    return GraspCheck(one_side and extent > REF_EXTENT_V, "reference", {"one_side": one_side, "extent_v": extent})


@dataclass(frozen=True)
class ShapeRuleParams:
    min_elongation: float = 2.4  # major / minor axis (sqrt of the second-moment eigenvalue ratio)
    min_length_px: float = 90.0  # major-axis length (4 sigma) in network px: a strip, not a small twist


def mask_shape_features(seg: Segmentation) -> dict:
    """Elongation, major/minor axis lengths (4 sigma, px) and orientation (image angle of the major axis)."""
    ys, xs = np.nonzero(seg.mask)
    cov = np.cov(np.c_[xs, ys].T.astype(float))
    evals, evecs = np.linalg.eigh(cov)
    lmin, lmax = max(evals[0], 1e-9), max(evals[1], 1e-9)
    major = evecs[:, 1]
    return {"elongation": float(np.sqrt(lmax / lmin)), "major_px": float(4 * np.sqrt(lmax)),
            "minor_px": float(4 * np.sqrt(lmin)), "area_px": seg.area_px,
            "major_angle": float(np.mod(np.arctan2(major[0], -major[1]), np.pi))}


def grasp_failure_shape(seg: Segmentation, params: ShapeRuleParams = ShapeRuleParams()) -> GraspCheck:
    """Shape rule: a garment that one arm dropped lands as a long strip (it hung from the other arm during the fling
    or drag), wherever it is in the image. Failure = elongation >= ``min_elongation`` AND major axis >=
    ``min_length_px``. Unlike the reference it does not need the garment to avoid the centre line, and a flat,
    tall garment lying to one side (elongation ~1.3) is not a failure."""
    if seg.empty:
        return GraspCheck(False, "shape", {"empty": True})
    f = mask_shape_features(seg)
    return GraspCheck(f["elongation"] >= params.min_elongation and f["major_px"] >= params.min_length_px, "shape", f)


def detect_grasp_failure(seg: Segmentation, rule: str = "shape") -> GraspCheck:
    rules = {"shape": grasp_failure_shape, "reference": grasp_failure_reference}
    if rule not in rules:
        raise ValueError(f"unknown grasp-failure rule {rule!r}; valid: {', '.join(rules)}")
    return rules[rule](seg)
