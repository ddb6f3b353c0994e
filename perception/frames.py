"""Reading frames from files: the authors' website JPEGs (full 1032x772 PhoXi frames with burnt-in overlays) and
our saved simulator frames (.npz with ``gray`` and ``depth_m`` in the network view).

The website JPEGs carry yellow crop rectangles and red "Pick" glyphs. The PhoXi image itself is grey (R = G = B),
so every saturated pixel is overlay: it is inpainted from its neighbours before the crop/resize.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from perception.camera import full_to_net_image
from perception.errors import ImageError
from world.types import NET_H, NET_W, PHOXI_FULL, PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

# Website depth JPEGs: v = 255 * clip((1.25 - d) / 0.4, 0, 1); 0 = invalid (data README).
DEPTH_FAR_M, DEPTH_RANGE_M = 1.25, 0.4
OVERLAY_SATURATION = 40  # max - min over BGR above which a pixel is an overlay, not PhoXi grey


def overlay_mask(bgr: np.ndarray) -> np.ndarray:
    """bool (H, W): coloured (overlay) pixels, grown by 1 px to catch JPEG fringes."""
    if bgr.ndim != 3:
        return np.zeros(bgr.shape[:2], bool)
    b = bgr.astype(np.int16)
    sat = (b.max(axis=2) - b.min(axis=2)) > OVERLAY_SATURATION
    return cv2.dilate(sat.astype(np.uint8), np.ones((3, 3), np.uint8)) > 0


def clean_gray(bgr: np.ndarray) -> np.ndarray:
    """Grey image with the coloured overlays inpainted (uint8 (H, W))."""
    gray = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY) if bgr.ndim == 3 else bgr
    ov = overlay_mask(bgr)
    if ov.any():
        gray = cv2.inpaint(gray, ov.astype(np.uint8), 3, cv2.INPAINT_TELEA)
    return gray


def decode_website_depth(img: np.ndarray) -> np.ndarray:
    """Website depth JPEG -> camera depth in metres (0 = invalid). Overlay pixels become invalid."""
    ov = overlay_mask(img)
    v = (cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img).astype(np.float32)
    d = DEPTH_FAR_M - DEPTH_RANGE_M * v / 255.0
    d[(v < 3) | ov] = 0.0  # JPEG noise around 0 is still "invalid"
    return d


def _read(path: Path) -> np.ndarray:
    img = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if img is None:
        raise ImageError(str(path), "cannot be read as an image")
    return img


def load_frame(path: str | Path, depth_path: str | Path | None = None) -> Observation:
    """Load a frame as an :class:`Observation` in the network view.

    ``.npz``: a saved sim frame with ``gray`` (192, 256) uint8 and ``depth_m`` (float, metres); optional ``K``
    (fx, fy, cx, cy) and ``T_world_camera`` (4, 4). Image files: a full 1032x772 PhoXi frame (overlays removed);
    ``depth_path`` (or the sibling ``*-depth.jpeg`` of a ``*-color.jpeg``) is decoded if it exists.
    """
    path = Path(path)
    K = network_intrinsics()
    if path.suffix == ".npz":
        with np.load(path) as z:
            if "gray" not in z or "depth_m" not in z:
                raise ImageError(str(path), f"needs arrays 'gray' and 'depth_m'; found {sorted(z.files)}")
            gray, depth = z["gray"], z["depth_m"].astype(np.float32)
            T = z["T_world_camera"] if "T_world_camera" in z else PHOXI_T_WORLD_CAMERA
            if "K" in z:
                fx, fy, cx, cy = map(float, z["K"][:4])
                K = type(K)(fx, fy, cx, cy, gray.shape[1], gray.shape[0])
        if gray.ndim == 3:
            gray = cv2.cvtColor(gray, cv2.COLOR_BGR2GRAY)
        return Observation(gray.astype(np.uint8), depth, K, np.asarray(T, float), 0.0)
    img = _read(path)
    if img.shape[:2] == (NET_H, NET_W):
        gray = clean_gray(img)
        return Observation(gray, np.zeros(gray.shape, np.float32), K, PHOXI_T_WORLD_CAMERA, 0.0)
    if img.shape[:2] != (PHOXI_FULL.height, PHOXI_FULL.width):
        raise ImageError(str(path), f"expected a {PHOXI_FULL.width}x{PHOXI_FULL.height} or {NET_W}x{NET_H} image, "
                                    f"got {img.shape[1]}x{img.shape[0]}")
    gray = full_to_net_image(clean_gray(img), "area")
    if depth_path is None and "-color." in path.name:
        cand = path.with_name(path.name.replace("-color.", "-depth."))
        depth_path = cand if cand.exists() else None
    depth = np.zeros(gray.shape, np.float32)
    if depth_path is not None:
        d_full = decode_website_depth(_read(Path(depth_path)))
        depth = full_to_net_image(d_full, "nearest")
    return Observation(gray, depth, K, PHOXI_T_WORLD_CAMERA, 0.0)


def save_frame(path: str | Path, obs: Observation) -> None:
    """Save an observation as the ``.npz`` that :func:`load_frame` reads."""
    K = obs.intrinsics
    np.savez_compressed(path, gray=obs.gray, depth_m=obs.depth_m, K=np.array([K.fx, K.fy, K.cx, K.cy]),
                        T_world_camera=obs.T_world_camera)
