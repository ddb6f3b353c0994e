"""Camera geometry: pixel <-> world on the table plane and with depth; the image <-> world angle convention.

This module owns every pixel/world conversion (ARCHITECTURE.md). Pixels are (u, v) = (column, row) in the image the
intrinsics describe (normally the 256x192 network view). Angles:

- World yaw ``psi``: direction (cos psi, sin psi) in the table plane of the gripper's push-in direction (tool x).
- Image angle ``theta``: the same direction drawn on screen, measured *clockwise from image-up*, so the on-screen
  direction is (sin theta, -cos theta) in (u, v). With the reference camera (image-up ~ world +x, image-right ~
  world -y) this gives psi ~= -theta; the exact mapping below goes through the camera so it also holds for tilted
  cameras. Rotation bins: index h <-> theta = 2*pi*h/20.
"""

from __future__ import annotations

import numpy as np

from world.types import MATTRESS_TOP_Z_M, CameraIntrinsics

N_ROTATIONS = 20


def pixel_rays_world(uv: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rays through pixels. uv: (N, 2). Returns origin (3,) and unit directions (N, 3) in the world frame."""
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    d_cam = np.stack([(uv[:, 0] - K.cx) / K.fx, (uv[:, 1] - K.cy) / K.fy, np.ones(len(uv))], axis=1)
    d_world = d_cam @ T_world_camera[:3, :3].T
    return T_world_camera[:3, 3].copy(), d_world / np.linalg.norm(d_world, axis=1, keepdims=True)


def pixel_to_table(uv: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray,
                   z_m: float = MATTRESS_TOP_Z_M) -> np.ndarray:
    """Intersect pixel rays with the horizontal plane z = z_m. uv: (N, 2) -> (N, 3) world points."""
    origin, d = pixel_rays_world(uv, K, T_world_camera)
    s = (z_m - origin[2]) / d[:, 2]
    return origin + s[:, None] * d


def pixel_to_world_with_depth(uv: np.ndarray, depth_m: np.ndarray, K: CameraIntrinsics,
                              T_world_camera: np.ndarray) -> np.ndarray:
    """Deproject pixels with their optical-axis depth (metres). Rows with depth <= 0 come back as NaN."""
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    z = np.asarray(depth_m, dtype=float).reshape(-1)
    p_cam = np.stack([(uv[:, 0] - K.cx) / K.fx * z, (uv[:, 1] - K.cy) / K.fy * z, z], axis=1)
    p = p_cam @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]
    p[z <= 0] = np.nan
    return p


def world_to_pixel(p_world: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray) -> np.ndarray:
    """Project world points (N, 3) to pixels (N, 2)."""
    p = np.atleast_2d(np.asarray(p_world, dtype=float))
    R, t = T_world_camera[:3, :3], T_world_camera[:3, 3]
    p_cam = (p - t) @ R
    return np.stack([K.fx * p_cam[:, 0] / p_cam[:, 2] + K.cx, K.fy * p_cam[:, 1] / p_cam[:, 2] + K.cy], axis=1)


def image_angle_to_world_yaw(uv: np.ndarray, theta: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray,
                             z_m: float = MATTRESS_TOP_Z_M, step_px: float = 1.0) -> np.ndarray:
    """World yaw of the on-screen direction ``theta`` (clockwise from image-up) at pixels ``uv``."""
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    theta = np.broadcast_to(np.asarray(theta, dtype=float), (len(uv),))
    d = np.stack([np.sin(theta), -np.cos(theta)], axis=1) * step_px
    a = pixel_to_table(uv, K, T_world_camera, z_m)
    b = pixel_to_table(uv + d, K, T_world_camera, z_m)
    return np.arctan2(b[:, 1] - a[:, 1], b[:, 0] - a[:, 0])


def world_yaw_to_image_angle(xy: np.ndarray, yaw: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray,
                             z_m: float = MATTRESS_TOP_Z_M, step_m: float = 0.005) -> np.ndarray:
    """Image angle in [0, 2*pi) of the world yaw ``yaw`` at table points ``xy`` (N, 2)."""
    xy = np.atleast_2d(np.asarray(xy, dtype=float))
    yaw = np.broadcast_to(np.asarray(yaw, dtype=float), (len(xy),))
    a = np.c_[xy, np.full(len(xy), z_m)]
    b = a + np.stack([np.cos(yaw), np.sin(yaw), np.zeros(len(xy))], axis=1) * step_m
    pa, pb = world_to_pixel(a, K, T_world_camera), world_to_pixel(b, K, T_world_camera)
    du, dv = (pb - pa).T
    return np.mod(np.arctan2(du, -dv), 2 * np.pi)


def rotation_index_to_angle(h) -> np.ndarray:
    return 2 * np.pi * np.asarray(h) / N_ROTATIONS


def angle_to_rotation_index(theta) -> np.ndarray:
    return np.mod(np.rint(np.asarray(theta) / (2 * np.pi / N_ROTATIONS)).astype(int), N_ROTATIONS)
