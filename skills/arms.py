"""Which arm takes which pose, the workspace box and the crossed-arms test (code facts 3.3).

The reference's extra reachability rolls (``optimize_angle_a_for_reachability``: rotations about tool x tuned to
TracIK on the real YuMi) are not reproduced: our IK (PlaCo) searches the redundant joint itself, and a pose it
cannot reach is reported as ``unreachable`` so the caller takes the next candidate.
"""

from __future__ import annotations

import numpy as np

from skills.errors import SkillFailure
from skills.geometry import PlanarPose
from skills.types import Reason
from world.types import WORKSPACE_M

LEFT_BASE_XY = np.array([0.05, 0.64])  # reference robot_model.py LEFT_BASE (x, y); z = 0.40 is irrelevant here
RIGHT_BASE_XY = np.array([0.05, -0.64])


def assign_to_arm(p1: PlanarPose, p2: PlanarPose) -> tuple[PlanarPose, PlanarPose, bool]:
    """(left, right, swapped): the pairing with the smaller max shoulder distance wins; ties go to the swap."""
    keep = max(np.linalg.norm(p1.xy - LEFT_BASE_XY), np.linalg.norm(p2.xy - RIGHT_BASE_XY))
    swap = max(np.linalg.norm(p2.xy - LEFT_BASE_XY), np.linalg.norm(p1.xy - RIGHT_BASE_XY))
    if keep < swap:
        return p1, p2, False
    return p2, p1, True


def arm_for_point(p: PlanarPose) -> str:
    """A single-arm pose goes to the arm on its side (reference reset: right if y < 0)."""
    return "right" if p.y < 0 else "left"


def in_workspace(x: float, y: float, z: float) -> bool:
    (x0, x1), (y0, y1), (z0, z1) = WORKSPACE_M["x"], WORKSPACE_M["y"], WORKSPACE_M["z"]
    return x0 < x < x1 and y0 < y < y1 and z0 < z < z1


def require_in_workspace(name: str, p: PlanarPose) -> None:
    """Raise ``SkillFailure(unreachable)`` before anything moves if the pose is outside the TCP workspace box."""
    if not all(np.isfinite([p.x, p.y, p.z, p.yaw])):
        raise SkillFailure(Reason.UNREACHABLE, f"{name} is not finite: {p}", pose=p)
    if not in_workspace(p.x, p.y, max(p.z, WORKSPACE_M["z"][0] + 1e-3)):
        raise SkillFailure(Reason.UNREACHABLE,
                           f"{name} ({p.x:.3f}, {p.y:.3f}) m is outside the workspace x {WORKSPACE_M['x']}, "
                           f"y {WORKSPACE_M['y']}", pose=p)


def crossed(left: PlanarPose, right: PlanarPose, margin_m: float = 0.05) -> bool:
    """The reference's crossed-arms test: the left grasp is not at least ``margin_m`` left of the right one."""
    return left.y < right.y + margin_m
