"""Pose algebra for the primitives: 4x4 homogeneous transforms in the world (YuMi body) frame.

The reference's convention (code facts section 0): ``transform(x, y, z, a, b, c)`` is a translation plus
R = Rz(c) @ Ry(b) @ Rx(a) (static xyz Euler angles). Post-multiplying an offset (``pose @ transform(...)``) applies it
in the tool frame; pre-multiplying applies it in the world frame. A top-down grasp pose is (a = pi, b = 0, c = yaw):
tool z points down, tool x (the finger-opening / push-in axis) points at world yaw ``c``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from world.types import MATTRESS_TOP_Z_M


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(b: float) -> np.ndarray:
    c, s = np.cos(b), np.sin(b)
    return np.array([[c, 0, s], [0, 1.0, 0], [-s, 0, c]])


def rot_z(c_: float) -> np.ndarray:
    c, s = np.cos(c_), np.sin(c_)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1.0]])


def transform(x: float = 0.0, y: float = 0.0, z: float = 0.0, a: float = 0.0, b: float = 0.0,
              c: float = 0.0) -> np.ndarray:
    """(4, 4) translation (metres) plus R = Rz(c) Ry(b) Rx(a) (radians)."""
    T = np.eye(4)
    T[:3, :3] = rot_z(c) @ rot_y(b) @ rot_x(a)
    T[:3, 3] = (x, y, z)
    return T


def top_down(x: float, y: float, z: float, yaw: float, b: float = 0.0) -> np.ndarray:
    """Gripper pose with tool z down (a = pi), pitch ``b`` and tool x at world yaw ``yaw``."""
    return transform(x, y, z, np.pi, b, yaw)


def tool(T: np.ndarray, **offset: float) -> np.ndarray:
    """``T`` offset in its own (tool) frame: ``T @ transform(**offset)``."""
    return T @ transform(**offset)


def world_shift(T: np.ndarray, dx: float = 0.0, dy: float = 0.0, dz: float = 0.0) -> np.ndarray:
    """``T`` translated in the world frame."""
    out = T.copy()
    out[:3, 3] += (dx, dy, dz)
    return out


def wrap_angle(a: float) -> float:
    """Angle wrapped to (-pi, pi]."""
    w = float(np.mod(a + np.pi, 2 * np.pi) - np.pi)
    return np.pi if w == -np.pi else w


def fingertip_offsets_z(T: np.ndarray, half_opening_m: float = 0.0125) -> tuple[float, float]:
    """World z of the +tool-x and -tool-x fingertips relative to the TCP (used to check the grasp tilt)."""
    x_axis = T[:3, 0]
    return float(half_opening_m * x_axis[2]), float(-half_opening_m * x_axis[2])


@dataclass(frozen=True)
class PlanarPose:
    """A planar grasp pose on the table: point (x, y) and the world yaw of the gripper's push-in direction.

    ``z`` is the cloth surface height at the point (from depth); it defaults to the mattress top plus 5 mm.
    """

    x: float
    y: float
    yaw: float
    z: float = MATTRESS_TOP_Z_M + 0.005

    @property
    def xy(self) -> np.ndarray:  # (2,)
        return np.array([self.x, self.y])

    def to_transform(self) -> np.ndarray:
        """Top-down TCP pose at the point with tool x along ``yaw``."""
        return top_down(self.x, self.y, self.z, self.yaw)

    def moved(self, dx: float = 0.0, dy: float = 0.0, yaw: float | None = None) -> "PlanarPose":
        return PlanarPose(self.x + dx, self.y + dy, self.yaw if yaw is None else yaw, self.z)


def as_planar(p) -> "PlanarPose":
    """A PlanarPose from a PlanarPose or an (x, y, yaw[, z]) sequence."""
    if isinstance(p, PlanarPose):
        return p
    vals = [float(v) for v in p]
    if len(vals) not in (3, 4):
        raise ValueError(f"a planar pose is (x, y, yaw[, z]), got {len(vals)} values")
    return PlanarPose(*vals)


def arc(T0: np.ndarray, T1: np.ndarray, apex_m: float, n: int = 3) -> list[np.ndarray]:
    """``n`` interior poses on a half-sine arc from T0 to T1 (positions lerped, raised by apex_m * sin(pi s)),
    orientation of T1. Used to carry a folded part over the garment instead of sliding it."""
    out = []
    for k in range(1, n + 1):
        s = k / (n + 1)
        T = T1.copy()
        T[:3, 3] = (1 - s) * T0[:3, 3] + s * T1[:3, 3]
        T[2, 3] += apex_m * np.sin(np.pi * s)
        out.append(T)
    return out
