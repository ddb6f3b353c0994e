"""The common grasp procedure (paper, section "Action Primitives"; code facts 3.2).

Approach above the pose, tilt about tool y so that one fingertip is below the other, push in toward the higher
fingertip (so the lower finger slides under the cloth edge), close, and re-check that cloth is held.

Paper vs code: the paper says 8 deg and 1 cm; the code that ran on the robot tilts 0.1 + 0.15 = 0.25 rad and
pushes 18 mm (README: "inwards angle 0.25 rad, inwards distance 0.018 m"). The defaults below are the code's,
because those are the values behind the paper's results; :data:`PAPER_GRASP` gives the paper's numbers.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from skills.geometry import PlanarPose, top_down, tool, wrap_angle
from skills.types import FULL_SPEED, HALF_SPEED, Speed


@dataclass(frozen=True)
class GraspParams:
    """Parameters of the common grasp (defaults: the reference code, used by fling, fling-to-fold and drag)."""

    approach_height_m: float = 0.04  # first stop above the pose (paper and code: 4 cm; pick-and-place: 6 cm)
    first_height_m: float = 0.003  # tilt waypoint this far above the surface point (drag/move: 4 mm)
    first_tilt_rad: float = 0.1  # tilt about tool y at the first waypoint
    push_in_m: float = 0.018  # slide toward the higher fingertip (paper: 0.01)
    push_height_m: float = 0.001  # the push waypoint is this much higher again (tool frame)
    push_tilt_rad: float = 0.15  # extra tilt while pushing; total 0.25 rad = 14.3 deg (paper: 8 deg)
    bunched_above_z_m: float = 0.05  # a surface higher than this counts as bunched cloth...
    bunched_depth_offset_m: float = 0.007  # ...and the gripper goes this much deeper (fling: 7 mm, pick-and-place 8)
    approach_speed: Speed = FULL_SPEED  # to the approach pose
    grasp_speed: Speed = HALF_SPEED  # tilt and push-in waypoints
    close_wait_s: float = 0.0  # settle after closing (pick-and-place 0.4 s, final fling 0.2 s)
    # the grasp takes every layer of a garment lying folded flat (fold, move: their grasps slide under a folded
    # edge and carry it whole), not only the top layer (fling, pick-and-place, drag: smoothing acts on one layer)
    all_layers: bool = False

    @property
    def total_tilt_rad(self) -> float:
        return self.first_tilt_rad + self.push_tilt_rad


PAPER_GRASP = GraspParams(first_tilt_rad=0.06, push_tilt_rad=np.deg2rad(8.0) - 0.06, push_in_m=0.01)
DRAG_GRASP = GraspParams(first_height_m=0.004, bunched_depth_offset_m=0.0)  # drag and move: no depth offset
MOVE_GRASP = replace(DRAG_GRASP, all_layers=True)  # a move carries a folded garment whole (the long fold's move)
PLACE_GRASP = GraspParams(approach_height_m=0.06, first_height_m=0.002, bunched_depth_offset_m=0.008,
                          close_wait_s=0.4, all_layers=True)  # the bimanual fold (pick_and_place)
HOLD_PICK_GRASP = replace(PLACE_GRASP, approach_height_m=0.04, first_height_m=0.003, push_tilt_rad=0.12,
                          all_layers=False)


def gripper_yaw(push_yaw: float) -> tuple[float, float]:
    """Yaw flip (reference ``optimize_angle_c``): returns (gripper tool-x yaw, sign).

    If |yaw| < pi/2 the gripper is turned by pi and sign = -1, so every gripper's tool x points toward the robot
    (world -x half-plane); the push direction ``sign * tool_x`` stays the requested ``push_yaw``.
    """
    yaw = wrap_angle(push_yaw)
    if abs(yaw) < np.pi / 2:
        return wrap_angle(yaw + np.pi), -1.0
    return yaw, 1.0


@dataclass(frozen=True)
class GraspWaypoints:
    """The three grasp poses of one arm (4x4, world) and the push sign."""

    approach: np.ndarray
    tilt: np.ndarray
    push: np.ndarray
    sign: float

    @property
    def above(self) -> np.ndarray:
        return self.approach


def grasp_waypoints(pose: PlanarPose, p: GraspParams = GraspParams()) -> GraspWaypoints:
    """Approach, tilt and push-in poses for grasping at ``pose`` (yaw = push-in direction)."""
    yaw, sign = gripper_yaw(pose.yaw)
    T = top_down(pose.x, pose.y, pose.z, yaw)
    offset = p.bunched_depth_offset_m if pose.z > p.bunched_above_z_m else 0.0
    approach = tool(T, z=-p.approach_height_m)
    tilt = tool(T, z=-p.first_height_m + offset, b=sign * p.first_tilt_rad)
    push = tool(tilt, x=sign * p.push_in_m, z=-p.push_height_m + offset, b=sign * p.push_tilt_rad)
    return GraspWaypoints(approach, tilt, push, sign)


def held_place(pick: PlanarPose, place: PlanarPose, g: GraspWaypoints, compensate: bool = True) -> PlanarPose:
    """Where the TCP must carry the cloth so the cloth point that lay at ``pick`` lands on ``place``.

    The gripper holds the cloth at the end of its push-in, ``push_in_m`` past the pick; the reference carried that
    point to the place, so the garment landed 18 mm beyond it. With ``compensate`` the TCP goal is shifted by the
    same offset (place + (grasp TCP - pick)) and the pick point itself lands on the place.
    """
    if not compensate:
        return place
    d = g.push[:2, 3] - pick.xy
    return place.moved(float(d[0]), float(d[1]))


def mirrored_held_place(pick: PlanarPose, place: PlanarPose, g: GraspWaypoints) -> PlanarPose:
    """For a fold (``place`` = ``pick`` mirrored across the folding line): where the TCP must carry the cloth so
    that every point of the lifted part lands on its mirror image.

    The gripper holds the cloth point ``pick + d`` (d: the push-in offset, pointing into the garment); its mirror is
    ``place + reflect(d)``, with the reflection across the line, whose normal is along ``place - pick``. Carrying
    the TCP to ``place + d`` instead (the translation rule of :func:`held_place`) would lay the folded edge ``2 |d|``
    beyond the line's mirror image (3.6 cm at the 18 mm push-in).
    """
    d = g.push[:2, 3] - pick.xy
    n = place.xy - pick.xy
    norm = float(np.linalg.norm(n))
    if norm < 1e-9:
        return place.moved(float(d[0]), float(d[1]))
    n = n / norm
    r = d - 2.0 * float(d @ n) * n
    return place.moved(float(r[0]), float(r[1]))


def above(T: np.ndarray, height_m: float) -> np.ndarray:
    """``T`` raised by ``height_m`` in the world frame, tool made vertical again (a = pi, b = 0, same yaw)."""
    yaw = float(np.arctan2(T[1, 0], T[0, 0]))
    return top_down(T[0, 3], T[1, 3], T[2, 3] + height_m, yaw)
