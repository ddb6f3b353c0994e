"""Training augmentation (facts §2.5), applied in this order: flips, affine, grey-only colour, fling pose swap.

Images are uint8 (H, W, 2) = (grey, normalised depth x 255); poses (N, 3) = (u, v, theta) with u column, v row
(net px, pixel centres) and theta clockwise from image-up. Every image transform moves the poses with it:
- up-down flip: v -> H-1-v, theta -> pi - theta; left-right flip: u -> W-1-u, theta -> -theta;
- affine about the image centre, rotating clockwise on screen by phi: theta -> theta + phi.
(The reference flips with H - v / W - u, one pixel off; here the pixel-centre form keeps targets under the pose.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from models.action import Primitive


@dataclass(frozen=True)
class AugmentParams:
    p_flip_ud: float = 0.25
    p_flip_lr: float = 0.5
    translate_frac: float = 0.25  # of W (columns) and H (rows), uniform +/-
    rotate_rad: float = math.pi / 2  # uniform +/-
    scale: tuple[float, float] = (0.9, 1.1)
    affine_tries: int = 3  # re-draws to keep the poses inside the margin; then no affine
    margin_px: float = 8.0
    contrast: tuple[float, float] = (0.75, 1.25)  # grey channel only
    brightness: float = 0.2 * 255  # uniform +/-, grey levels
    p_fling_swap: float = 0.5


def affine_matrix(H: int, W: int, phi: float, scale: float, tx: float, ty: float) -> np.ndarray:
    """2x3 map src -> dst: rotate clockwise on screen by phi and scale about the centre, then translate."""
    centre = ((W - 1) / 2.0, (H - 1) / 2.0)
    M = cv2.getRotationMatrix2D(centre, -math.degrees(phi), scale)
    M[:, 2] += (tx, ty)
    return M


def apply_affine(img: np.ndarray, poses: np.ndarray, M: np.ndarray, phi: float) -> tuple[np.ndarray, np.ndarray]:
    H, W = img.shape[:2]
    corners = img[[0, 0, -1, -1], [0, -1, 0, -1]].astype(np.float64).mean(axis=0)  # (C,) border fill
    out = cv2.warpAffine(img, M, (W, H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT,
                         borderValue=tuple(float(c) for c in corners) + (0.0,) * (4 - len(corners)))
    p = poses.copy()
    if len(p):
        p[:, :2] = np.c_[poses[:, :2], np.ones(len(poses))] @ M.T
        p[:, 2] = poses[:, 2] + phi
    return out, p


def _inside(poses: np.ndarray, H: int, W: int, margin: float) -> bool:
    return bool(np.all((poses[:, 0] >= margin) & (poses[:, 0] < W - margin) &
                       (poses[:, 1] >= margin) & (poses[:, 1] < H - margin)))


def augment(img: np.ndarray, poses: np.ndarray, primitive: Primitive, rng: np.random.Generator,
            params: AugmentParams = AugmentParams()) -> tuple[np.ndarray, np.ndarray]:
    """Return an augmented copy of (img (H, W, 2) uint8, poses (N, 3))."""
    H, W = img.shape[:2]
    img, poses = img.copy(), np.asarray(poses, dtype=np.float64).reshape(-1, 3).copy()
    if rng.random() < params.p_flip_ud:
        img = img[::-1].copy()
        poses[:, 1], poses[:, 2] = H - 1 - poses[:, 1], math.pi - poses[:, 2]
    if rng.random() < params.p_flip_lr:
        img = img[:, ::-1].copy()
        poses[:, 0], poses[:, 2] = W - 1 - poses[:, 0], -poses[:, 2]
    for _ in range(params.affine_tries):
        phi = rng.uniform(-params.rotate_rad, params.rotate_rad)
        M = affine_matrix(H, W, phi, rng.uniform(*params.scale), rng.uniform(-1, 1) * params.translate_frac * W,
                          rng.uniform(-1, 1) * params.translate_frac * H)
        moved = poses.copy()
        if len(moved):
            moved[:, :2] = np.c_[poses[:, :2], np.ones(len(poses))] @ M.T
        if not len(poses) or _inside(moved, H, W, params.margin_px):
            img, poses = apply_affine(img, poses, M, phi)
            break
    alpha = rng.uniform(*params.contrast)
    beta = rng.uniform(-params.brightness, params.brightness)
    img[..., 0] = np.clip(img[..., 0].astype(np.float32) * alpha + beta, 0, 255).astype(np.uint8)
    if primitive == Primitive.FLING and len(poses) == 2 and rng.random() < params.p_fling_swap:
        poses = poses[::-1].copy()
    poses[:, 2] = np.mod(poses[:, 2], 2 * math.pi)
    return img, poses
