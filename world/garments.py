"""Procedural garment models: flat triangulated meshes with named keypoints and a flat template mask.

A garment is described by a frozen :class:`GarmentSpec` (sizes in metres, colour, cloth stiffness, mesh resolution)
and built into a :class:`GarmentModel`: flat node positions in the garment frame (x = the garment's width, to its
right; y = its height, towards the collar / the far edge; origin at the bounding-box centre), triangles, keypoints
(names -> node indices) and the outline polygon. :func:`get_garment` looks a variant up by name.

On the table the garment frame is placed by :class:`FlatPose`: garment y -> world +x (away from the robot, image up),
garment x -> world -y (image right), so the t-shirt's sleeves span the image's long side.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import lru_cache

import cv2
import numpy as np
import triangle

from world.errors import InvalidParameterError, UnknownNameError
from world.types import MATTRESS_TOP_Z_M, CameraIntrinsics


@dataclass(frozen=True)
class GarmentSpec:
    """One garment variant. Stiffness values are PyBullet mass-spring parameters (see pybullet_cloth.md §9)."""

    name: str
    kind: str  # "tshirt" | "towel"
    width_m: float  # towel: x extent; t-shirt: body width (the reference shirt's is ~0.39 m)
    length_m: float  # towel: y extent; t-shirt: hem to shoulder line
    sleeve_length_m: float = 0.14  # t-shirt: shoulder to cuff along the sleeve's top edge
    sleeve_opening_m: float = 0.13  # t-shirt: cuff width
    albedo: float = 0.85  # grey level of the cloth in [0, 1]; bright garment on a dark mattress
    mass_kg: float = 0.2  # 0.1-0.5 kg is stable at dt 1/500
    elastic_stiffness: float = 100.0  # 40 sags 2.6 %, 200 needs dt 1/1000, 400 explodes
    bending_stiffness: float = 0.4  # 0.01-0.5 crumple alike (0.4: drop coverage ~0.34, 0.1: ~0.29); 2.0 is stiff
    damping_stiffness: float = 0.01  # 0 explodes; >= 0.03 turns the cloth into a viscous sheet
    friction: float = 1.0  # 0.5 lets a folded layer drag the bottom one along
    max_triangle_area_m2: float = 8e-4  # t-shirt mesh resolution ('triangle' max area); ~250 nodes at 8e-4
    grid: tuple[int, int] = (20, 12)  # towel nodes along x, y

    def validate(self) -> None:
        checks = {
            "width_m": (0.1, 1.0), "length_m": (0.1, 1.0), "sleeve_length_m": (0.03, 0.4),
            "sleeve_opening_m": (0.05, 0.3), "albedo": (0.3, 1.0), "mass_kg": (0.05, 1.0),
            "elastic_stiffness": (10.0, 150.0), "bending_stiffness": (0.0, 2.0), "damping_stiffness": (0.005, 0.1),
            "friction": (0.1, 2.0), "max_triangle_area_m2": (1e-4, 3e-3),
        }
        for key, (lo, hi) in checks.items():
            v = getattr(self, key)
            if not (isinstance(v, (int, float)) and np.isfinite(v) and lo <= v <= hi):
                raise InvalidParameterError(f"garment.{key}", v, f"a number in [{lo}, {hi}]")
        if self.kind not in ("tshirt", "towel"):
            raise InvalidParameterError("garment.kind", self.kind, "one of: tshirt, towel")
        nx, ny = self.grid
        if not (4 <= nx <= 40 and 4 <= ny <= 40):
            raise InvalidParameterError("garment.grid", self.grid, "two ints in [4, 40] (towel nodes along x, y)")


GARMENTS: dict[str, GarmentSpec] = {
    "tshirt": GarmentSpec("tshirt", "tshirt", width_m=0.39, length_m=0.50),
    # unseen: larger, darker grey, stiffer in bending and softer in stretch
    "tshirt_unseen": GarmentSpec("tshirt_unseen", "tshirt", width_m=0.44, length_m=0.54, sleeve_length_m=0.16,
                                 sleeve_opening_m=0.14, albedo=0.62, mass_kg=0.26, elastic_stiffness=70.0,
                                 bending_stiffness=0.8, max_triangle_area_m2=9e-4),
    "towel": GarmentSpec("towel", "towel", width_m=0.50, length_m=0.30, albedo=0.9, bending_stiffness=0.2,
                         grid=(20, 12)),
}


def garment_names() -> tuple[str, ...]:
    return tuple(GARMENTS)


def get_spec(name: str, **overrides) -> GarmentSpec:
    """The registered spec ``name`` with field ``overrides`` (validated)."""
    if name not in GARMENTS:
        raise UnknownNameError("garment", name, garment_names())
    spec = GARMENTS[name]
    valid = {f for f in spec.__dataclass_fields__ if f not in ("name", "kind")}
    for k in overrides:
        if k not in valid:
            raise InvalidParameterError(f"garment.{k}", overrides[k], f"valid keys: {', '.join(sorted(valid))}")
    spec = replace(spec, **overrides)
    spec.validate()
    return spec


@dataclass(frozen=True)
class FlatPose:
    """Where the flat garment lies: garment origin at world (x, y) on the mattress, rotated by ``yaw_rad``."""

    x_m: float = 0.44
    y_m: float = 0.035
    yaw_rad: float = 0.0
    z_m: float = MATTRESS_TOP_Z_M

    def to_world(self, xy_garment: np.ndarray, lift_m: float = 0.0) -> np.ndarray:  # (N, 2) -> (N, 3)
        # garment y -> world +x, garment x -> world -y, then yaw about world z
        base = np.stack([xy_garment[:, 1], -xy_garment[:, 0]], axis=1)
        c, s = np.cos(self.yaw_rad), np.sin(self.yaw_rad)
        w = base @ np.array([[c, s], [-s, c]])
        return np.c_[w[:, 0] + self.x_m, w[:, 1] + self.y_m, np.full(len(w), self.z_m + lift_m)]


@dataclass(frozen=True)
class GarmentModel:
    """A flat triangulated garment. vertices_xy: (N, 2) garment frame; triangles: (F, 3); edges: (E, 2) unique."""

    spec: GarmentSpec
    vertices_xy: np.ndarray
    triangles: np.ndarray
    keypoints: dict[str, int]
    outline_xy: np.ndarray
    edges: np.ndarray = field(repr=False, default=None)

    @property
    def n_nodes(self) -> int:
        return len(self.vertices_xy)

    @property
    def area_m2(self) -> float:
        a, b, c = (self.vertices_xy[self.triangles[:, i]] for i in range(3))
        return float(0.5 * np.abs(np.cross(b - a, c - a)).sum())

    def flat_world(self, pose: FlatPose = FlatPose(), lift_m: float = 0.0) -> np.ndarray:  # (N, 3)
        return pose.to_world(self.vertices_xy, lift_m)

    def template_mask(self, K: CameraIntrinsics, T_world_camera: np.ndarray, pose: FlatPose = FlatPose(),
                      lift_m: float = 0.005) -> np.ndarray:
        """Bool (H, W) mask of the flat garment seen by the camera (filled triangle by triangle)."""
        uv = project(self.flat_world(pose, lift_m), K, T_world_camera)
        mask = np.zeros((K.height, K.width), np.uint8)
        pts = np.round((uv - 0.0) * 16).astype(np.int32)  # 4 fractional bits, pixel centres at integers
        for tri in self.triangles:
            cv2.fillConvexPoly(mask, pts[tri], 1, lineType=cv2.LINE_8, shift=4)
        return mask.astype(bool)


def project(p_world: np.ndarray, K: CameraIntrinsics, T_world_camera: np.ndarray) -> np.ndarray:
    """World points (N, 3) -> pixels (N, 2). (world/ imports nothing of the project; perception.camera owns the
    public conversions and the tests check this agrees with it.)"""
    p_cam = (np.asarray(p_world, float) - T_world_camera[:3, 3]) @ T_world_camera[:3, :3]
    return np.stack([K.fx * p_cam[:, 0] / p_cam[:, 2] + K.cx, K.fy * p_cam[:, 1] / p_cam[:, 2] + K.cy], axis=1)


def _edges(tris: np.ndarray) -> np.ndarray:
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    return np.unique(np.sort(e, axis=1), axis=0)


def _towel(spec: GarmentSpec) -> GarmentModel:
    nx, ny = spec.grid
    xs = np.linspace(-spec.width_m / 2, spec.width_m / 2, nx)
    ys = np.linspace(-spec.length_m / 2, spec.length_m / 2, ny)
    X, Y = np.meshgrid(xs, ys)  # node index = j * nx + i
    verts = np.stack([X.ravel(), Y.ravel()], axis=1)
    tris = []
    for j in range(ny - 1):
        for i in range(nx - 1):
            a, b, c, d = j * nx + i, j * nx + i + 1, (j + 1) * nx + i, (j + 1) * nx + i + 1
            tris += [(a, b, d), (a, d, c)] if (i + j) % 2 == 0 else [(a, b, c), (b, d, c)]  # alternating diagonals
    kp = {"corner_bottom_left": 0, "corner_bottom_right": nx - 1,
          "corner_top_left": (ny - 1) * nx, "corner_top_right": ny * nx - 1}
    w, h = spec.width_m / 2, spec.length_m / 2
    outline = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
    tris = np.array(tris, dtype=np.int64)
    return GarmentModel(spec, verts, tris, kp, outline, _edges(tris))


def tshirt_outline(spec: GarmentSpec) -> tuple[np.ndarray, dict[str, int]]:
    """Counter-clockwise outline (M, 2) of a flat single-layer t-shirt and the keypoints' outline indices."""
    w, top = spec.width_m / 2, spec.length_m / 2
    a = np.deg2rad(30.0)  # sleeve angle below horizontal
    d = np.array([np.cos(a), -np.sin(a)])  # along the sleeve, outwards (right sleeve)
    n = np.array([np.sin(a), np.cos(a)])  # across the sleeve, upwards
    shoulder = np.array([w, top - 0.015])
    cuff_top = shoulder + spec.sleeve_length_m * d
    cuff_bottom = cuff_top - spec.sleeve_opening_m * n
    armpit = np.array([w, cuff_bottom[1] + (w - cuff_bottom[0]) * np.tan(a) * 0.5 - 0.01])
    armpit[1] = min(armpit[1], top - 0.015 - 0.9 * spec.sleeve_opening_m)
    neck_w, neck_d = 0.07 * spec.width_m / 0.39, 0.065
    right = [
        ("bottom_right", [w, -top]), ("armpit_right", armpit), ("cuff_bottom_right", cuff_bottom),
        ("sleeve_right", (cuff_bottom + cuff_top) / 2), ("cuff_top_right", cuff_top), ("shoulder_right", shoulder),
        ("neck_right", [neck_w, top]), ("neck_mid_right", [0.6 * neck_w, top - 0.7 * neck_d]),
    ]
    pts, names = [[-w, -top]], ["bottom_left"]
    for nm, p in right:
        pts.append(p)
        names.append(nm)
    pts.append([0.0, top - neck_d])
    names.append("collar")
    for nm, p in reversed(right[1:]):  # mirror the right half (except the bottom corner) onto the left
        pts.append([-p[0], p[1]])
        names.append(nm.replace("right", "left"))
    pts = np.asarray(pts, dtype=float)
    return pts, {nm: i for i, nm in enumerate(names)}


_TSHIRT_KEYPOINTS = ("shoulder_left", "shoulder_right", "sleeve_left", "sleeve_right", "bottom_left", "bottom_right",
                     "collar")


def _tshirt(spec: GarmentSpec) -> GarmentModel:
    outline, names = tshirt_outline(spec)
    m = len(outline)
    segs = np.stack([np.arange(m), (np.arange(m) + 1) % m], axis=1)
    t = triangle.triangulate({"vertices": outline, "segments": segs}, f"pq28a{spec.max_triangle_area_m2:.6f}Q")
    verts, tris = np.asarray(t["vertices"], float), np.asarray(t["triangles"], np.int64)
    # 'p' keeps the input vertices first and in order, so outline index == node index
    if not np.allclose(verts[:m], outline):
        raise RuntimeError("triangle reordered the outline vertices")
    # orient every triangle counter-clockwise (consistent normals for shading)
    a, b, c = verts[tris[:, 0]], verts[tris[:, 1]], verts[tris[:, 2]]
    cw = np.cross(b - a, c - a) < 0
    tris[cw] = tris[cw][:, [0, 2, 1]]
    kp = {k: names[k] for k in _TSHIRT_KEYPOINTS}
    return GarmentModel(spec, verts, tris, kp, outline, _edges(tris))


@lru_cache(maxsize=32)
def build_model(spec: GarmentSpec) -> GarmentModel:
    spec.validate()
    return _towel(spec) if spec.kind == "towel" else _tshirt(spec)


def get_garment(name: str, **overrides) -> GarmentModel:
    """Build the garment variant ``name`` (``tshirt``, ``tshirt_unseen``, ``towel``) with optional spec overrides."""
    return build_model(get_spec(name, **overrides))
