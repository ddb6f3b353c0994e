"""Fold success without human reviewers: simulation ground truth + the final overhead mask.

The target is the garment's flat layout folded, ideally, along the instruction's lines (each line reflects the
nodes on its fold-on-top side across it, in order; every alternative of the instruction is a target). The
instruction's template is registered once onto the garment's own flat template, so any instruction (ours in
garment metres, or the authors' pixel files) can be judged on any simulated garment.

A final state is a **successful fold** when, for the best alternative and the best planar rigid fit (rotation +
translation, a mirror allowed: a garment lying face-down folds into the mirror image) of the target nodes onto the
final nodes, all of these hold (thresholds in :class:`FoldRule`):

1. IoU of the final mask (segmented from the final image) with the fitted target silhouette >= ``min_iou``;
2. every named keypoint (sleeves, shoulders, hem corners / towel corners) lies within ``max_keypoint_err_m`` of
   where the fold puts it;
3. the garment rests on the table: no node higher than ``max_height_m`` above the mattress (not held, not hanging).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import cv2
import numpy as np

from executive.errors import ExecutiveError
from world.types import MATTRESS_TOP_Z_M, PHOXI_T_WORLD_CAMERA, CameraIntrinsics, network_intrinsics


class FoldRuleError(ExecutiveError):
    def __init__(self, garment: str, instruction: str, reason: str):
        self.garment, self.instruction, self.reason = garment, instruction, reason
        super().__init__(f"cannot judge folds of {garment!r} with instruction {instruction!r}: {reason}")


@dataclass(frozen=True)
class FoldRule:
    min_iou: float = 0.70  # final mask vs ideal folded silhouette (a half-done fold of the shirt scores ~0.5-0.6)
    max_keypoint_err_m: float = 0.06  # a keypoint 6 cm off on a ~0.2 m folded stack is a visibly bad fold
    max_height_m: float = 0.06  # a folded t-shirt is a few cm thick; anything higher is held or hanging
    allow_mirror: bool = True  # face-down garments fold into the mirror image of the target


@dataclass(frozen=True)
class FoldTarget:
    garment: str
    instruction: str
    flat_xy: np.ndarray  # (N, 2) world, the garment flat at the default pose
    folded_xy: tuple[np.ndarray, ...]  # per alternative (N, 2): flat_xy folded along its lines
    triangles: np.ndarray  # (F, 3)
    keypoints: dict[str, int]
    lines_px: tuple = ()  # per alternative: its FoldLines in net px on the flat garment


@dataclass(frozen=True)
class FoldVerdict:
    success: bool
    iou: float
    keypoint_err_max_m: float
    height_max_m: float
    alternative: int
    mirrored: bool
    reasons: tuple[str, ...] = ()
    keypoint_err_m: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        return {"success": self.success, "iou": self.iou, "keypoint_err_max_m": self.keypoint_err_max_m,
                "height_max_m": self.height_max_m, "alternative": self.alternative, "mirrored": self.mirrored,
                "reasons": list(self.reasons), "keypoint_err_m": dict(self.keypoint_err_m)}


def reflect_xy(xy: np.ndarray, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Reflect points (N, 2) across the line through a, b (world xy)."""
    d = (b - a) / max(np.linalg.norm(b - a), 1e-12)
    p = xy - a
    return a + 2.0 * np.outer(p @ d, d) - p


def fold_layout(flat_xy: np.ndarray, lines_px, K: CameraIntrinsics, T_world_camera: np.ndarray) -> np.ndarray:
    """``flat_xy`` (N, 2) folded along ``lines_px`` (perception FoldLines in net px) one after the other. The side is
    decided in the image (the fold-on-top part is left of the line's travel direction on screen)."""
    from perception.camera import pixel_to_table, world_to_pixel

    xy = np.array(flat_xy, dtype=float)
    for ln in lines_px:
        a, b = pixel_to_table(np.array([ln.start, ln.end]), K, T_world_camera)[:, :2]
        uv = world_to_pixel(np.c_[xy, np.full(len(xy), MATTRESS_TOP_Z_M)], K, T_world_camera)
        top = ln.side(uv) <= 0
        xy[top] = reflect_xy(xy[top], a, b)
    return xy


@lru_cache(maxsize=16)
def fold_target(garment: str, instruction: str) -> FoldTarget:
    """The ideal folded layouts of ``garment`` (world.garments name) under ``instruction`` (name or path)."""
    from perception.errors import PerceptionError
    from perception.instructions import load_instruction
    from perception.registration import register, transform_alternative
    from perception.segmentation import segmentation_from_mask
    from world.errors import WorldError
    from world.garments import FlatPose, get_garment

    K, T = network_intrinsics(), PHOXI_T_WORLD_CAMERA
    try:
        model = get_garment(garment)
        inst = load_instruction(instruction or garment)
    except (WorldError, PerceptionError) as e:
        raise FoldRuleError(garment, instruction, str(e)) from None
    flat = model.template_mask(K, T, FlatPose())
    tmpl = inst.template_net()
    iou = np.count_nonzero(flat & tmpl) / max(1, np.count_nonzero(flat | tmpl))
    if iou >= 0.97:  # the instruction is drawn on this garment at its default pose
        alts = [transform_alternative(a, inst.T_net_template) for a in inst.alternatives]
    else:
        reg = register(segmentation_from_mask(flat), inst)
        if reg.iou < 0.6:
            raise FoldRuleError(garment, instruction, f"its template does not fit the garment (IoU {reg.iou:.2f})")
        alts = [transform_alternative(a, reg.transform) for a in inst.alternatives]
    flat_xy = model.flat_world(FlatPose())[:, :2]
    folded = tuple(fold_layout(flat_xy, a.lines, K, T) for a in alts)
    return FoldTarget(garment, instruction, flat_xy, folded, np.asarray(model.triangles), dict(model.keypoints),
                      tuple(tuple(a.lines) for a in alts))


def rigid_fit(src: np.ndarray, dst: np.ndarray, mirror: bool) -> tuple[np.ndarray, np.ndarray]:
    """Least-squares R (2, 2), t (2,) with R @ src_i + t ~ dst_i; R a rotation, or a reflection when ``mirror``."""
    cs, cd = src.mean(axis=0), dst.mean(axis=0)
    H = (src - cs).T @ (dst - cd)
    U, _, Vt = np.linalg.svd(H)
    s = 1.0 if np.linalg.det(Vt.T @ U.T) >= 0 else -1.0
    R = Vt.T @ np.diag([1.0, -s if mirror else s]) @ U.T
    return R, cd - R @ cs


def silhouette(xy: np.ndarray, triangles: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray,
               z_m: float = MATTRESS_TOP_Z_M) -> np.ndarray:
    """Bool (H, W) net-view mask of a planar layout (N, 2) at height z_m."""
    from perception.camera import world_to_pixel

    uv = world_to_pixel(np.c_[xy, np.full(len(xy), z_m)], K, T_world_camera)
    img = np.zeros((K.height, K.width), np.uint8)
    pts = np.round(uv * 16).astype(np.int32)
    for tri in triangles:
        cv2.fillConvexPoly(img, pts[tri], 1, lineType=cv2.LINE_8, shift=4)
    return img.astype(bool)


def partial_fold_errors(target: FoldTarget, alternative: int, n_lines: int, nodes_world: np.ndarray,
                        K: CameraIntrinsics | None = None, T_world_camera: np.ndarray | None = None) -> dict[str, float]:
    """How far each named keypoint lies (m) from where the first ``n_lines`` lines of ``alternative`` put it
    (``fold_layout`` of the flat target, fitted rigidly onto ``nodes_world`` (N, 3) as the rule fits, a mirror
    allowed): the rule's keypoint criterion line by line, to see which line of a fold went wrong."""
    K = K or network_intrinsics()
    T = PHOXI_T_WORLD_CAMERA if T_world_camera is None else T_world_camera
    if not 0 <= alternative < len(target.lines_px):
        raise FoldRuleError(target.garment, target.instruction, f"no alternative {alternative} (it has "
                            f"{len(target.lines_px)})")
    lines = target.lines_px[alternative]
    if not 0 <= n_lines <= len(lines):
        raise FoldRuleError(target.garment, target.instruction, f"alternative {alternative} has {len(lines)} lines, "
                            f"not {n_lines}")
    cur = np.asarray(nodes_world, float)[:, :2]
    # a garment that looks the same turned by half a turn (the towel) may have been registered either way round;
    # the full fold ends the same, the lines so far do not: both readings are tried
    readings = [lines[:n_lines]]
    turned = half_turned_lines(target, lines[:n_lines], K, T)
    if turned is not None:
        readings.append(turned)
    best = None
    for ls in readings:
        ideal = fold_layout(target.flat_xy, ls, K, T)
        for mirror in (False, True):
            R, t = rigid_fit(ideal, cur, mirror)
            err = np.linalg.norm(ideal @ R.T + t - cur, axis=1)
            rms = float(np.sqrt(np.mean(err ** 2)))
            if best is None or rms < best[0]:
                best = (rms, err)
    return {k: float(best[1][j]) for k, j in sorted(target.keypoints.items())}


def half_turned_lines(target: FoldTarget, lines_px, K: CameraIntrinsics, T_world_camera: np.ndarray,
                      tol_m: float = 0.005):
    """``lines_px`` turned by half a turn about the flat garment's centre (world), when the flat layout looks the
    same turned so (every node within ``tol_m`` of a node: the towel); None for a garment that does not (a shirt)."""
    from perception.camera import pixel_to_table, world_to_pixel
    from perception.types import FoldLine

    xy = np.asarray(target.flat_xy, float)
    c = xy.mean(axis=0)
    d = np.linalg.norm((2 * c - xy)[:, None, :] - xy[None, :, :], axis=2).min(axis=1)
    if d.max() > tol_m:
        return None
    out = []
    for ln in lines_px:
        ends = pixel_to_table(np.array([ln.start, ln.end], float), K, T_world_camera)[:, :2]
        uv = world_to_pixel(np.c_[2 * c - ends, np.full(2, MATTRESS_TOP_Z_M)], K, T_world_camera)
        out.append(FoldLine(tuple(map(float, uv[0])), tuple(map(float, uv[1]))))
    return out


def judge_fold(target: FoldTarget, nodes_world: np.ndarray, final_mask: np.ndarray, K: CameraIntrinsics | None = None,
               T_world_camera: np.ndarray | None = None, rule: FoldRule = FoldRule()) -> FoldVerdict:
    """Apply the rule to the final cloth nodes (N, 3) and the final garment mask (H, W) of the net view."""
    K = K or network_intrinsics()
    T = PHOXI_T_WORLD_CAMERA if T_world_camera is None else T_world_camera
    nodes = np.asarray(nodes_world, dtype=float)
    if nodes.shape != (len(target.flat_xy), 3):
        raise FoldRuleError(target.garment, target.instruction, f"expected ({len(target.flat_xy)}, 3) nodes, got "
                            f"{nodes.shape}")
    cur = nodes[:, :2]
    best = None
    for i, ideal in enumerate(target.folded_xy):
        for mirror in ((False, True) if rule.allow_mirror else (False,)):
            R, t = rigid_fit(ideal, cur, mirror)
            fitted = ideal @ R.T + t
            rms = float(np.sqrt(np.mean(np.sum((fitted - cur) ** 2, axis=1))))
            if best is None or rms < best[0]:
                best = (rms, i, mirror, fitted)
    _, alt, mirrored, fitted = best
    kp_err = {k: float(np.linalg.norm(fitted[j] - cur[j])) for k, j in sorted(target.keypoints.items())}
    kp_max = max(kp_err.values()) if kp_err else 0.0
    sil = silhouette(fitted, target.triangles, K, T)
    mask = np.asarray(final_mask, bool)
    union = np.count_nonzero(sil | mask)
    iou = float(np.count_nonzero(sil & mask) / union) if union else 0.0
    height = float(nodes[:, 2].max() - MATTRESS_TOP_Z_M)
    reasons = []
    if iou < rule.min_iou:
        reasons.append(f"mask IoU {iou:.2f} < {rule.min_iou:.2f}")
    if kp_max > rule.max_keypoint_err_m:
        worst = max(kp_err, key=kp_err.get)
        reasons.append(f"keypoint {worst} {kp_max * 100:.1f} cm from its folded place (> "
                       f"{rule.max_keypoint_err_m * 100:.0f} cm)")
    if height > rule.max_height_m:
        reasons.append(f"garment not resting: a node {height * 100:.1f} cm above the mattress")
    return FoldVerdict(not reasons, iou, kp_max, height, alt, mirrored, tuple(reasons), kp_err)
