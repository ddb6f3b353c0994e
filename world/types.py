"""Plain data types that cross the world boundary.

Conventions (see ARCHITECTURE.md):
- World frame = YuMi body frame (``base_link``): x forward, y to the robot's left, z up. Metres, radians, seconds.
- Joint vectors are 14 long: the left arm in *physical* order (ABB axes 1, 2, 7, 3, 4, 5, 6), then the right arm in
  the same order. :data:`JOINT_NAMES` gives the URDF names.
- Images are the network's 256x192 (W x H) overhead view; ``u`` = column, ``v`` = row.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np

ARMS = ("left", "right")
_PHYSICAL_AXES = (1, 2, 7, 3, 4, 5, 6)  # ABB axis numbers in physical order, body outwards
JOINT_NAMES: tuple[str, ...] = tuple(
    f"yumi_joint_{a}_{s}" for s in ("l", "r") for a in _PHYSICAL_AXES
)
TCP_FRAMES = {"left": "left_tcp", "right": "right_tcp"}
TOOL0_FRAMES = {"left": "left_tool0", "right": "right_tool0"}
GRIPPER_JOINTS = {"left": "gripper_l_joint", "right": "gripper_r_joint"}
GRIPPER_MAX_OPENING_M = 0.025  # per finger, URDF joint range 0..0.025 m

# SpeedFolding home states (rad, physical order) -- tool0 at (0.400, +-0.350, 0.365 / 0.3325), tool z down.
HOME_LEFT = (-0.5810662, -1.34913424, 0.73567095, 0.55716616, 1.56402364, 1.25265177, 0.0)
HOME_RIGHT = (0.64224786, -1.34920282, -0.82859683, 0.52531042, -1.64836569, 1.20916355, 0.0)
HOME_Q = np.array(HOME_LEFT + HOME_RIGHT)


def arm_slice(arm: str) -> slice:
    """Slice of a 14-vector that belongs to ``arm`` ("left" or "right")."""
    if arm == "left":
        return slice(0, 7)
    if arm == "right":
        return slice(7, 14)
    raise ValueError(f"unknown arm {arm!r}; valid: {ARMS}")


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of an image of ``width`` x ``height`` pixels (no distortion)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @property
    def K(self) -> np.ndarray:  # (3, 3)
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


# The reference PhoXi calibration (phoxi_to_world_bww.tf): camera optical frame in base_link.
PHOXI_T_WORLD_CAMERA = np.array(
    [
        [0.016783, -0.999855, -0.002891, 0.374278],
        [-0.987661, -0.017028, 0.155680, -0.089685],
        [-0.155706, 0.000243, -0.987803, 1.043344],
        [0.0, 0.0, 0.0, 1.0],
    ]
)
PHOXI_FULL = CameraIntrinsics(fx=1105.0, fy=1105.0, cx=516.0, cy=386.0, width=1032, height=772)
# The network view: full frame cropped to rows [0, 656), cols [145, 1020), resized to 256 x 192.
NET_CROP_ROWS = (0, 656)
NET_CROP_COLS = (145, 1020)
NET_W, NET_H = 256, 192


def network_intrinsics(full: CameraIntrinsics = PHOXI_FULL) -> CameraIntrinsics:
    """Intrinsics of the 256x192 network view made by cropping and resizing the full frame.

    cv2.resize maps pixel centres: u_net = (u_full - c0 + 0.5) * s - 0.5 with s = 256 / 875.
    """
    sx = NET_W / (NET_CROP_COLS[1] - NET_CROP_COLS[0])
    sy = NET_H / (NET_CROP_ROWS[1] - NET_CROP_ROWS[0])
    return CameraIntrinsics(
        fx=full.fx * sx,
        fy=full.fy * sy,
        cx=(full.cx - NET_CROP_COLS[0] + 0.5) * sx - 0.5,
        cy=(full.cy - NET_CROP_ROWS[0] + 0.5) * sy - 0.5,
        width=NET_W,
        height=NET_H,
    )


@dataclass(frozen=True)
class Observation:
    """One RGB-D frame in the network view.

    gray: uint8 (H, W), garment bright on a dark mattress. depth_m: float32 (H, W), metres along the optical axis,
    0 where invalid. ``stamp_s`` is robot time from the world's clock.
    """

    gray: np.ndarray
    depth_m: np.ndarray
    intrinsics: CameraIntrinsics
    T_world_camera: np.ndarray  # (4, 4) camera optical frame (z forward, x right, y down) in the world frame
    stamp_s: float


@dataclass(frozen=True)
class JointTrajectory:
    """A timed joint trajectory for both arms, sampled at the world's control rate.

    t_s: (T,) strictly increasing from 0. q: (T, 14) rad. qd: (T, 14) rad/s. ``checked_fingerprint`` is set by the
    motion layer's limit check; backends refuse a trajectory whose fingerprint is missing or does not match.
    """

    t_s: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    checked_fingerprint: str | None = None
    label: str = ""

    @property
    def duration_s(self) -> float:
        return float(self.t_s[-1]) if len(self.t_s) else 0.0

    def fingerprint(self) -> str:
        """Hash of the samples, so a trajectory edited after its limit check is detected."""
        h = hashlib.sha1()
        for a in (self.t_s, self.q, self.qd):
            h.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
        return h.hexdigest()

    @property
    def is_checked(self) -> bool:
        return self.checked_fingerprint is not None and self.checked_fingerprint == self.fingerprint()


@dataclass(frozen=True)
class ExecutionResult:
    """What a backend reports after executing a trajectory."""

    ok: bool
    reason: str = ""  # "" | "refused" | "collision" | "cloth_unstable" | "timeout" | "hardware"
    duration_s: float = 0.0  # robot time spent
    q_final: np.ndarray | None = None
    details: dict = field(default_factory=dict)


# The scene (the reference's table collision box has its top at z = -0.02; a sponge mattress lies on it; the
# garment grasp heights of the reference are z = 0.045-0.055, so the mattress top is at z = 0.04).
TABLE_TOP_Z_M = -0.02
MATTRESS_TOP_Z_M = 0.04  # the surface the garment lies on ("table plane" for pixel <-> world)
# TCP workspace box (reference `is_pose_within_workspace`): x, y, z ranges in metres.
WORKSPACE_M = {"x": (0.12, 0.68), "y": (-0.5, 0.5), "z": (0.035, 0.6)}
