"""Camera calibration (T_world_camera + full-frame intrinsics) from a YAML file; the reference's PhoXi calibration
ships as ``world/yumi_hw/phoxi_calibration.yaml``."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import yaml

from world.types import CameraIntrinsics, network_intrinsics
from world.yumi_hw.errors import ConfigError

PHOXI_CALIBRATION = Path(__file__).resolve().parent / "phoxi_calibration.yaml"
_INTRINSIC_KEYS = ("fx", "fy", "cx", "cy", "width", "height")


@dataclass(frozen=True)
class Calibration:
    T_world_camera: np.ndarray  # (4, 4) camera optical frame in the world frame
    full: CameraIntrinsics  # the camera's full frame
    path: str = ""

    @property
    def network(self) -> CameraIntrinsics:
        """Intrinsics of the 256x192 network view."""
        return network_intrinsics(self.full)


def load_calibration(path: str | Path = PHOXI_CALIBRATION) -> Calibration:
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as e:
        raise ConfigError(path, "<file>", f"cannot read calibration: {e.strerror}") from None
    except yaml.YAMLError as e:
        raise ConfigError(path, "<syntax>", str(e)) from None
    if not isinstance(data, dict) or set(data) != {"T_world_camera", "intrinsics"}:
        raise ConfigError(path, "<top level>", "expected exactly the keys T_world_camera, intrinsics")
    try:
        T = np.array(data["T_world_camera"], dtype=float)
    except (TypeError, ValueError):
        raise ConfigError(path, "T_world_camera", "expected 4 rows of 4 numbers") from None
    if T.shape != (4, 4) or not np.allclose(T[3], [0, 0, 0, 1]):
        raise ConfigError(path, "T_world_camera", f"expected a 4x4 homogeneous transform, got shape {T.shape}")
    R = T[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-3) or np.linalg.det(R) < 0:
        raise ConfigError(path, "T_world_camera", "rotation part is not a rotation (orthonormal, det +1)")
    intr = data["intrinsics"]
    if not isinstance(intr, dict) or set(intr) != set(_INTRINSIC_KEYS):
        raise ConfigError(path, "intrinsics", f"expected exactly the keys {', '.join(_INTRINSIC_KEYS)}")
    for k in _INTRINSIC_KEYS:
        v = intr[k]
        if isinstance(v, bool) or not isinstance(v, (int, float)) or v <= 0:
            raise ConfigError(path, f"intrinsics.{k}", f"expected a positive number, got {v!r}")
    full = CameraIntrinsics(float(intr["fx"]), float(intr["fy"]), float(intr["cx"]), float(intr["cy"]),
                            int(intr["width"]), int(intr["height"]))
    return Calibration(T, full, str(path))
