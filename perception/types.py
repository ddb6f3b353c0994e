"""Small frozen result types of perception. Every image-space value is in network-view pixels (u right, v down)
unless a name says ``_full``; angles use the image-angle convention of :mod:`perception.camera` (clockwise from
image-up, push-in direction of the gripper)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

Point = tuple[float, float]


@dataclass(frozen=True, eq=False)
class Segmentation:
    """The garment mask of one frame.

    mask: bool (H, W). contour: (N, 2) float (u, v) of the outer boundary (closed, no repeat). area_px: mask pixels.
    centroid: (u, v) of the mask. bbox: (u0, v0, w, h) px, inclusive origin. ``empty`` when nothing was found.
    """

    mask: np.ndarray
    contour: np.ndarray
    area_px: int
    centroid: Point
    bbox: tuple[int, int, int, int]

    @property
    def empty(self) -> bool:
        return self.area_px == 0

    @property
    def shape(self) -> tuple[int, int]:
        return self.mask.shape  # type: ignore[return-value]


@dataclass(frozen=True)
class FoldLine:
    """A directed folding line from ``start`` to ``end``. The base (stays on the table) is on the side of
    n = rot90(end - start) = (-dv, du); the part on the other side -- to the LEFT of the direction of travel on
    screen -- is lifted and laid over the base (the reference's "right-hand rule")."""

    start: Point
    end: Point

    @property
    def direction(self) -> np.ndarray:  # (2,) unit
        d = np.subtract(self.end, self.start, dtype=float)
        return d / max(np.linalg.norm(d), 1e-12)

    @property
    def base_normal(self) -> np.ndarray:  # (2,) unit, points into the base side
        d = self.direction
        return np.array([-d[1], d[0]])

    def side(self, uv) -> np.ndarray:
        """Signed distance (px) of points (N, 2) from the line; > 0 on the base side, < 0 on the fold-on-top side."""
        return (np.asarray(uv, dtype=float) - np.asarray(self.start)) @ self.base_normal

    def mirror(self, uv) -> np.ndarray:
        """Reflect points (N, 2) across the (infinite) line."""
        p = np.asarray(uv, dtype=float)
        return p - 2.0 * self.side(p)[..., None] * self.base_normal

    def transformed(self, A: np.ndarray) -> "FoldLine":
        """The line under a (3, 3) homogeneous affine."""
        pts = np.array([self.start, self.end]) @ A[:2, :2].T + A[:2, 2]
        return FoldLine(tuple(map(float, pts[0])), tuple(map(float, pts[1])))


@dataclass(frozen=True)
class Alternative:
    """One way of folding: ordered lines plus optional grasp points (for a final fling)."""

    lines: tuple[FoldLine, ...]
    grasp_points: tuple[Point, ...] | None = None
    name: str = ""
    # Per line, its own fold settings as written (a YAML line ``{start, end, params}``; ``{}``: none), over the
    # instruction's ``params`` for that line only; checked by the skills (``skills.fold_settings``).
    # ``line_param_lines``: per line, key path -> YAML line. Empty tuples: no line has any.
    line_params: tuple[dict, ...] = ()
    line_param_lines: tuple[dict, ...] = ()

    def params_of_line(self, index: int) -> dict:
        """Line ``index``'s own fold settings as written ({} when it has none)."""
        return self.line_params[index] if index < len(self.line_params) else {}


@dataclass(frozen=True, eq=False)
class Instruction:
    """A fold instruction: a template mask (in its own pixel frame) and alternatives whose coordinates are in that
    frame. ``T_net_template`` (3, 3) maps template pixels to network pixels for a garment lying exactly as drawn."""

    name: str
    template: np.ndarray  # bool (Ht, Wt)
    alternatives: tuple[Alternative, ...]
    T_net_template: np.ndarray
    source: str = ""
    # The file's fold settings (YAML key ``params``), as written: fields of skills.instruction_fold's
    # InstructionFoldParams (``fold`` nested: the fold primitive's FoldParams), checked there
    # (``skills.instruction_fold.instruction_params``), where they are known. ``param_lines``: key path -> YAML line.
    params: dict = field(default_factory=dict)
    param_lines: dict = field(default_factory=dict)

    def template_net(self) -> np.ndarray:
        """The template mask resampled into the network view (bool (192, 256)); parts outside are cut off."""
        import cv2

        from world.types import NET_H, NET_W
        warped = cv2.warpAffine(self.template.astype(np.uint8) * 255, self.T_net_template[:2], (NET_W, NET_H),
                                flags=cv2.INTER_AREA)
        return warped > 127

    @property
    def flat_area_net_px(self) -> float:
        """Area of the flat garment in network pixels (the coverage denominator; not cut off at the image edge)."""
        return float(self.template.sum()) * abs(np.linalg.det(self.T_net_template[:2, :2]))


@dataclass(frozen=True, eq=False)
class Registration:
    """Template -> current mask. ``transform`` (3, 3) maps template pixels to network pixels (it includes
    ``T_net_template``); ``iou`` of the warped template with the mask; ``params`` the optimiser's parameters
    (tx, ty, rotation rad (clockwise on screen), log sx, log sy, shear)."""

    transform: np.ndarray
    iou: float
    params: tuple[float, ...] = ()
    evaluations: int = 0

    def apply(self, uv) -> np.ndarray:
        p = np.asarray(uv, dtype=float)
        return p @ self.transform[:2, :2].T + self.transform[:2, 2]


@dataclass(frozen=True)
class FoldPlan:
    """Picks/places for one fold (or move/drag). ``reason`` is "" when the plan is usable, else why not
    (e.g. "line_misses_garment"); then picks is empty. ``angles`` are the pick angles (image convention);
    ``place_angles`` default to the pick angles as in the reference."""

    picks: tuple[Point, ...] = ()
    places: tuple[Point, ...] = ()
    angles: tuple[float, ...] = ()
    single_arm: bool = False
    reason: str = ""
    place_angles: tuple[float, ...] = ()
    extra: dict = field(default_factory=dict, compare=False)

    @property
    def ok(self) -> bool:
        return self.reason == "" and len(self.picks) > 0
