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


# --- Image-plane directions <-> image angles (the convention above, written once) -------------------------------------

def image_angle_to_direction(theta) -> np.ndarray:
    """On-screen unit direction (du, dv) of image angle ``theta`` (clockwise from image-up). (...,) -> (..., 2)."""
    theta = np.asarray(theta, dtype=float)
    return np.stack([np.sin(theta), -np.cos(theta)], axis=-1)


def direction_to_image_angle(d) -> np.ndarray:
    """Image angle in [0, 2*pi) of on-screen direction(s) ``d`` = (du, dv). (..., 2) -> (...,)."""
    d = np.asarray(d, dtype=float)
    return np.mod(np.arctan2(d[..., 0], -d[..., 1]), 2 * np.pi)


# --- Full camera frame (1032x772) <-> network view (256x192): crop rows/cols, then resize -----------------------------
# cv2.resize maps pixel centres: u_net = (u_full - c0 + 0.5) * sx - 0.5 (the same mapping as network_intrinsics).

def _crop_scale() -> tuple[float, float, float, float]:
    from world.types import NET_CROP_COLS, NET_CROP_ROWS, NET_H, NET_W

    sx = NET_W / (NET_CROP_COLS[1] - NET_CROP_COLS[0])
    sy = NET_H / (NET_CROP_ROWS[1] - NET_CROP_ROWS[0])
    return float(NET_CROP_COLS[0]), float(NET_CROP_ROWS[0]), sx, sy


def full_to_net_points(uv_full) -> np.ndarray:
    """Full-frame pixels (N, 2) -> network-view pixels (N, 2); points outside the crop land outside the view."""
    c0, r0, sx, sy = _crop_scale()
    uv = np.asarray(uv_full, dtype=float)
    return np.stack([(uv[..., 0] - c0 + 0.5) * sx - 0.5, (uv[..., 1] - r0 + 0.5) * sy - 0.5], axis=-1)


def net_to_full_points(uv_net) -> np.ndarray:
    """Network-view pixels (N, 2) -> full-frame pixels (N, 2); the exact inverse of :func:`full_to_net_points`."""
    c0, r0, sx, sy = _crop_scale()
    uv = np.asarray(uv_net, dtype=float)
    return np.stack([(uv[..., 0] + 0.5) / sx - 0.5 + c0, (uv[..., 1] + 0.5) / sy - 0.5 + r0], axis=-1)


def full_to_net_affine() -> np.ndarray:
    """(3, 3) homogeneous affine with ``[u_net, v_net, 1] = A @ [u_full, v_full, 1]``."""
    c0, r0, sx, sy = _crop_scale()
    return np.array([[sx, 0.0, (0.5 - c0) * sx - 0.5], [0.0, sy, (0.5 - r0) * sy - 0.5], [0.0, 0.0, 1.0]])


def full_to_net_angle(theta_full) -> np.ndarray:
    """Image angle in the full frame -> the same physical direction's angle in the network view (sx != sy slightly)."""
    _, _, sx, sy = _crop_scale()
    d = image_angle_to_direction(theta_full)
    return direction_to_image_angle(d * np.array([sx, sy]))


def net_to_full_angle(theta_net) -> np.ndarray:
    _, _, sx, sy = _crop_scale()
    d = image_angle_to_direction(theta_net)
    return direction_to_image_angle(d / np.array([sx, sy]))


def full_to_net_image(img: np.ndarray, interpolation: str = "area") -> np.ndarray:
    """Crop a full frame (772, 1032[, C]) to the network's rows/cols and resize to (192, 256[, C]).

    interpolation: "area" (grey images), "nearest" (masks, depth with 0 = invalid), "linear".
    """
    import cv2

    from world.types import NET_CROP_COLS, NET_CROP_ROWS, NET_H, NET_W

    flags = {"area": cv2.INTER_AREA, "nearest": cv2.INTER_NEAREST, "linear": cv2.INTER_LINEAR}
    if interpolation not in flags:
        raise ValueError(f"unknown interpolation {interpolation!r}; valid: {', '.join(flags)}")
    crop = img[NET_CROP_ROWS[0]:NET_CROP_ROWS[1], NET_CROP_COLS[0]:NET_CROP_COLS[1]]
    if crop.dtype == bool:
        out = cv2.resize(crop.astype(np.uint8), (NET_W, NET_H), interpolation=cv2.INTER_NEAREST)
        return out.astype(bool)
    return cv2.resize(np.ascontiguousarray(crop), (NET_W, NET_H), interpolation=flags[interpolation])


def net_to_full_image(img: np.ndarray, fill=0, interpolation: str = "nearest") -> np.ndarray:
    """Paste a network-view image (192, 256[, C]) back into a full frame (772, 1032[, C]); ``fill`` elsewhere."""
    import cv2

    from world.types import NET_CROP_COLS, NET_CROP_ROWS, PHOXI_FULL

    flags = {"area": cv2.INTER_AREA, "nearest": cv2.INTER_NEAREST, "linear": cv2.INTER_LINEAR}
    if interpolation not in flags:
        raise ValueError(f"unknown interpolation {interpolation!r}; valid: {', '.join(flags)}")
    w, h = NET_CROP_COLS[1] - NET_CROP_COLS[0], NET_CROP_ROWS[1] - NET_CROP_ROWS[0]
    src = img.astype(np.uint8) if img.dtype == bool else np.ascontiguousarray(img)
    up = cv2.resize(src, (w, h), interpolation=flags[interpolation])
    out = np.full((PHOXI_FULL.height, PHOXI_FULL.width) + img.shape[2:], fill, dtype=up.dtype)
    out[NET_CROP_ROWS[0]:NET_CROP_ROWS[1], NET_CROP_COLS[0]:NET_CROP_COLS[1]] = up
    return out.astype(bool) if img.dtype == bool else out


def pixel_to_world(uv, depth_image_m: np.ndarray | None, K: CameraIntrinsics, T_world_camera: np.ndarray,
                   window_px: int = 5, z_fallback_m: float = MATTRESS_TOP_Z_M) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) -> world points (N, 3) using measured depth where it is valid, else the table plane.

    The depth at each pixel is the median of the valid (> 0, finite) depths in a ``window_px`` square around it, so
    speckle and single invalid pixels do not matter. Where the window has no valid depth (or ``depth_image_m`` is
    None) the pixel ray is intersected with the plane z = ``z_fallback_m``. Returns (points, used_depth (N,) bool).
    """
    uv = np.atleast_2d(np.asarray(uv, dtype=float))
    pts = pixel_to_table(uv, K, T_world_camera, z_fallback_m)
    used = np.zeros(len(uv), dtype=bool)
    if depth_image_m is None:
        return pts, used
    h, w = depth_image_m.shape
    r = window_px // 2
    z = np.full(len(uv), np.nan)
    for i, (u, v) in enumerate(np.rint(uv).astype(int)):
        if not (0 <= u < w and 0 <= v < h):
            continue
        patch = depth_image_m[max(v - r, 0):v + r + 1, max(u - r, 0):u + r + 1]
        good = patch[np.isfinite(patch) & (patch > 0)]
        if good.size:
            z[i] = np.median(good)
    ok = np.isfinite(z)
    if ok.any():
        pts[ok] = pixel_to_world_with_depth(uv[ok], z[ok], K, T_world_camera)
        used[ok] = True
    return pts, used
