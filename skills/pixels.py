"""Network-pixel poses -> planar world poses, through perception/camera.py (which owns the conversion).

A pixel pose is (u, v, h): column, row in the 256x192 view and rotation index h (theta = 2*pi*h/20, clockwise on
screen from image-up, the push-in direction). Anything with ``.u``, ``.v``, ``.h`` works (models.action.PixelPose).
"""

from __future__ import annotations

import numpy as np

from perception.camera import image_angle_to_world_yaw, pixel_to_table, pixel_to_world_with_depth, \
    rotation_index_to_angle
from skills.geometry import PlanarPose
from world.types import MATTRESS_TOP_Z_M, Observation


def surface_point(u: float, v: float, obs: Observation, window_px: int = 1) -> np.ndarray:
    """(3,) world point under pixel (u, v): the median valid depth in a (2w+1)^2 window, else the table plane."""
    H, W = obs.depth_m.shape
    iu, iv = int(np.clip(round(u), 0, W - 1)), int(np.clip(round(v), 0, H - 1))
    win = obs.depth_m[max(0, iv - window_px): iv + window_px + 1, max(0, iu - window_px): iu + window_px + 1]
    valid = win[win > 0]
    if len(valid):
        p = pixel_to_world_with_depth(np.array([[u, v]]), np.array([np.median(valid)]), obs.intrinsics,
                                      obs.T_world_camera)[0]
        if np.all(np.isfinite(p)):
            return p
    return pixel_to_table(np.array([[u, v]]), obs.intrinsics, obs.T_world_camera, MATTRESS_TOP_Z_M)[0]


def pose_from_pixel(u: float, v: float, h: int | None, obs: Observation, theta: float | None = None) -> PlanarPose:
    """PlanarPose at pixel (u, v) with the push-in direction of rotation index ``h`` (or image angle ``theta``)."""
    p = surface_point(u, v, obs)
    th = float(rotation_index_to_angle(h)) if theta is None else float(theta)
    yaw = float(image_angle_to_world_yaw(np.array([[u, v]]), th, obs.intrinsics, obs.T_world_camera,
                                         z_m=float(p[2]))[0])
    return PlanarPose(float(p[0]), float(p[1]), yaw, float(max(p[2], MATTRESS_TOP_Z_M)))


def pose_from_pixel_pose(pp, obs: Observation) -> PlanarPose:
    """Convert a ``models.action.PixelPose``-like object (u, v, h)."""
    return pose_from_pixel(pp.u, pp.v, int(pp.h), obs)


def xy_from_pixel(u: float, v: float, obs: Observation) -> tuple[float, float]:
    """World (x, y) on the table plane under pixel (u, v) (mask centres, targets)."""
    p = pixel_to_table(np.array([[u, v]]), obs.intrinsics, obs.T_world_camera, MATTRESS_TOP_Z_M)[0]
    return float(p[0]), float(p[1])


def world_centroid(seg, obs: Observation) -> tuple[float, float]:
    """World (x, y) centre of area of the garment's outline on the table plane: its contour deprojected, then the
    polygon's moments (``cv2.moments``). Not the deprojected image centroid, which the camera's tilt pulls toward the
    nearer side (by ~1.3 cm in y for a towel 8 cm off the middle)."""
    import cv2

    P = pixel_to_table(np.asarray(seg.contour, float), obs.intrinsics, obs.T_world_camera, MATTRESS_TOP_Z_M)[:, :2]
    m = cv2.moments(P.astype(np.float32))
    if abs(m["m00"]) < 1e-9:  # a degenerate outline: the mean of its points
        return float(P[:, 0].mean()), float(P[:, 1].mean())
    return float(m["m10"] / m["m00"]), float(m["m01"] / m["m00"])


def skill_action_from_pixels(action, obs: Observation):
    """The typed skill action for a policy's pixel action (``models.action.Action``: primitive, pose1, pose2).

    fling -> FlingAction; fling_to_fold -> FlingToFoldAction(sleeve = pose1, corner = pose2); drag -> DragAction
    with the mask centre from perception's segmentation; pick_and_place -> PickAndPlaceAction with perception's
    hold point (None when the heuristic finds no garment behind the pick).
    """
    from skills.drag import DragAction
    from skills.errors import UnknownSkillError
    from skills.fling import FlingAction
    from skills.fling_to_fold import FlingToFoldAction
    from skills.pick_and_place import PickAndPlaceAction

    prim = str(getattr(action.primitive, "value", action.primitive))
    p1, p2 = pose_from_pixel_pose(action.pose1, obs), pose_from_pixel_pose(action.pose2, obs)
    if prim == "fling":
        return FlingAction(p1, p2)
    if prim == "fling_to_fold":
        return FlingToFoldAction(p1, p2)
    if prim in ("drag", "pick_and_place"):
        from perception.segmentation import segment_observation

        seg = segment_observation(obs)
        if prim == "drag":
            return DragAction(p1, p2, xy_from_pixel(*seg.centroid, obs) if not seg.empty else (p1.x, p1.y))
        from perception.heuristics import hold_point

        hold = hold_point(seg, (action.pose1.u, action.pose1.v), (action.pose2.u, action.pose2.v))
        hp = None if hold.point is None else pose_from_pixel(*hold.point, None, obs, theta=hold.angle)
        return PickAndPlaceAction(p1, p2, hp)
    raise UnknownSkillError(prim, ("fling", "fling_to_fold", "drag", "pick_and_place"))


# Where both arms can pick and place for a fold with the tilted grasp (measured with our IK: the tool cannot tilt
# and push in nearer than x ~ 0.21 m, and does not reach beyond x ~ 0.58 m; skills.oracle.REACH_BOX_M), with 1 cm
# of margin. The authors' image quadrilateral (perception.folding.REACHABLE_QUAD_NET) is their robot's.
FOLD_REACH_BOX_M = ((0.22, 0.57), (-0.31, 0.31))
# A long fold (its line runs across the robot, so each hand carries its pick toward the robot on its own side of the
# body, the t-shirt's third line) reaches further: both arms grasp together, each on its side (|y| >= 0.07 m), from
# x 0.16 to 0.64 m (collision-aware IK, the tilted grasp pushing in toward the robot), and whole folds from a far pick
# at x <= 0.60 m to a near place at x >= 0.14 m plan (Fold.plan at y = +-0.07 m; 0.62 m does not). 1 cm of margin in
# front; the 0.50 m shirt's half needs 0.25 m of the 0.45 m band each way.
LONG_FOLD_REACH_BOX_M = ((0.15, 0.60), (-0.31, 0.31))


def fold_reach_quad(obs: Observation, box=FOLD_REACH_BOX_M) -> tuple:
    """``box`` ((x0, x1), (y0, y1), m; default ``FOLD_REACH_BOX_M``) on the mattress plane as an image quadrilateral
    (network px) for ``perception.folding.FoldParams.reachable_quad``."""
    from perception.camera import world_to_pixel

    (x0, x1), (y0, y1) = box
    corners = np.array([[x1, y1, MATTRESS_TOP_Z_M], [x1, y0, MATTRESS_TOP_Z_M], [x0, y0, MATTRESS_TOP_Z_M],
                        [x0, y1, MATTRESS_TOP_Z_M]])
    return tuple(map(tuple, world_to_pixel(corners, obs.intrinsics, obs.T_world_camera).tolist()))
