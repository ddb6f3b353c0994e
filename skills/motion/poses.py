"""TCP pose helpers shared by the primitives and the reachability masks (reference §3.2 grasp procedure).

A planar grasp ``(x, y, z, yaw)``: the TCP at the table point, tool z pointing down, tool x (the finger-opening axis)
along the push-in direction ``yaw``. The reference flips every grasp with |yaw| < pi/2 by pi about tool z (so tool x
points toward the robot) and compensates with ``sign = -1`` on the tilt and the push, so the physical push-in
direction stays ``yaw``.
"""

from __future__ import annotations

import math

import numpy as np

GRASP_TILT_FIRST_RAD = 0.1  # first tilt about tool y
GRASP_TILT_PUSH_RAD = 0.15  # added while pushing in (total 0.25 rad)
GRASP_PUSH_M = 0.018  # push-in distance along tool x
GRASP_ABOVE_M = 0.003  # the first tilted pose is 3 mm above the surface point
GRASP_PUSH_RAISE_M = 0.001
APPROACH_HEIGHT_M = 0.04


def rot_x(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def transform(R: np.ndarray | None = None, t=(0.0, 0.0, 0.0)) -> np.ndarray:
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    T[:3, 3] = t
    return T


def planar_pose(x: float, y: float, z: float, yaw: float) -> np.ndarray:
    """TCP at (x, y, z), tool z down, tool x along ``yaw``."""
    return transform(rot_z(yaw) @ np.diag([1.0, -1.0, -1.0]), (x, y, z))


def flip_yaw(yaw: float) -> tuple[float, float]:
    """The reference's flip: (yaw', sign) with |yaw'| >= pi/2; sign = -1 when flipped."""
    yaw = math.atan2(math.sin(yaw), math.cos(yaw))
    if abs(yaw) < math.pi / 2:
        return math.atan2(math.sin(yaw + math.pi), math.cos(yaw + math.pi)), -1.0
    return yaw, 1.0


def grasp_sequence(x: float, y: float, z: float, yaw: float) -> dict[str, np.ndarray]:
    """The reference's grasp poses for a pick at (x, y, z) pushing in along ``yaw``.

    Returns {"approach", "tilt", "grasp"}: 4 cm above; 3 mm above tilted 0.1 rad; pushed 18 mm along the push-in
    direction, tilted 0.25 rad in total (the pose where the gripper closes).
    """
    yaw_f, sign = flip_yaw(yaw)
    pick = planar_pose(x, y, z, yaw_f)
    approach = pick @ transform(t=(0.0, 0.0, -APPROACH_HEIGHT_M))
    tilt = pick @ transform(rot_y(sign * GRASP_TILT_FIRST_RAD), (0.0, 0.0, -GRASP_ABOVE_M))
    grasp = tilt @ transform(rot_y(sign * GRASP_TILT_PUSH_RAD), (sign * GRASP_PUSH_M, 0.0, -GRASP_PUSH_RAISE_M))
    return {"approach": approach, "tilt": tilt, "grasp": grasp}


def lifted(T: np.ndarray, dz_m: float) -> np.ndarray:
    """``T`` moved by ``dz_m`` along world z."""
    out = np.array(T, dtype=float)
    out[2, 3] += dz_m
    return out
