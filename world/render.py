"""A numpy z-buffer rasteriser for the overhead RGB-D camera (and any other pinhole view).

Scene: triangle meshes (the cloth; boxes become 12-triangle meshes), analytic capsules (the robot) and one analytic
horizontal plane (the mattress). Output :class:`Frame`: ``gray`` uint8 (H, W) with two-sided Lambert shading and the
PhoXi-like gamma, ``depth_m`` float32 optical-axis depth (0 = no return) and ``ids`` int16 (which object:
:data:`ID_MATTRESS`, :data:`ID_CLOTH`, :data:`ID_ROBOT`, :data:`ID_NONE`).

Method: project the vertices; test the pixel centres of every triangle's screen box with affine barycentrics, boxes
grouped by power-of-two size so each test is one broadcast; depth is perspective-correct (1/z is affine in screen
space). Capsules are ray-cast exactly over their (split) screen boxes. The nearest candidate per pixel wins
(``np.minimum.at`` z-buffer), so overlapping layers are each counted once (no even-odd cancellation). Shading
interpolates per-vertex intensities ``albedo * (ambient + (1 - ambient) * |n . l|)`` perspective-correctly; the
light is directional, by default 25 degrees off the optical axis (the PhoXi's projector sits beside its camera), so
the two flanks of a wrinkle differ. No clipping: triangles with a vertex nearer than ``near_m`` are dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from world.types import MATTRESS_TOP_Z_M, PHOXI_T_WORLD_CAMERA, CameraIntrinsics, Observation, network_intrinsics

ID_NONE, ID_MATTRESS, ID_CLOTH, ID_ROBOT = -1, 0, 1, 2
_MAX_CANDIDATES = 3_000_000  # pixel tests per chunk; bounds memory when a triangle is huge (an exploded cloth)


@dataclass(frozen=True)
class TriMesh:
    """A triangle mesh in the world frame. ``normals`` (N, 3) per vertex; None = area-weighted face normals."""

    nodes: np.ndarray  # (N, 3) world, metres
    triangles: np.ndarray  # (F, 3) int node indices
    albedo: float = 0.85  # garments are bright (grey ~200+ after gamma)
    obj_id: int = ID_CLOTH
    normals: np.ndarray | None = None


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
        out.append(TriMesh(nodes, tris, bx.albedo, bx.obj_id, normals @ T[:3, :3].T))
    return out


def vertex_normals(nodes: np.ndarray, triangles: np.ndarray) -> np.ndarray:
    """Area-weighted unit vertex normals (N, 3)."""
    a, b, c = (nodes[triangles[:, k]] for k in range(3))
    fn = np.cross(b - a, c - a)
    vn = np.zeros_like(nodes, dtype=float)
    for k in range(3):
        np.add.at(vn, triangles[:, k], fn)
    return vn / np.maximum(np.linalg.norm(vn, axis=1, keepdims=True), 1e-12)


def _screen_boxes(umin, umax, vmin, vmax, W, H):
    """Pixel-centre boxes [u0, u0 + w) x [v0, v0 + h) clipped to the image; w or h <= 0 means empty."""
    u0, v0 = np.maximum(np.ceil(umin), 0), np.maximum(np.ceil(vmin), 0)
    u1, v1 = np.minimum(np.floor(umax), W - 1), np.minimum(np.floor(vmax), H - 1)
    bad = ~(np.isfinite(u0) & np.isfinite(v0) & np.isfinite(u1) & np.isfinite(v1))
    u0, v0, u1, v1 = (np.where(bad, 0, x) for x in (u0, v0, u1, v1))
    w, h = (u1 - u0 + 1).astype(np.int64), (v1 - v0 + 1).astype(np.int64)
    w[bad] = 0
    return u0.astype(np.int64), v0.astype(np.int64), w, h


def _blocks(w, h):
    """Group boxes by power-of-two block size. Yields (items (n,), du (1, 1, bw), dv (1, bh, 1)), with at most
    _MAX_CANDIDATES pixels per group, so every test below is a broadcast over (n, bh, bw) and needs no gathers."""
    lw = np.ceil(np.log2(np.maximum(w, 1))).astype(np.int64)
    lh = np.ceil(np.log2(np.maximum(h, 1))).astype(np.int64)
    key = np.where((w > 0) & (h > 0), lw * 64 + lh, -1)
    order = np.argsort(key, kind="stable")
    keys, starts = np.unique(key[order], return_index=True)
    bounds = list(starts) + [len(order)]
    for j, kk in enumerate(keys):
        if kk < 0:
            continue
        bw, bh = 1 << int(kk // 64), 1 << int(kk % 64)
        items = order[bounds[j]:bounds[j + 1]]
        step = max(1, _MAX_CANDIDATES // (bw * bh))
        du, dv = np.arange(bw, dtype=float)[None, None, :], np.arange(bh, dtype=float)[None, :, None]
        for i in range(0, len(items), step):
            yield items[i:i + step], du, dv


def _col(x, items):
    return x[items][:, None, None]


def _triangle_candidates(u, v, iz, tris, W, H):
    """Pixel centres inside each triangle. Returns a list of (pix, tri, depth, la, lb) chunks (flat arrays)."""
    ua, ub, uc = u[tris[:, 0]], u[tris[:, 1]], u[tris[:, 2]]
    va, vb, vc = v[tris[:, 0]], v[tris[:, 1]], v[tris[:, 2]]
    area2 = (ub - ua) * (vc - va) - (vb - va) * (uc - ua)
    u0, v0, w, h = _screen_boxes(np.minimum(np.minimum(ua, ub), uc), np.maximum(np.maximum(ua, ub), uc),
                                 np.minimum(np.minimum(va, vb), vc), np.maximum(np.maximum(va, vb), vc), W, H)
    w = np.where(np.abs(area2) > 1e-12, w, 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / area2
    # Affine barycentrics at the box origin and their steps per pixel: l_a = E_bc(p) / area2, l_b = E_ca(p) / area2.
    au, av, bu, bv = -(vc - vb) * inv, (uc - ub) * inv, -(va - vc) * inv, (ua - uc) * inv
    la0 = ((uc - ub) * (v0 - vb) - (vc - vb) * (u0 - ub)) * inv
    lb0 = ((ua - uc) * (v0 - vc) - (va - vc) * (u0 - uc)) * inv
    iza, izb, izc = iz[tris[:, 0]], iz[tris[:, 1]], iz[tris[:, 2]]
    izu, izv = au * (iza - izc) + bu * (izb - izc), av * (iza - izc) + bv * (izb - izc)  # 1/z is affine too
    iz0 = izc + la0 * (iza - izc) + lb0 * (izb - izc)
    out = []
    for it, du, dv in _blocks(w, h):
        la = _col(la0, it) + _col(au, it) * du + _col(av, it) * dv
        lb = _col(lb0, it) + _col(bu, it) * du + _col(bv, it) * dv
        inside = (la >= -1e-9) & (lb >= -1e-9) & (la + lb <= 1.0 + 1e-9) & (du < _col(w, it)) & (dv < _col(h, it))
        n, y, x = np.nonzero(inside)
        t = it[n]
        depth = 1.0 / (iz0[t] + izu[t] * x + izv[t] * y)
        out.append(((v0[t] + y) * W + u0[t] + x, t, depth, la[inside], lb[inside]))
    return out


def _split_capsules(P0, P1, r, K, max_pieces: int = 8):
    """Cut capsules into n equal pieces (their union is the capsule), n chosen to minimise the summed screen-box
    area, so a long slanted capsule is not tested over its whole bounding box. Camera frame; returns pieces + owner."""
    z = np.maximum(np.minimum(P0[:, 2], P1[:, 2]) - r, 1e-3)
    rho = K.fx * r / z  # screen radius bound (roughly)
    with np.errstate(divide="ignore", invalid="ignore"):
        lu = np.abs(K.fx * (P1[:, 0] / P1[:, 2] - P0[:, 0] / P0[:, 2]))
        lv = np.abs(K.fy * (P1[:, 1] / P1[:, 2] - P0[:, 1] / P0[:, 2]))
    n_try = np.arange(1, max_pieces + 1)[:, None]
    area = n_try * (np.nan_to_num(lu) / n_try + 2 * rho) * (np.nan_to_num(lv) / n_try + 2 * rho)
    n = 1 + np.argmin(area, axis=0)
    k = np.repeat(np.arange(len(r)), n)
    j = np.arange(n.sum()) - np.repeat(np.cumsum(n) - n, n)
    a, b = (j / n[k])[:, None], ((j + 1) / n[k])[:, None]
    return P0[k] + a * (P1 - P0)[k], P0[k] + b * (P1 - P0)[k], r[k], k


def _capsule_hits(P0, P1, r, K, W, H, near_m):
    """Analytic ray-capsule intersections in the camera frame. P0, P1: (C, 3), r: (C,).

    Returns pix, capsule index, optical-axis depth and unit normals (camera frame, (P, 3)) of every hit pixel.
    """
    P0, P1, r, owner = _split_capsules(P0, P1, r, K)
    cube = 2.0 * np.array(list(np.ndindex(2, 2, 2))) - 1.0  # (8, 3) corners of the unit cube
    corners = np.concatenate([P0[:, None] + r[:, None, None] * cube, P1[:, None] + r[:, None, None] * cube], axis=1)
    zc = corners[..., 2]
    ok = (zc > near_m).all(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        uc, vc = K.fx * corners[..., 0] / zc + K.cx, K.fy * corners[..., 1] / zc + K.cy
    u0, v0, w, h = _screen_boxes(uc.min(1), uc.max(1), vc.min(1), vc.max(1), W, H)
    ba = P1 - P0
    baba, bap0, p0p0 = (ba * ba).sum(1), (ba * P0).sum(1), (P0 * P0).sum(1)
    c_body = baba * p0p0 - bap0 ** 2 - r ** 2 * baba
    w = np.where(ok, w, 0)
    out = []
    for it, du, dv in _blocks(w, h):
        c = lambda x: _col(x, it)  # noqa: E731  per-piece value as an (n, 1, 1) column
        dx, dy = (c(u0) + du - K.cx) / K.fx, (c(v0) + dv - K.cy) / K.fy  # ray (dx, dy, 1) from the camera centre
        bb, bp = c(baba), c(bap0)
        dd = dx * dx + dy * dy + 1.0
        bard = dx * c(ba[:, 0]) + dy * c(ba[:, 1]) + c(ba[:, 2])
        qa = bb * dd - bard * bard
        qb = bp * bard - bb * (dx * c(P0[:, 0]) + dy * c(P0[:, 1]) + c(P0[:, 2]))
        disc = qb * qb - qa * c(c_body)
        with np.errstate(divide="ignore", invalid="ignore"):
            s_body = (-qb - np.sqrt(np.maximum(disc, 0.0))) / qa
        y = s_body * bard - bp  # axial coordinate (times |ba|) of the first hit on the infinite cylinder
        cand = (disc >= 0) & (du < c(w)) & (dv < c(h))
        body = (y > 0) & (y < bb) & (qa > 1e-15)
        for on_body in (True, False):
            n, yy, xx = np.nonzero(cand & body if on_body else cand & ~body)
            t = it[n]
            d = np.stack([(u0[t] + xx - K.cx) / K.fx, (v0[t] + yy - K.cy) / K.fy, np.ones(len(t))], axis=1)
            yt = y[n, yy, xx]
            if on_body:  # normal = hit point minus its nearest point on the axis
                st = s_body[n, yy, xx]
                centre = P0[t] + (yt / baba[t])[:, None] * ba[t]
            else:  # the cap nearest the cylinder hit: P1 when past the start, else P0
                centre = np.where((yt > 0)[:, None], P1[t], P0[t])
                sb = -(d * centre).sum(1)
                ddt = (d * d).sum(1)
                sdisc = sb * sb - ddt * ((centre * centre).sum(1) - r[t] ** 2)
                st = (-sb - np.sqrt(np.maximum(sdisc, 0.0))) / ddt
                st[sdisc < 0] = -1.0
            keep = st > near_m
            t, st, d, centre, xx, yy = t[keep], st[keep], d[keep], centre[keep], xx[keep], yy[keep]
            nrm = (st[:, None] * d - centre) / r[t][:, None]
            out.append(((v0[t] + yy) * W + u0[t] + xx, owner[t], st, nrm))
    if not out:
        return np.zeros(0, np.int64), np.zeros(0, np.int64), np.zeros(0), np.zeros((0, 3))
    return tuple(np.concatenate(x) for x in zip(*out))


_LUT_N = 4095


@lru_cache(maxsize=4)
def _gamma_lut(gamma: float) -> np.ndarray:
    """255 * x^(1/gamma) on a 4096-step grid (a power per pixel costs more than the rest of the shading)."""
    return 255.0 * np.linspace(0.0, 1.0, _LUT_N + 1) ** (1.0 / gamma)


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
        if plane is not None:
            vv, uu = np.mgrid[0:H, 0:W]
            dz_world = R[2, 0] * (uu.ravel() - self.K.cx) / self.K.fx + R[2, 1] * (vv.ravel() - self.K.cy) / self.K.fy \
                + R[2, 2]  # world z change per metre of optical depth along each pixel's ray
            with np.errstate(divide="ignore", invalid="ignore"):
                depth = (plane.z_m - t[2]) / dz_world
            self._plane_depth = np.where(np.isfinite(depth) & (depth > params.near_m), depth, np.inf)
            self._plane_intensity = self._intensity(plane.albedo, np.array([[0.0, 0.0, 1.0]]))[0]

    def _intensity(self, albedo, normals_world: np.ndarray) -> np.ndarray:
        a = self.params.ambient
        return albedo * (a + (1.0 - a) * np.abs(normals_world @ self.light_world))

    def render(self, meshes: list[TriMesh] = (), capsules: list[Capsule] = (), boxes: list[Box] = (),
               noise: Noise | None = None) -> Frame:
        K, p, R, t = self.K, self.params, self.T[:3, :3], self.T[:3, 3]
        W, H = K.width, K.height
        zbuf = self._plane_depth.copy()
        intensity = np.full(H * W, self._plane_intensity)
        ids = np.full(H * W, ID_NONE, np.int16)
        if self.plane is not None:
            ids[np.isfinite(zbuf)] = self.plane.obj_id
        tri_cands, caps = [], None
        parts = list(meshes) + box_meshes(list(boxes))
        if parts:
            nodes, tris, vint, tri_obj, n0 = [], [], [], [], 0
            for m in parts:
                x, f = np.asarray(m.nodes, float), np.asarray(m.triangles, np.int64)
                nrm = vertex_normals(x, f) if m.normals is None else np.asarray(m.normals, float)
                nodes.append(x), tris.append(f + n0), vint.append(self._intensity(m.albedo, nrm))
                tri_obj.append(np.full(len(f), m.obj_id, np.int16))
                n0 += len(x)
            x, f, vint, tri_obj = np.vstack(nodes), np.vstack(tris), np.concatenate(vint), np.concatenate(tri_obj)
            pc = (x - t) @ R
            f = f[(pc[f, 2] > p.near_m).all(axis=1)]
            with np.errstate(divide="ignore", invalid="ignore"):
                iz = 1.0 / pc[:, 2]
                u, v = K.fx * pc[:, 0] * iz + K.cx, K.fy * pc[:, 1] * iz + K.cy
            tri_cands = _triangle_candidates(u, v, iz, f, W, H)
            for pix, _, z, _, _ in tri_cands:
                np.minimum.at(zbuf, pix, z)
        if len(capsules):
            P0 = (np.array([c.p0 for c in capsules], float) - t) @ R
            P1 = (np.array([c.p1 for c in capsules], float) - t) @ R
            r = np.array([c.radius_m for c in capsules], float)
            caps = _capsule_hits(P0, P1, r, K, W, H, p.near_m)
            np.minimum.at(zbuf, caps[0], caps[2])
        for pix, tri, z, la, lb in tri_cands:
            win = z == zbuf[pix]
            pix, tri, la, lb = pix[win], tri[win], la[win], lb[win]
            fa, fb, fc = f[tri, 0], f[tri, 1], f[tri, 2]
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
        depth = np.where(valid, zbuf, 0.0)
        gray = _gamma_lut(p.gamma)[np.rint(np.clip(intensity, 0.0, 1.0) * _LUT_N).astype(np.int64)]
        if noise is not None:
            rng = np.random.default_rng(noise.seed)
            if noise.gray_sigma > 0:
                gray = gray + rng.normal(0.0, noise.gray_sigma, gray.shape)
            if noise.depth_sigma_m > 0:
                depth = np.where(valid, depth + rng.normal(0.0, noise.depth_sigma_m, depth.shape), 0.0)
            if noise.dropout_prob > 0:
                depth = np.where(rng.random(depth.shape) < noise.dropout_prob, 0.0, depth)
        gray = np.clip(gray + 0.5, 0, 255).astype(np.uint8)
        shape = (K.height, K.width)
        return Frame(gray.reshape(shape), depth.astype(np.float32).reshape(shape), ids.reshape(shape), K, self.T.copy())


@lru_cache(maxsize=1)
def _default_renderer() -> Renderer:
    return Renderer()


def render_overhead(meshes: list[TriMesh] = (), capsules: list[Capsule] = (), boxes: list[Box] = (),
                    noise: Noise | None = None) -> Frame:
    """Render with the reference PhoXi pose and the 256x192 network intrinsics over the mattress plane."""
    return _default_renderer().render(meshes, capsules, boxes, noise)
