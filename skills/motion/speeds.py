"""Named speeds and the joint limits used for timing.

TCP speeds are the SpeedFolding reference's (linear m/s, angular rad/s) pairs (manipulation/experiment.py). Joint
velocity limits are the URDF's (ABB axis speeds: 180 deg/s axes 1, 2, 7, 3; 400 deg/s axes 4, 5, 6).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Speed:
    """A TCP speed limit applied to every moving TCP of a segment."""

    linear_mps: float  # TCP translation speed limit
    angular_radps: float  # TCP rotation speed limit
    name: str = ""


FULL_SPEED = Speed(0.6, 1.2 * math.pi, "full")  # free-space approach / retreat
HALF_SPEED = Speed(0.12, 0.24 * math.pi, "half")  # the last centimetres of a grasp
FLING_SPEED = Speed(1.0, 1.0 * math.pi, "fling")  # the fling stroke
DRAG_SPEED = Speed(0.1, 0.2 * math.pi, "drag")  # dragging the garment over the mattress
STRETCH_SPEED = Speed(0.06, 0.1 * math.pi, "stretch")  # stretching a held garment
MOVE_CLOTH_SPEED = Speed(0.22, 0.3 * math.pi, "move_cloth")  # carrying a garment
SPEEDS = {s.name: s for s in (FULL_SPEED, HALF_SPEED, FLING_SPEED, DRAG_SPEED, STRETCH_SPEED, MOVE_CLOTH_SPEED)}

# Joint accelerations (rad/s^2, physical order per arm). No source publishes YuMi acceleration limits (MoveIt's yaml
# has none). Our choice: reach full axis speed in ~0.3 s on axes 1, 2, 7, 3 (10 rad/s^2) and ~0.35 s on the light
# wrist axes 4, 5, 6 (20 rad/s^2); with ~0.5 m lever arms that allows ~5 m/s^2 at the TCP, enough for a 1 m/s fling
# within 10 cm.
ACCEL_LIMITS_ARM = np.array([10.0, 10.0, 10.0, 10.0, 20.0, 20.0, 20.0])
ACCEL_LIMITS = np.r_[ACCEL_LIMITS_ARM, ACCEL_LIMITS_ARM]  # (14,)
# TOPP-RA meets its constraints at grid points only (~2 % overshoot between them at 250 Hz samples): time with this
# fraction of every limit, check against 1.0 x.
TIMING_SAFETY = 0.97
# Accelerations overshoot more between grid points (up to ~8 % at 0.97 on our primitives): time them with 0.85 x.
# The limit check does not test accelerations (they are our choice, not ABB data); the tests keep them <= 1.0 x.
ACCEL_TIMING_SAFETY = 0.85
