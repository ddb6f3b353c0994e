"""Garment segmentation and coverage on the network view (256x192), grey (+ depth where it helps).

Pipeline: grey > threshold (the garment is bright on a dark mattress) -> drop pixels that the depth says are far
above the mattress (robot arms; only where depth is valid, so speckle never removes garment) -> open (speckle, thin
overlay lines) -> close (small gaps) -> largest connected component -> holes filled (dark prints on the shirt, red
overlay glyphs). The reference did the same at full resolution (threshold 90, erode 8 / dilate 16 / erode 8,
largest contour); :func:`segment_reference` reproduces it for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np

from perception.errors import ImageError
from perception.types import Segmentation
from world.types import MATTRESS_TOP_Z_M, CameraIntrinsics, Observation


@dataclass(frozen=True)
class SegmentParams:
    threshold: int | None = 90  # grey level (0..255) above which a pixel is cloth; None = Otsu per frame
    open_px: int = 3  # opening kernel (px): removes speckle and 1-2 px overlay lines (reference: 8 px at full res)
    close_px: int = 5  # closing kernel (px): bridges small gaps (reference: 16 px dilate at full res ~ 5 net px)
    max_height_m: float = 0.10  # valid depth higher than this above the mattress is not garment (robot arms)
    arm_height_m: float = 0.04  # lower, but still raised, regions that enter from the image border are arms too
    #                             (the robot is outside the view; a crumpled garment's raised parts are inside it)
    exclude_bottom_rows: int = 0  # rows cut at the bottom (the reference cut 100 full rows = below the net crop)
    # the robot's own base on the mattress plane ((x0, x1), (y0, y1) m), never garment: the YuMi's front feet reach
    # x = 0.135 m at |y| <= 0.20 m (yumi_kinematics.md) and show as bright as cloth in the bottom 6-8 rows of the view;
    # a garment lying against them merged with them (half of the full run's final masks touched them). None = off.
    robot_footprint_m: tuple | None = ((-1.0, 0.14), (-0.21, 0.21))
    min_area_px: int = 30  # smaller components are noise, not a garment


EMPTY_BBOX = (0, 0, 0, 0)


def _check_gray(gray: np.ndarray) -> np.ndarray:
    if not isinstance(gray, np.ndarray) or gray.ndim not in (2, 3):
        raise ImageError("gray", f"expected a (H, W) uint8 array, got {getattr(gray, 'shape', type(gray))}")
    if gray.ndim == 3:
        gray = cv2.cvtColor(gray, cv2.COLOR_BGR2GRAY)
    if gray.dtype != np.uint8:
        gray = np.clip(gray, 0, 255).astype(np.uint8)
    return gray


@lru_cache(maxsize=8)
def _height_factors(K: CameraIntrinsics, T_bytes: bytes) -> tuple[float, np.ndarray]:
    """World z = z0 + depth * factor (H, W) for optical-axis depth; cached per camera."""
    T = np.frombuffer(T_bytes).reshape(4, 4)
    u, v = np.meshgrid(np.arange(K.width), np.arange(K.height))
    r = T[2, :3]
    factor = r[0] * (u - K.cx) / K.fx + r[1] * (v - K.cy) / K.fy + r[2]
    return float(T[2, 3]), factor.astype(np.float32)


@lru_cache(maxsize=8)
def _footprint(K: CameraIntrinsics, T_bytes: bytes, box: tuple) -> np.ndarray:
    """bool (H, W): pixels whose ray meets the mattress plane inside ``box`` ((x0, x1), (y0, y1)); cached per
    camera."""
    from perception.camera import pixel_to_table

    T = np.frombuffer(T_bytes).reshape(4, 4)
    v, u = np.mgrid[0:K.height, 0:K.width]
    with np.errstate(divide="ignore", invalid="ignore"):
        P = pixel_to_table(np.stack([u.ravel(), v.ravel()], 1).astype(float), K, T)
    (x0, x1), (y0, y1) = box
    inside = (P[:, 0] >= x0) & (P[:, 0] <= x1) & (P[:, 1] >= y0) & (P[:, 1] <= y1)
    return inside.reshape(K.height, K.width)


def robot_footprint_edge(obs: Observation, params: SegmentParams = SegmentParams(), width_px: int = 2) -> np.ndarray:
    """bool (H, W): the ``width_px`` band just outside the robot's footprint (``SegmentParams.robot_footprint_m``)
    in the view; a mask reaching it runs into the robot's base as it would run out of the image. All False when the
    footprint is off."""
    if params.robot_footprint_m is None:
        return np.zeros(obs.gray.shape[:2], bool)
    fp = _footprint(obs.intrinsics, np.ascontiguousarray(obs.T_world_camera, dtype=float).tobytes(),
                    params.robot_footprint_m)
    grown = cv2.dilate(fp.astype(np.uint8), _kernel(2 * width_px + 1)) > 0
    return grown & ~fp


def height_above_mattress(depth_m: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray) -> np.ndarray:
    """Height (m) above the mattress of every pixel; NaN where depth is invalid (<= 0 or not finite)."""
    z0, factor = _height_factors(K, np.ascontiguousarray(T_world_camera, dtype=float).tobytes())
    d = np.asarray(depth_m, dtype=np.float32)
    h = z0 + d * factor - MATTRESS_TOP_Z_M
    return np.where(np.isfinite(d) & (d > 0), h, np.nan)


RAISED_ABOVE_M = 0.008  # a garment pixel this much above the garment's median height stands up (a fold, a ridge)


def raised_fraction(mask: np.ndarray, obs: Observation, above_m: float = RAISED_ABOVE_M) -> float:
    """Fraction of the garment ``mask``'s pixels with valid depth that lie more than ``above_m`` above the mask's
    median height over the mattress: 0 for a garment lying flat in one layer, the share of a ridge, a crease loop or
    a flap standing on the rest otherwise (depth only; 0.0 for an empty mask or no valid depth)."""
    h = height_above_mattress(obs.depth_m, obs.intrinsics, obs.T_world_camera)[np.asarray(mask, bool)]
    h = h[np.isfinite(h)]
    if h.size == 0:
        return 0.0
    return float(np.count_nonzero(h > np.median(h) + above_m)) / h.size


def segmentation_from_mask(mask: np.ndarray, min_area_px: int = 1) -> Segmentation:
    """Largest connected component of ``mask`` with its holes filled, plus contour, centroid and bbox."""
    m = np.ascontiguousarray(mask, dtype=np.uint8)
    n, labels, stats, _ = cv2.connectedComponentsWithStats(m, connectivity=8)
    if n <= 1 or stats[1:, cv2.CC_STAT_AREA].max() < min_area_px:
        return Segmentation(np.zeros(m.shape, bool), np.zeros((0, 2)), 0, (float("nan"), float("nan")), EMPTY_BBOX)
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    comp = (labels == k).astype(np.uint8)
    contours, _ = cv2.findContours(comp, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = max(contours, key=len)
    filled = np.zeros_like(comp)
    cv2.drawContours(filled, [c], -1, 1, thickness=cv2.FILLED)
    filled |= comp
    mom = cv2.moments(filled, binaryImage=True)
    x, y, w, h = cv2.boundingRect(c)
    return Segmentation(filled.astype(bool), c.reshape(-1, 2).astype(float), int(mom["m00"]),
                        (mom["m10"] / mom["m00"], mom["m01"] / mom["m00"]), (int(x), int(y), int(w), int(h)))


def _touching_border(binary: np.ndarray) -> np.ndarray:
    """bool mask of the connected components of ``binary`` that touch the image border."""
    n, labels = cv2.connectedComponents(cv2.morphologyEx(binary, cv2.MORPH_CLOSE, _kernel(3)), connectivity=8)
    edge = np.unique(np.concatenate([labels[0], labels[-1], labels[:, 0], labels[:, -1]]))
    edge = edge[edge > 0]
    return np.isin(labels, edge) & (binary > 0)


def _kernel(px: int) -> np.ndarray:
    return cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (px, px))


def garment_pixels(gray: np.ndarray, depth_m: np.ndarray | None = None, K: CameraIntrinsics | None = None,
                   T_world_camera: np.ndarray | None = None, params: SegmentParams = SegmentParams()) -> np.ndarray:
    """The raw cloth mask (uint8 0/1) before component selection."""
    gray = _check_gray(gray)
    if params.threshold is None:
        _, m = cv2.threshold(gray, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    else:
        m = (gray > params.threshold).astype(np.uint8)
    if depth_m is not None and K is not None and T_world_camera is not None:
        if depth_m.shape != gray.shape:
            raise ImageError("depth_m", f"shape {depth_m.shape} differs from gray {gray.shape}")
        with np.errstate(invalid="ignore"):
            h = height_above_mattress(depth_m, K, T_world_camera)
            m[h > params.max_height_m] = 0
            raised = (h > params.arm_height_m).astype(np.uint8)
        if raised.any():
            m[_touching_border(raised)] = 0
    if params.robot_footprint_m is not None and K is not None and T_world_camera is not None:
        m[_footprint(K, np.ascontiguousarray(T_world_camera, dtype=float).tobytes(), params.robot_footprint_m)] = 0
    if params.exclude_bottom_rows > 0:
        m[-params.exclude_bottom_rows:] = 0
    if params.open_px > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_OPEN, _kernel(params.open_px))
    if params.close_px > 1:
        m = cv2.morphologyEx(m, cv2.MORPH_CLOSE, _kernel(params.close_px))
    return m


def segment(gray: np.ndarray, depth_m: np.ndarray | None = None, K: CameraIntrinsics | None = None,
            T_world_camera: np.ndarray | None = None, params: SegmentParams = SegmentParams()) -> Segmentation:
    """Garment mask of a frame (grey uint8 (H, W) or BGR; optional depth in metres with its camera)."""
    return segmentation_from_mask(garment_pixels(gray, depth_m, K, T_world_camera, params), params.min_area_px)


def segment_observation(obs: Observation, params: SegmentParams = SegmentParams()) -> Segmentation:
    return segment(obs.gray, obs.depth_m, obs.intrinsics, obs.T_world_camera, params)


def coverage(seg: Segmentation | np.ndarray, flat_area_px: float) -> float:
    """Garment area / flat template area, clipped to [0, 1] (a stretched or tilted view can exceed the template)."""
    area = seg.area_px if isinstance(seg, Segmentation) else int(np.count_nonzero(seg))
    if flat_area_px <= 0:
        raise ValueError(f"flat_area_px must be > 0, got {flat_area_px}")
    return float(np.clip(area / flat_area_px, 0.0, 1.0))


def segment_reference(gray_full: np.ndarray, threshold: int = 90, remove_bottom: bool = True) -> np.ndarray:
    """The reference's full-resolution rule (facts 2.3), for comparison: bool mask (772, 1032)."""
    g = _check_gray(gray_full)
    m = (g > threshold).astype(np.uint8) * 255
    k8, k16 = np.ones((8, 8), np.uint8), np.ones((16, 16), np.uint8)
    m = cv2.erode(cv2.dilate(cv2.erode(m, k8), k16), k8)
    if remove_bottom:
        m[-100:] = 0
    contours, _ = cv2.findContours(m, cv2.RETR_TREE, cv2.CHAIN_APPROX_SIMPLE)
    out = np.zeros_like(m)
    if contours:
        cv2.fillPoly(out, [max(contours, key=cv2.contourArea)], 255)
    return out > 0
