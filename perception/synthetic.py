"""Synthetic network-view frames for tests and benchmarks: a warped template as a bright garment on a dark
mattress, depth in metres from the camera geometry, optional robot arm and depth speckle. Not a simulator."""

from __future__ import annotations

import numpy as np

from perception.registration import affine_matrices, warp_template
from perception.types import Instruction
from world.types import MATTRESS_TOP_Z_M, NET_H, NET_W, PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics


def plane_depth(z_m, K, T_world_camera: np.ndarray) -> np.ndarray:
    """Optical-axis depth (H, W) of the horizontal plane(s) z = z_m (scalar or (H, W)) seen by the camera."""
    u, v = np.meshgrid(np.arange(K.width, dtype=float), np.arange(K.height, dtype=float))
    r = T_world_camera[2, :3]
    factor = r[0] * (u - K.cx) / K.fx + r[1] * (v - K.cy) / K.fy + r[2]
    return (np.asarray(z_m) - T_world_camera[2, 3]) / factor


def observation_from_mask(mask: np.ndarray, height_m: float = 0.005, t_s: float = 0.0) -> Observation:
    """A network-view observation of a hand-made garment mask (H, W): bright garment ``height_m`` above the
    mattress, dark mattress, depth from the camera geometry (tests of policies and heuristics on drawn shapes)."""
    K = network_intrinsics()
    m = np.asarray(mask, bool)
    z = np.where(m, MATTRESS_TOP_Z_M + height_m, MATTRESS_TOP_Z_M)
    return Observation(np.where(m, 200, 30).astype(np.uint8),
                       plane_depth(z, K, PHOXI_T_WORLD_CAMERA).astype(np.float32), K, PHOXI_T_WORLD_CAMERA.copy(), t_s)


def warp_params(instruction: Instruction, params, centre=(128.0, 96.0)) -> np.ndarray:
    """Template-pixel -> net affine for registration parameters (tx, ty, rot, log sx, log sy, shear) about the
    template's nominal centroid, placed at ``centre``."""
    T = instruction.T_net_template
    ys, xs = np.nonzero(instruction.template[::4, ::4])
    c_t = (np.c_[xs * 4, ys * 4] @ T[:2, :2].T + T[:2, 2]).mean(axis=0)
    return affine_matrices(np.atleast_2d(np.asarray(params, float)), c_t, np.asarray(centre, float))[0] @ T


def synthetic_frame(instruction: Instruction, transform: np.ndarray, seed: int = 0, arm_u: float | None = None,
                    speckle: float = 0.0, garment_gray: int = 200, mattress_gray: int = 45) -> Observation:
    """Frame of the template warped by ``transform`` (template px -> net px). ``arm_u``: column of a robot arm
    reaching in from the image bottom (bright, 0.2 m above the mattress). ``speckle``: fraction of invalid depth."""
    rng = np.random.default_rng(seed)
    K = network_intrinsics()
    mask = warp_template(instruction, transform, (NET_H, NET_W))
    z = np.full((NET_H, NET_W), MATTRESS_TOP_Z_M)
    z[mask] += 0.006
    gray = rng.normal(mattress_gray, 6, (NET_H, NET_W))
    shade = 1.0 + 0.08 * np.sin(np.arange(NET_W) / 17.0)[None, :]
    gray[mask] = (rng.normal(garment_gray, 10, (NET_H, NET_W)) * shade)[mask]
    if arm_u is not None:
        u, v = np.meshgrid(np.arange(NET_W), np.arange(NET_H))
        arm = (np.abs(u - arm_u) < 9) & (v > NET_H - 60)
        gray[arm] = 235
        z[arm] = MATTRESS_TOP_Z_M + 0.2
    depth = plane_depth(z, K, PHOXI_T_WORLD_CAMERA).astype(np.float32)
    if speckle > 0:
        depth[rng.random(depth.shape) < speckle] = 0.0
    return Observation(np.clip(gray, 0, 255).astype(np.uint8), depth, K, PHOXI_T_WORLD_CAMERA.copy(), 0.0)
