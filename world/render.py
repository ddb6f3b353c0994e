"""A numpy z-buffer rasteriser for the overhead RGB-D camera (and any other pinhole view).

Scene: triangle meshes (the cloth; boxes become 12-triangle meshes), analytic capsules (the robot) and one analytic
horizontal plane (the mattress). Output :class:`Frame`: ``gray`` uint8 (H, W) with two-sided Lambert shading and the
PhoXi-like gamma, ``depth_m`` float32 optical-axis depth (0 = no return) and ``ids`` int16 (which object:
:data:`ID_MATTRESS`, :data:`ID_CLOTH`, :data:`ID_ROBOT`, :data:`ID_NONE`).

Method (world/render_raster.py): project the vertices; test the pixel centres of every triangle's screen box with
affine barycentrics, boxes grouped by block size so each test is one broadcast; depth is perspective-correct (1/z is
affine in screen space). Capsules are ray-cast exactly over per-row spans that bound their silhouette. The nearest
candidate per pixel wins (``np.minimum.at`` z-buffer), so overlapping layers are each counted once (no even-odd
cancellation). Shading interpolates per-vertex intensities ``albedo * (ambient + (1 - ambient) * |n . l|)``
perspective-correctly; the light is directional, by default 25 degrees off the optical axis (the PhoXi's projector
sits beside its camera), so the two flanks of a wrinkle differ. No clipping: triangles with a vertex nearer than
``near_m`` are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from world.render_raster import capsule_hits, triangle_candidates
from world.types import MATTRESS_TOP_Z_M, PHOXI_T_WORLD_CAMERA, CameraIntrinsics, Observation, network_intrinsics

ID_NONE, ID_MATTRESS, ID_CLOTH, ID_ROBOT = -1, 0, 1, 2


@dataclass(frozen=True)
class TriMesh:
    """A triangle mesh in the world frame. ``normals`` (N, 3) per vertex; None = area-weighted face normals."""

    nodes: np.ndarray  # (N, 3) world, metres
    triangles: np.ndarray  # (F, 3) int node indices
    albedo: float = 0.85  # garments are bright (grey ~200+ after gamma)
    obj_id: int = ID_CLOTH
    normals: np.ndarray | None = None
    closed: bool = False  # a closed convex surface (a box): faces turned away from the camera are skipped


@dataclass(frozen=True)
class Capsule:
    """A segment p0-p1 (world, metres) swept by a sphere of ``radius_m``."""

    p0: np.ndarray  # (3,)
    p1: np.ndarray  # (3,)
    radius_m: float
    albedo: float = 0.5
    obj_id: int = ID_ROBOT


@dataclass(frozen=True)
class Box:
    """A box with its centre frame ``T_world_box`` (4, 4) and half extents (3,) in metres."""

    T_world_box: np.ndarray
    half_extents_m: np.ndarray
    albedo: float = 0.5
    obj_id: int = ID_ROBOT


@dataclass(frozen=True)
class Plane:
    """The infinite horizontal plane z = z_m (the mattress top); dark so that a threshold ~90 splits cloth from it."""

    z_m: float = MATTRESS_TOP_Z_M
    albedo: float = 0.08
    obj_id: int = ID_MATTRESS


@dataclass(frozen=True)
class Noise:
    """Optional sensor imperfections (all off by default). Same seed, same noise."""

    depth_sigma_m: float = 0.0  # Gaussian depth noise on valid pixels
    gray_sigma: float = 0.0  # Gaussian grey-level noise (0..255 scale), before quantisation
    dropout_prob: float = 0.0  # fraction of pixels whose depth is invalid (0), like PhoXi speckle holes
    seed: int | None = None


@dataclass(frozen=True)
class RenderParams:
    ambient: float = 0.15  # share of the intensity that does not depend on the surface slope
    gamma: float = 2.2  # gray = 255 * intensity^(1/gamma), as the PhoXi texture
    light_tilt_rad: float = 0.44  # light off the optical axis (towards image-up), so wrinkle flanks differ
    light_dir_world: tuple[float, float, float] | None = None  # towards the light; overrides light_tilt_rad
    near_m: float = 0.05  # triangles with a vertex nearer than this (optical-axis depth) are dropped


@dataclass(frozen=True)
class Frame:
    gray: np.ndarray  # (H, W) uint8
    depth_m: np.ndarray  # (H, W) float32, optical-axis depth, 0 = no return
    ids: np.ndarray  # (H, W) int16 object ids, ID_NONE where nothing was hit
    intrinsics: CameraIntrinsics
    T_world_camera: np.ndarray  # (4, 4)

    def to_observation(self, stamp_s: float) -> Observation:
        return Observation(self.gray, self.depth_m, self.intrinsics, self.T_world_camera, float(stamp_s))


_BOX_FACES = [(0, 1), (0, -1), (1, 1), (1, -1), (2, 1), (2, -1)]  # (axis, sign)


@lru_cache(maxsize=1)
def _box_template() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    corners, normals = [], []
    for axis, sign in _BOX_FACES:
        a, b = [k for k in range(3) if k != axis]
        for sa, sb in ((-1, -1), (1, -1), (1, 1), (-1, 1)):
            c = np.zeros(3)
            c[axis], c[a], c[b] = sign, sa, sb
            corners.append(c)
            normals.append(np.eye(3)[axis] * sign)
    q = 4 * np.arange(6)[:, None]
    return np.array(corners), np.array(normals), np.vstack([q + [0, 1, 2], q + [0, 2, 3]])


def box_meshes(boxes: list[Box]) -> list[TriMesh]:
    """Boxes as 24-vertex meshes (4 per face, so each face keeps its own normal)."""
    out = []
    corners, normals, tris = _box_template() if boxes else (None, None, None)
    for bx in boxes:
        T = np.asarray(bx.T_world_box, float)
        nodes = (corners * np.asarray(bx.half_extents_m, float)) @ T[:3, :3].T + T[:3, 3]
        out.append(TriMesh(nodes, tris, bx.albedo, bx.obj_id, normals @ T[:3, :3].T, closed=True))
    return out


def vertex_normals(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (N, 3)."""
    a, b, c = (nodes[triangles[:, k]] for k in range(3))
    fn = np.cross(b - a, c - a)
    idx = triangles.ravel()
    vn = np.stack([np.bincount(idx, np.repeat(fn[:, k], 3), len(nodes)) for k in range(3)], axis=1)
    return vn / np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-12)


_LUT_N = 4095


@lru_cache(maxsize=8)
def _gamma_lut(gamma: float, as_uint8: bool) -> np.ndarray:
    """255 * x^(1/gamma) on a 4096-step grid (a power per pixel costs more than the rest of the shading)."""
    lut = 255.0 * np.linspace(0.0, 1.0, _LUT_N + 1) ** (1.0 / gamma)
    return (lut + 0.5).astype(np.uint8) if as_uint8 else lut


class Renderer:
    """A pinhole camera (intrinsics + optical frame in the world) over a plane. Rays and plane depth are cached."""

    def __init__(self, intrinsics: CameraIntrinsics | None = None, T_world_camera: np.ndarray | None = None,
                 plane: Plane | None = Plane(), params: RenderParams = RenderParams()):
        self.K = intrinsics if intrinsics is not None else network_intrinsics()
        self.T = np.array(PHOXI_T_WORLD_CAMERA if T_world_camera is None else T_world_camera, dtype=float)
        self.plane, self.params = plane, params
        R, t = self.T[:3, :3], self.T[:3, 3]
        tilt = params.light_tilt_rad
        light = R @ [0.0, -np.sin(tilt), -np.cos(tilt)] if params.light_dir_world is None \
            else np.asarray(params.light_dir_world, float)
        self.light_world = light / np.linalg.norm(light)
        W, H = self.K.width, self.K.height
        self._plane_depth = np.full(H * W, np.inf)
        self._plane_intensity = 0.0
        self._plane_ids = np.full(H * W, ID_NONE, np.int16)
        if plane is not None:
            vv, uu = np.mgrid[0:H, 0:W]
            dz_world = R[2, 0] * (uu.ravel() - self.K.cx) / self.K.fx + R[2, 1] * (vv.ravel() - self.K.cy) / self.K.fy \
                + R[2, 2]  # world z change per metre of optical depth along each pixel's ray
            with np.errstate(divide="ignore", invalid="ignore"):
                depth = (plane.z_m - t[2]) / dz_world
            self._plane_depth = np.where(np.isfinite(depth) & (depth > params.near_m), depth, np.inf)
            self._plane_intensity = self._intensity(plane.albedo, np.array([[0.0, 0.0, 1.0]]))[0]
            self._plane_ids[np.isfinite(self._plane_depth)] = plane.obj_id
        self._plane_intensities = np.full(H * W, self._plane_intensity)

    def _intensity(self, albedo, normals_world: np.ndarray) -> np.ndarray:
        a = self.params.ambient
        return albedo * (a + (1.0 - a) * np.abs(normals_world @ self.light_world))

    def render(self, meshes: list[TriMesh] = (), capsules: list[Capsule] = (), boxes: list[Box] = (),
               noise: Noise | None = None) -> Frame:
        K, p, R, t = self.K, self.params, self.T[:3, :3], self.T[:3, 3]
        W, H = K.width, K.height
        zbuf = self._plane_depth.copy()
        intensity = self._plane_intensities.copy()
        ids = self._plane_ids.copy()
        tri_cands, caps = [], None
        parts = list(meshes) + box_meshes(list(boxes))
        if parts:
            nodes, tris, vint, tri_obj, n0 = [], [], [], [], 0
            for m in parts:
                x, f = np.asarray(m.nodes, float), np.asarray(m.triangles, np.int64)
                nrm = vertex_normals(x, f) if m.normals is None else np.asarray(m.normals, float)
                if m.closed:  # back faces of a closed convex surface are always hidden
                    f = f[((x[f[:, 0]] - t) * nrm[f[:, 0]]).sum(1) < 0]
                nodes.append(x), tris.append(f + n0), vint.append(self._intensity(m.albedo, nrm))
                tri_obj.append(np.full(len(f), m.obj_id, np.int16))
                n0 += len(x)
            x, f, vint, tri_obj = np.vstack(nodes), np.vstack(tris), np.concatenate(vint), np.concatenate(tri_obj)
            pc = (x - t) @ R
            f = f[(pc[f, 2] > p.near_m).all(axis=1)]
            with np.errstate(divide="ignore", invalid="ignore"):
                iz = 1.0 / pc[:, 2]
                u, v = K.fx * pc[:, 0] * iz + K.cx, K.fy * pc[:, 1] * iz + K.cy
            tri_cands = triangle_candidates(u, v, iz, f, W, H)
            fcols = [np.ascontiguousarray(f[:, i]) for i in range(3)]
            for pix, _, z, _, _ in tri_cands:
                np.minimum.at(zbuf, pix, z)
        if len(capsules):
            P0 = (np.array([c.p0 for c in capsules], float) - t) @ R
            P1 = (np.array([c.p1 for c in capsules], float) - t) @ R
            r = np.array([c.radius_m for c in capsules], float)
            caps = capsule_hits(P0, P1, r, K, W, H, p.near_m)
            np.minimum.at(zbuf, caps[0], caps[2])
        for pix, tri, z, la, lb in tri_cands:
            win = z == zbuf[pix]
            pix, tri, la, lb = pix[win], tri[win], la[win], lb[win]
            fa, fb, fc = fcols[0][tri], fcols[1][tri], fcols[2][tri]
            wa, wb, wc = la * iz[fa], lb * iz[fb], (1.0 - la - lb) * iz[fc]  # perspective-correct weights
            intensity[pix] = (wa * vint[fa] + wb * vint[fb] + wc * vint[fc]) / (wa + wb + wc)
            ids[pix] = tri_obj[tri]
        if caps is not None:
            pix, k, z, n_cam = caps
            win = z == zbuf[pix]
            albedo = np.array([c.albedo for c in capsules])[k[win]]
            intensity[pix[win]] = self._intensity(albedo, n_cam[win] @ R.T)
            ids[pix[win]] = np.array([c.obj_id for c in capsules], np.int16)[k[win]]
        return self._finish(zbuf, intensity, ids, noise)

    def _finish(self, zbuf, intensity, ids, noise: Noise | None) -> Frame:
        K, p = self.K, self.params
        valid = np.isfinite(zbuf)
        zbuf[~valid] = 0.0
        lut_index = np.minimum((intensity * _LUT_N + 0.5).astype(np.int32), _LUT_N)  # intensity >= 0 always
        if noise is None:
            gray = _gamma_lut(p.gamma, True)[lut_index]
        else:
            rng = np.random.default_rng(noise.seed)
            gray = _gamma_lut(p.gamma, False)[lut_index]
            if noise.gray_sigma > 0:
                gray = gray + rng.normal(0.0, noise.gray_sigma, gray.shape)
            if noise.depth_sigma_m > 0:
                zbuf = np.where(valid, zbuf + rng.normal(0.0, noise.depth_sigma_m, zbuf.shape), 0.0)
            if noise.dropout_prob > 0:
                zbuf[rng.random(zbuf.shape) < noise.dropout_prob] = 0.0
            gray = np.clip(gray + 0.5, 0, 255).astype(np.uint8)
        shape = (K.height, K.width)
        return Frame(gray.reshape(shape), zbuf.astype(np.float32).reshape(shape), ids.reshape(shape), K, self.T.copy())


@lru_cache(maxsize=1)
def _default_renderer() -> Renderer:
    return Renderer()


def render_overhead(meshes: list[TriMesh] = (), capsules: list[Capsule] = (), boxes: list[Box] = (),
                    noise: Noise | None = None) -> Frame:
    """Render with the reference PhoXi pose and the 256x192 network intrinsics over the mattress plane."""
    return _default_renderer().render(meshes, capsules, boxes, noise)
