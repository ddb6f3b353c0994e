"""Low-level rasterisation for world/render.py, all in the camera frame / pixel coordinates of one image.

``triangle_candidates``: pixel centres inside projected triangles, with affine barycentrics and perspective-correct
depth; boxes are grouped by block size so each group is one broadcast. ``capsule_hits``: exact ray-capsule
intersections over the capsules' screen boxes (a flat ragged pixel list). Both bound their memory per chunk.
"""

from __future__ import annotations

import numpy as np

_MAX_CANDIDATES = 3_000_000  # pixel tests per chunk; bounds memory when a triangle is huge (an exploded cloth)


def _screen_boxes(umin, umax, vmin, vmax, W, H):
    """Pixel-centre boxes [u0, u0 + w) x [v0, v0 + h) clipped to the image; w or h <= 0 means empty."""
    u0, v0 = np.maximum(np.ceil(umin), 0), np.maximum(np.ceil(vmin), 0)
    u1, v1 = np.minimum(np.floor(umax), W - 1), np.minimum(np.floor(vmax), H - 1)
    bad = ~(np.isfinite(u0) & np.isfinite(v0) & np.isfinite(u1) & np.isfinite(v1))
    u0, v0, u1, v1 = (np.where(bad, 0, x) for x in (u0, v0, u1, v1))
    w, h = (u1 - u0 + 1).astype(np.int64), (v1 - v0 + 1).astype(np.int64)
    w[bad] = 0
    return u0.astype(np.int64), v0.astype(np.int64), w, h


_BLOCK_SIDES = np.array([1, 2, 4, 6, 8, 12, 16, 24, 32, 48, 64, 96, 128, 192, 256, 384, 512])


def _blocks(w, h):
    """Group boxes by block size (sides 1, 2, 4, 6, 8, 12, 16, ...). Yields (items (n,), du (1, 1, bw),
    dv (1, bh, 1)) with at most _MAX_CANDIDATES pixels per group, so each test is one broadcast over (n, bh, bw)."""
    iw = np.searchsorted(_BLOCK_SIDES, np.minimum(w, _BLOCK_SIDES[-1]))
    ih = np.searchsorted(_BLOCK_SIDES, np.minimum(h, _BLOCK_SIDES[-1]))
    key = np.where((w > 0) & (h > 0), iw * 64 + ih, -1)
    order = np.argsort(key, kind="stable")
    keys, starts = np.unique(key[order], return_index=True)
    bounds = list(starts) + [len(order)]
    for j, kk in enumerate(keys):
        if kk < 0:
            continue
        bw, bh = int(_BLOCK_SIDES[kk // 64]), int(_BLOCK_SIDES[kk % 64])
        items = order[bounds[j]:bounds[j + 1]]
        step = max(1, _MAX_CANDIDATES // (bw * bh))
        du, dv = np.arange(bw, dtype=float)[None, None, :], np.arange(bh, dtype=float)[None, :, None]
        for i in range(0, len(items), step):
            yield items[i:i + step], du, dv


def _col(x, items):
    return x[items][:, None, None]


def triangle_candidates(u, v, iz, tris, W, H):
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
        inside = (la >= -1e-9) & (lb >= -1e-9) & (la + lb <= 1.0 + 1e-9)
        n, y, x = np.nonzero(inside)
        t = it[n]
        u_px, v_px = u0[t] + x, v0[t] + y
        ok = (u_px < W) & (v_px < H)  # a block can stick out of a box clipped at the image's right/bottom edge
        if not ok.all():
            n, y, x, t, u_px, v_px = n[ok], y[ok], x[ok], t[ok], u_px[ok], v_px[ok]
        depth = 1.0 / (iz0[t] + izu[t] * x + izv[t] * y)
        out.append((v_px * W + u_px, t, depth, la[n, y, x], lb[n, y, x]))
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


def _ragged(u0, v0, w, h):
    """Flat pixel list of boxes; rows are padded to a power of two so offsets come from bit operations."""
    sh = np.ceil(np.log2(np.maximum(w, 1))).astype(np.int64)
    counts = np.where((w > 0) & (h > 0), h << sh, 0)
    k = np.repeat(np.arange(len(w)), counts)
    local = np.arange(int(counts.sum())) - np.repeat(np.cumsum(counts) - counts, counts)
    s = sh[k]
    du = local & ((1 << s) - 1)
    keep = du < w[k]
    k, du, local, s = k[keep], du[keep], local[keep], s[keep]
    return k, du, local >> s

def capsule_hits(P0, P1, r, K, W, H, near_m):
    """Analytic ray-capsule intersections in the camera frame. P0, P1: (C, 3), r: (C,).

    Rays (dx, dy, 1) from the camera centre, so the ray parameter is the optical-axis depth. First the infinite
    cylinder (a quadratic); a hit beyond either end of the axis falls back to that end's sphere. Returns pix,
    capsule index, depth and unit normals (camera frame, (P, 3)) of every hit pixel.
    """
    P0, P1, r, owner = _split_capsules(P0, P1, r, K)
    cube = 2.0 * np.array(list(np.ndindex(2, 2, 2))) - 1.0
    corners = np.concatenate([P0[:, None] + r[:, None, None] * cube, P1[:, None] + r[:, None, None] * cube], axis=1)
    zc = corners[..., 2]
    ok = (zc > near_m).all(axis=1)
    with np.errstate(divide="ignore", invalid="ignore"):
        uc, vc = K.fx * corners[..., 0] / zc + K.cx, K.fy * corners[..., 1] / zc + K.cy
    u0, v0, w, h = _screen_boxes(uc.min(1), uc.max(1), vc.min(1), vc.max(1), W, H)
    w = np.where(ok, w, 0)
    k, du, dv = _ragged(u0, v0, w, h)
    ba = P1 - P0
    baba, bap0 = (ba * ba).sum(1), (ba * P0).sum(1)
    c_body = baba * (P0 * P0).sum(1) - bap0 ** 2 - r ** 2 * baba
    g = lambda a: np.take(a, k)  # noqa: E731  per-piece value for every candidate pixel
    dx = g((u0 - K.cx) / K.fx) + du * (1.0 / K.fx)
    dy = g((v0 - K.cy) / K.fy) + dv * (1.0 / K.fy)
    bard = dx * g(ba[:, 0].copy()) + dy * g(ba[:, 1].copy()) + g(ba[:, 2].copy())
    rdp0 = dx * g(P0[:, 0].copy()) + dy * g(P0[:, 1].copy()) + g(P0[:, 2].copy())
    dd = dx * dx + dy * dy + 1.0
    bb, bp = g(baba), g(bap0)
    qa = bb * dd - bard * bard
    qb = bp * bard - bb * rdp0
    disc = qb * qb - qa * g(c_body)
    c = np.nonzero(disc >= 0)[0]
    k, du, dv, dx, dy, dd, bard, qa, qb, disc, bb, bp = (a[c] for a in (k, du, dv, dx, dy, dd, bard, qa, qb, disc,
                                                                         bb, bp))
    with np.errstate(divide="ignore", invalid="ignore"):
        s_body = (-qb - np.sqrt(disc)) / qa
    y = s_body * bard - bp
    body = (y > 0) & (y < bb) & (qa > 1e-15)  # y: axial coordinate (times |ba|) of the first cylinder hit
    g = lambda a: np.take(a, k)  # noqa: E731
    top = y > 0  # the cap nearest that hit: P1 when past the start, else P0
    cx = np.where(top, g(P1[:, 0].copy()), g(P0[:, 0].copy()))
    cy = np.where(top, g(P1[:, 1].copy()), g(P0[:, 1].copy()))
    cz = np.where(top, g(P1[:, 2].copy()), g(P0[:, 2].copy()))
    sb = dx * cx + dy * cy + cz
    sdisc = sb * sb - dd * (cx * cx + cy * cy + cz * cz - g(r) ** 2)
    with np.errstate(invalid="ignore"):
        s = np.where(body, s_body, (sb - np.sqrt(sdisc)) / dd)
    hit = np.nonzero((body | (sdisc >= 0)) & (s > near_m))[0]
    k, du, dv, dx, dy, s, body, y, cx, cy, cz = (a[hit] for a in (k, du, dv, dx, dy, s, body, y, cx, cy, cz))
    t = np.clip(y / baba[k], 0, 1)  # normal = hit point minus its nearest axis point, or minus the cap centre
    ax = np.where(body, P0[k, 0] + t * ba[k, 0], cx)
    ay = np.where(body, P0[k, 1] + t * ba[k, 1], cy)
    az = np.where(body, P0[k, 2] + t * ba[k, 2], cz)
    rinv = 1.0 / r[k]
    nrm = np.stack([(s * dx - ax) * rinv, (s * dy - ay) * rinv, (s - az) * rinv], axis=1)
    return (v0[k] + dv) * W + u0[k] + du, owner[k], s, nrm
