"""Drawing a frame with its mask, registered template, fold lines, picks and places (network view, upscaled)."""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from perception.camera import image_angle_to_direction
from perception.folding import apply_fold, plan_fold
from perception.registration import choose_alternative, register, warp_template
from perception.segmentation import segmentation_from_mask
from perception.types import FoldPlan, Instruction, Registration, Segmentation

LINE_COLOURS = [(0, 140, 255), (255, 0, 255), (255, 255, 0), (0, 255, 255)]  # BGR per fold index


@dataclass(frozen=True)
class FoldSequence:
    registration: Registration
    alternative_index: int
    lines: tuple
    plans: tuple[FoldPlan, ...]
    masks: tuple[np.ndarray, ...]  # mask each plan was computed on (the ideal fold of the previous lines applied)


def plan_instruction(seg: Segmentation, instruction: Instruction, seed: int = 0) -> FoldSequence:
    """Register, choose the alternative, and plan every line on the mask predicted by ideally folding the previous
    lines (the robot re-images after every fold; this is the dry-run preview)."""
    from perception.registration import RegisterParams

    reg = register(seg, instruction, RegisterParams(seed=seed))
    idx, alt = choose_alternative(instruction, reg)
    plans, masks = [], []
    mask = seg.mask
    for line in alt.lines:
        cur = segmentation_from_mask(mask)
        plans.append(plan_fold(cur, line))
        masks.append(mask)
        mask = apply_fold(mask, line)
    return FoldSequence(reg, idx, alt.lines, tuple(plans), tuple(masks))


def _p(pt, s: float) -> tuple[int, int]:
    return int(round((pt[0] + 0.5) * s - 0.5)), int(round((pt[1] + 0.5) * s - 0.5))


def draw(gray: np.ndarray, seg: Segmentation, instruction: Instruction | None = None,
         seq: FoldSequence | None = None, scale: int = 3, title: str = "") -> np.ndarray:
    """BGR image (H*scale + footer, W*scale): grey frame, garment mask (green tint + outline), registered template
    (cyan), fold lines (numbered, arrow = direction of travel; the part left of the arrow folds over), picks (filled
    circles with the push-in direction), places (rings) joined to their picks."""
    h, w = gray.shape
    img = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
    img[seg.mask] = (0.65 * img[seg.mask] + 0.35 * np.array([0, 200, 0])).astype(np.uint8)
    img = cv2.resize(img, (w * scale, h * scale), interpolation=cv2.INTER_NEAREST)
    if not seg.empty:
        cv2.polylines(img, [np.array([_p(q, scale) for q in seg.contour], np.int32)], True, (0, 255, 0), 1)
        cv2.drawMarker(img, _p(seg.centroid, scale), (0, 255, 0), cv2.MARKER_CROSS, 12, 2)
    text = [title] if title else []
    if instruction is not None and seq is not None:
        warped = warp_template(instruction, seq.registration.transform, (h, w))
        cs, _ = cv2.findContours(warped.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        for c in cs:
            cv2.polylines(img, [np.array([_p(q, scale) for q in c.reshape(-1, 2)], np.int32)], True,
                          (255, 255, 0), 1, cv2.LINE_AA)
        text.append(f"{instruction.name}: IoU {seq.registration.iou:.3f}, alternative {seq.alternative_index}")
        for i, (line, plan) in enumerate(zip(seq.lines, seq.plans)):
            col = LINE_COLOURS[i % len(LINE_COLOURS)]
            if i > 0:  # the predicted silhouette this line was planned on (previous folds applied ideally)
                cs, _ = cv2.findContours(seq.masks[i].astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
                for c in cs:
                    cv2.polylines(img, [np.array([_p(q, scale) for q in c.reshape(-1, 2)], np.int32)], True,
                                  tuple(int(0.6 * x) for x in col), 1, cv2.LINE_AA)
            a, b = _p(line.start, scale), _p(line.end, scale)
            cv2.arrowedLine(img, a, b, col, 2, cv2.LINE_AA, 0, 0.03)
            mid = (np.add(line.start, line.end) / 2 - 6 * line.base_normal)
            cv2.putText(img, str(i + 1), _p(mid, scale), cv2.FONT_HERSHEY_SIMPLEX, 0.8, col, 2, cv2.LINE_AA)
            if not plan.ok:
                text.append(f"line {i + 1}: {plan.reason}")
                continue
            for k, (pk, pl, ang) in enumerate(zip(plan.picks, plan.places, plan.angles)):
                d = image_angle_to_direction(ang) * 8
                cv2.line(img, _p(pk, scale), _p(pl, scale), col, 1, cv2.LINE_AA)
                cv2.circle(img, _p(pk, scale), 6, col, -1, cv2.LINE_AA)
                cv2.arrowedLine(img, _p(pk, scale), _p(np.add(pk, d), scale), (0, 0, 255), 2, cv2.LINE_AA, 0, 0.4)
                cv2.circle(img, _p(pl, scale), 7, col, 2, cv2.LINE_AA)
            text.append(f"line {i + 1}: {'single arm' if plan.single_arm else 'two arms'}, picks "
                        + ", ".join(f"({p[0]:.0f},{p[1]:.0f})" for p in plan.picks))
    footer = np.full((22 * len(text) + 8, img.shape[1], 3), 30, np.uint8)
    for k, t in enumerate(text):
        cv2.putText(footer, t, (8, 20 + 22 * k), cv2.FONT_HERSHEY_SIMPLEX, 0.55, (255, 255, 255), 1, cv2.LINE_AA)
    return np.vstack([img, footer])
