"""Grasp points of the 2-second fold from the registered template (facts 4.7), in network pixels.

The registered '2s' line (x = 629, top to bottom on the template) crosses the shirt near the shoulder (p1, where it
enters from its start) and at the hem (p2, where it exits). The left arm pinches p1 and later re-grasps at p2; the
right arm pinches the midpoint. The reference's gripper yaw is atan2(dy, dx)(p2 - p1) - pi/2 as a world yaw; in our
image-angle convention that is the direction from p2 toward p1 (image-up for the template line), i.e. tool x points
back along the line; its 2-second motion then moves along tool -x. ``sgn_right`` is the reference's roll sign.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from perception.camera import direction_to_image_angle
from perception.folding import line_contour_intersections
from perception.types import FoldLine, Point, Segmentation


@dataclass(frozen=True)
class TwoSecondGrasps:
    pick_left: Point | None = None  # p1: shoulder, where the line enters the garment
    regrasp_left: Point | None = None  # p2: hem, where it exits
    pick_right: Point | None = None  # midpoint of p1 and p2 (the reference pinches 26 mm beside it in the tool frame)
    angle: float = 0.0  # image angle of (p1 - p2): the reference's grasp yaw in our convention
    sgn_right: int = 1  # reference: -1 if its yaw > -1.1 rad, else +1
    reason: str = ""

    @property
    def ok(self) -> bool:
        return self.reason == ""


def two_second_grasps(seg: Segmentation, line: FoldLine) -> TwoSecondGrasps:
    """``line`` is the registered 2s fold line in network pixels."""
    if seg.empty:
        return TwoSecondGrasps(reason="empty_mask")
    ts = line_contour_intersections(seg.contour, line)
    if len(ts) < 2:
        return TwoSecondGrasps(reason="line_misses_garment")
    s, d = np.asarray(line.start), line.direction
    p1, p2 = s + ts[0] * d, s + ts[-1] * d
    angle = float(direction_to_image_angle(p1 - p2))
    yaw_ref = float(np.mod(np.pi - angle, 2 * np.pi) - np.pi)  # world yaw ~ -image angle, wrapped to (-pi, pi]
    return TwoSecondGrasps(tuple(map(float, p1)), tuple(map(float, p2)), tuple(map(float, (p1 + p2) / 2)), angle,
                           -1 if yaw_ref > -1.1 else 1)
