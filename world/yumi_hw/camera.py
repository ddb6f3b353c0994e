"""Cameras of the hardware backend: recorded PhoXi frames from disk, and the live PhoXi over GenICam.

Both turn a full 1032x772 frame into the network view with :func:`to_network_view`: crop rows 0-655 and columns
145-1019, resize to 256x192 (gray bilinear as the reference; depth averaged over valid pixels only, so invalid
zeros never blend into metres), and return :class:`world.types.Observation` with the network intrinsics.
"""

from __future__ import annotations

import logging
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from world.interfaces import Camera
from world.types import NET_CROP_COLS, NET_CROP_ROWS, NET_H, NET_W, Observation
from world.yumi_hw._optional import import_harvester
from world.yumi_hw.calibration import Calibration
from world.yumi_hw.config import PhoxiConfig
from world.yumi_hw.errors import CameraSourceError

log = logging.getLogger(__name__)
_SUFFIXES = (".jpeg", ".jpg", ".png")
DEPTH_NEAR_M, DEPTH_SPAN_M = 1.25, 0.4  # stored depth images: v = 255 * (1.25 - d) / 0.4
DEPTH_MIN_LEVEL = 3  # levels 0..2 are "invalid" plus JPEG noise (the README measures +-2 levels)


def decode_depth_image(v: np.ndarray) -> np.ndarray:
    """A stored 8-bit depth image (near = bright) -> metres, 0 where invalid. (H, W) u8 -> (H, W) f32."""
    v = np.asarray(v, dtype=np.float32)
    return np.where(v >= DEPTH_MIN_LEVEL, DEPTH_NEAR_M - DEPTH_SPAN_M * v / 255.0, 0.0).astype(np.float32)


def to_network_view(gray_full: np.ndarray, depth_full_m: np.ndarray, calib: Calibration,
                    stamp_s: float) -> Observation:
    """Full-frame gray (H, W) u8 and depth (H, W) metres -> the 256x192 network :class:`Observation`."""
    want = (calib.full.height, calib.full.width)
    if gray_full.shape != want or depth_full_m.shape != want:
        raise CameraSourceError("frame", f"gray {gray_full.shape} / depth {depth_full_m.shape}, expected {want}")
    rows, cols = slice(*NET_CROP_ROWS), slice(*NET_CROP_COLS)
    gray = cv2.resize(np.ascontiguousarray(gray_full[rows, cols]), (NET_W, NET_H), interpolation=cv2.INTER_LINEAR)
    d = np.ascontiguousarray(depth_full_m[rows, cols], dtype=np.float32)
    valid = (d > 0).astype(np.float32)
    num = cv2.resize(d * valid, (NET_W, NET_H), interpolation=cv2.INTER_AREA)
    den = cv2.resize(valid, (NET_W, NET_H), interpolation=cv2.INTER_AREA)
    depth = np.where(den >= 0.5, num / np.maximum(den, 1e-6), 0.0).astype(np.float32)
    return Observation(gray=gray.astype(np.uint8), depth_m=depth, intrinsics=calib.network,
                       T_world_camera=calib.T_world_camera.copy(), stamp_s=float(stamp_s))


def recorded_pairs(folder: Path) -> list[tuple[Path, Path]]:
    """``<name>-color.<ext>`` / ``<name>-depth.<ext>`` pairs in ``folder``, sorted by name."""
    pairs = []
    for color in sorted(p for p in folder.iterdir() if p.suffix.lower() in _SUFFIXES and
                        p.stem.endswith("-color")):
        depth = color.with_name(color.stem[: -len("-color")] + "-depth" + color.suffix)
        if depth.exists():
            pairs.append((color, depth))
    return pairs


class RecordedCamera(Camera):
    """Plays recorded full frames (e.g. the reference's dataset JPEGs) in name order as network observations."""

    def __init__(self, folder: str | Path, calibration: Calibration, clock: Callable[[], float] | None = None,
                 loop: bool = False):
        self.folder, self.calibration, self.loop = Path(folder), calibration, loop
        self._clock = clock or (lambda: 0.0)
        self.pairs: list[tuple[Path, Path]] = []
        self._next = 0

    def connect(self) -> None:
        if not self.folder.is_dir():
            raise CameraSourceError(str(self.folder), "recorded_dir is not a folder")
        self.pairs = recorded_pairs(self.folder)
        if not self.pairs:
            raise CameraSourceError(str(self.folder), "no <name>-color.jpeg + <name>-depth.jpeg pairs found")
        self._next = 0

    def capture(self) -> Observation:
        if not self.pairs:
            raise CameraSourceError(str(self.folder), "not connected")
        if self._next >= len(self.pairs):
            if not self.loop:
                raise CameraSourceError(str(self.folder), f"all {len(self.pairs)} recorded frames used "
                                        "(set camera.loop: true to start again)")
            self._next = 0
        color, depth = self.pairs[self._next]
        self._next += 1
        gray = cv2.imread(str(color), cv2.IMREAD_GRAYSCALE)
        v = cv2.imread(str(depth), cv2.IMREAD_GRAYSCALE)
        if gray is None or v is None:
            raise CameraSourceError(str(color.parent), f"cannot decode {color.name} / {depth.name}")
        return to_network_view(gray, decode_depth_image(v), self.calibration, self._clock())


class PhoXiCamera(Camera):
    """The live PhoXi through its GenTL producer with ``harvesters`` (optional extra, imported on connect)."""

    def __init__(self, cfg: PhoxiConfig, calibration: Calibration, clock: Callable[[], float] | None = None):
        self.cfg, self.calibration = cfg, calibration
        self._clock = clock or (lambda: 0.0)
        self._h = self._ia = None

    def connect(self) -> None:
        Harvester = import_harvester()
        if not self.cfg.cti_path or not Path(self.cfg.cti_path).exists():
            raise CameraSourceError("phoxi", f"camera.phoxi.cti_path {self.cfg.cti_path!r} is not a GenTL "
                                    "producer file (.cti from PhoXi Control)")
        self._h = Harvester()
        self._h.add_file(self.cfg.cti_path)
        self._h.update()
        try:
            self._ia = self._h.create({"serial_number": self.cfg.serial})
        except Exception as e:  # harvesters raises ValueError/IndexError-like errors for an unknown device
            found = [getattr(d, "serial_number", "?") for d in getattr(self._h, "device_info_list", [])]
            self.close()
            raise CameraSourceError("phoxi", f"no camera with serial {self.cfg.serial!r} ({e}); found: {found}")
        self._ia.start()

    def capture(self) -> Observation:
        if self._ia is None:
            raise CameraSourceError("phoxi", "not connected")
        with self._ia.fetch(timeout=self.cfg.fetch_timeout_s) as buffer:
            comps = buffer.payload.components
            if max(self.cfg.texture_component, self.cfg.depth_component) >= len(comps):
                raise CameraSourceError("phoxi", f"buffer has {len(comps)} components; check texture_component / "
                                        "depth_component and the camera's output settings")
            tex, dep = comps[self.cfg.texture_component], comps[self.cfg.depth_component]
            texture = np.array(tex.data, dtype=np.float32).reshape(tex.height, tex.width)
            depth_m = np.array(dep.data, dtype=np.float32).reshape(dep.height, dep.width) * self.cfg.depth_m_per_unit
        g = np.power(np.maximum(texture, 0.0), 1.0 / 2.2)  # reference: gamma 1/2.2, scaled by the maximum
        gray = (255.0 * g / max(float(g.max()), 1e-6)).astype(np.uint8)
        return to_network_view(gray, depth_m, self.calibration, self._clock())

    def close(self) -> None:
        if self._ia is not None:
            self._ia.stop()
            self._ia.destroy()
            self._ia = None
        if self._h is not None:
            self._h.reset()
            self._h = None
