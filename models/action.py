"""What a policy returns: a primitive and two planar poses in network pixels.

A pixel pose is ``(u, v, h)``: column, row (net px, 256 x 192 view) and the rotation index h with
theta = 2*pi*h/20 measured clockwise on screen from image-up (perception/camera.py owns the conversion to world
poses). ``arms`` says which arm the reachability mask of each pose belongs to.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass
from typing import NamedTuple

from perception.camera import N_ROTATIONS


class Primitive(str, enum.Enum):
    FLING = "fling"
    FLING_TO_FOLD = "fling_to_fold"
    PICK_AND_PLACE = "pick_and_place"  # the reference's "pick-and-hold"
    DRAG = "drag"
    DONE = "sufficiently_smoothed"  # the reference's "done" / "ready-to-fold"


# Class order of the primitive head (reference: fling, fling-to-fold, pick-and-hold, drag, done).
PRIMITIVES: tuple[Primitive, ...] = (Primitive.FLING, Primitive.FLING_TO_FOLD, Primitive.PICK_AND_PLACE,
                                     Primitive.DRAG, Primitive.DONE)
# The decoders each learned primitive reads (pose 1 map, pose 2 map); drag uses the fling-to-fold maps (reference).
PRIMITIVE_DECODERS: dict[Primitive, tuple[str, str]] = {
    Primitive.FLING: ("fling", "fling"),
    Primitive.FLING_TO_FOLD: ("f2f_sleeve", "f2f_bottom"),
    Primitive.PICK_AND_PLACE: ("pick", "place"),
    Primitive.DRAG: ("f2f_sleeve", "f2f_bottom"),
}
# Non-maximum radius (net px) of the max-value-map baseline: fling-like primitives vs the others.
WIDE_PRIMITIVES = (Primitive.FLING, Primitive.FLING_TO_FOLD, Primitive.DRAG)


def primitive_from_name(name: str) -> Primitive:
    for p in Primitive:
        if name in (p.value, p.name.lower()):
            return p
    raise ValueError(f"unknown primitive {name!r}; valid: {', '.join(p.value for p in Primitive)}")


class PixelPose(NamedTuple):
    u: float  # column, net px
    v: float  # row, net px
    h: int  # rotation index 0..N_ROTATIONS-1

    @property
    def theta(self) -> float:
        """Image angle (rad, clockwise from image-up) in [0, 2*pi)."""
        return 2 * math.pi * self.h / N_ROTATIONS


@dataclass(frozen=True)
class Action:
    primitive: Primitive
    pose1: PixelPose | None  # None for DONE
    pose2: PixelPose | None
    score: float  # pair value Q in [0, 1]; for DONE the head's probability
    arms: tuple[str, str] = ("left", "right")  # arm of pose1, arm of pose2
    rank: int = 0  # 0 = the policy's first choice, 1 = next best, ...
    source: str = ""  # what proposed it, for logs and recordings (e.g. "corners:short", a short edge's two corners)
