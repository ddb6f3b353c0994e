"""Low-level rasterisation for world/render.py, all in the camera frame / pixel coordinates of one image.

``triangle_candidates``: pixel centres inside projected triangles, with affine barycentrics and perspective-correct
depth; boxes are grouped by block size so each group is one broadcast, in chunks of at most _MAX_CANDIDATES tests.
``capsule_hits``: exact ray-capsule intersections over per-row spans that bound each capsule's silhouette (a flat
pixel list, at most one image per capsule).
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
        idx = np.flatnonzero(inside)  # 1-D, then divmod on the (fewer) hits: faster than a 3-D nonzero
        bh, bw = inside.shape[1:]
        n, rem = np.divmod(idx, bh * bw)
        y, x = np.divmod(rem, bw)
        t, la, lb = it[n], la.ravel()[idx], lb.ravel()[idx]
        u_px, v_px = u0[t] + x, v0[t] + y
        ok = (u_px < W) & (v_px < H)  # a block can stick out of a box clipped at the image's right/bottom edge
        if not ok.all():
            t, x, y, la, lb, u_px, v_px = t[ok], x[ok], y[ok], la[ok], lb[ok], u_px[ok], v_px[ok]
        depth = 1.0 / (iz0[t] + izu[t] * x + izv[t] * y)
        out.append((v_px * W + u_px, t, depth, la, lb))
    return out


_RHO_MARGIN_PX = 0.5  # added to the spans (tests inflate it to check that nothing is missed)


def _sphere_image_radius(P, r, f):
    """Largest distance from the image of a sphere's centre P (C, 3) to its silhouette: f (tan(theta + alpha) -
    tan(theta)) with theta the centre's angle off the optical axis and alpha = asin(r / |P|) (the far radial end
    of the silhouette ellipse is its farthest point from the centre's image)."""
    D = np.linalg.norm(P, axis=1)
    theta = np.arccos(np.clip(P[:, 2] / D, -1, 1))
    alpha = np.arcsin(np.clip(r / D, 0, 1))
    return np.where(theta + alpha < 1.5, f * (np.tan(np.minimum(theta + alpha, 1.5)) - np.tan(theta)), 1e4)


def _capsule_rows(P0, P1, r, K, W, H, near_m):
    """Per capsule and image row, a conservative u-span of its silhouette: the 2-D stadium around the projected axis
    whose radius bounds both end spheres' images. Returns capsule index, row v, first u and pixel count per row."""
    ok = np.minimum(P0[:, 2], P1[:, 2]) - r > near_m
    f = max(K.fx, K.fy)
    (ua, va), (ub, vb) = ((K.fx * P[:, 0] / P[:, 2] + K.cx, K.fy * P[:, 1] / P[:, 2] + K.cy) for P in (P0, P1))
    rho = np.maximum(_sphere_image_radius(P0, r, f), _sphere_image_radius(P1, r, f)) + _RHO_MARGIN_PX
    v_first = np.maximum(np.ceil(np.minimum(va, vb) - rho), 0).astype(np.int64)
    n_rows = np.where(ok, np.minimum(np.floor(np.maximum(va, vb) + rho), H - 1) - v_first + 1, 0).astype(np.int64)
    n_rows = np.maximum(n_rows, 0)
    k = np.repeat(np.arange(len(r)), n_rows)
    v = (v_first[k] + np.arange(int(n_rows.sum())) - np.repeat(np.cumsum(n_rows) - n_rows, n_rows)).astype(float)
    ua, va, ub, vb, rho = ua[k], va[k], ub[k], vb[k], rho[k]
    lo, hi = np.full(len(k), np.inf), np.full(len(k), -np.inf)
    for cu, cv in ((ua, va), (ub, vb)):  # the end discs
        m = rho ** 2 - (v - cv) ** 2
        half = np.sqrt(np.maximum(m, 0.0))
        lo, hi = np.where(m >= 0, np.minimum(lo, cu - half), lo), np.where(m >= 0, np.maximum(hi, cu + half), hi)
    ex, ey, dv = ub - ua, vb - va, v - va  # the band: |signed distance to the axis| <= rho and 0 <= t <= 1
    L2 = ex * ex + ey * ey
    L = np.sqrt(L2)
    with np.errstate(divide="ignore", invalid="ignore"):
        s1, s2 = ua + (ex * dv - rho * L) / ey, ua + (ex * dv + rho * L) / ey
        t1, t2 = ua - dv * ey / ex, ua + (L2 - dv * ey) / ex
        flat_s = np.abs(ex * dv) <= rho * L  # a horizontal axis: the distance does not depend on u
        flat_t = (dv * ey >= 0) & (dv * ey <= L2)  # a vertical axis: t does not depend on u
    big = np.abs(ey) > 1e-9
    s_lo = np.where(big, np.minimum(s1, s2), np.where(flat_s, -np.inf, np.inf))
    s_hi = np.where(big, np.maximum(s1, s2), np.where(flat_s, np.inf, -np.inf))
    big = np.abs(ex) > 1e-9
    t_lo = np.where(big, np.minimum(t1, t2), np.where(flat_t, -np.inf, np.inf))
    t_hi = np.where(big, np.maximum(t1, t2), np.where(flat_t, np.inf, -np.inf))
    b_lo, b_hi = np.maximum(s_lo, t_lo), np.minimum(s_hi, t_hi)
    band = (b_lo <= b_hi) & (L2 > 1e-12)
    lo, hi = np.where(band, np.minimum(lo, b_lo), lo), np.where(band, np.maximum(hi, b_hi), hi)
    u_first = np.maximum(np.ceil(np.nan_to_num(lo, posinf=W, neginf=0)), 0)
    count = np.minimum(np.floor(np.nan_to_num(hi, posinf=W - 1, neginf=-1)), W - 1) - u_first + 1
    return k, v.astype(np.int64), u_first.astype(np.int64), np.maximum(count, 0).astype(np.int64)


def capsule_hits(P0, P1, r, K, W, H, near_m):
    """Analytic ray-capsule intersections in the camera frame. P0, P1: (C, 3), r: (C,).

    Rays (dx, dy, 1) from the camera centre, so the ray parameter is the optical-axis depth. First the infinite
    cylinder (a quadratic); a hit beyond either end of the axis falls back to that end's sphere. Returns pix,
    capsule index, depth and unit normals (camera frame, (P, 3)) of every hit pixel.
    """
    k_row, v_row, u_row, count = _capsule_rows(P0, P1, r, K, W, H, near_m)
    k = np.repeat(k_row, count)
    du = np.arange(int(count.sum())) - np.repeat(np.cumsum(count) - count, count)
    u_px, v_px = np.repeat(u_row, count) + du, np.repeat(v_row, count)
    ba = P1 - P0
    baba, bap0 = (ba * ba).sum(1), (ba * P0).sum(1)
    c_body = baba * (P0 * P0).sum(1) - bap0 ** 2 - r ** 2 * baba
    g = lambda a: np.take(a, k)  # noqa: E731  per-piece value for every candidate pixel
    dx, dy = (u_px - K.cx) * (1.0 / K.fx), (v_px - K.cy) * (1.0 / K.fy)
    bard = dx * g(ba[:, 0].copy()) + dy * g(ba[:, 1].copy()) + g(ba[:, 2].copy())
    rdp0 = dx * g(P0[:, 0].copy()) + dy * g(P0[:, 1].copy()) + g(P0[:, 2].copy())
    dd = dx * dx + dy * dy + 1.0
    bb, bp = g(baba), g(bap0)
    qa = bb * dd - bard * bard
    qb = bp * bard - bb * rdp0
    disc = qb * qb - qa * g(c_body)
    with np.errstate(divide="ignore", invalid="ignore"):
        s_body = (-qb - np.sqrt(np.maximum(disc, 0.0))) / qa  # rows were pre-bounded: most pixels hit the cylinder
    y = s_body * bard - bp
    body = (y > 0) & (y < bb) & (qa > 1e-15)  # y: axial coordinate (times |ba|) of the first cylinder hit
    top = y > 0  # the cap nearest that hit: P1 when past the start, else P0
    cx = np.where(top, g(P1[:, 0].copy()), g(P0[:, 0].copy()))
    cy = np.where(top, g(P1[:, 1].copy()), g(P0[:, 1].copy()))
    cz = np.where(top, g(P1[:, 2].copy()), g(P0[:, 2].copy()))
    sb = dx * cx + dy * cy + cz
    sdisc = sb * sb - dd * (cx * cx + cy * cy + cz * cz - g(r) ** 2)
    with np.errstate(invalid="ignore"):
        s = np.where(body, s_body, (sb - np.sqrt(sdisc)) / dd)
    hit = np.nonzero((disc >= 0) & (body | (sdisc >= 0)) & (s > near_m))[0]
    k, u_px, v_px, dx, dy, s, body, y, cx, cy, cz = (a[hit] for a in (k, u_px, v_px, dx, dy, s, body, y, cx, cy, cz))
    t = np.clip(y / baba[k], 0, 1)  # normal = hit point minus its nearest axis point, or minus the cap centre
    ax = np.where(body, P0[k, 0] + t * ba[k, 0], cx)
    ay = np.where(body, P0[k, 1] + t * ba[k, 1], cy)
    az = np.where(body, P0[k, 2] + t * ba[k, 2], cz)
    rinv = 1.0 / r[k]
    nrm = np.stack([(s * dx - ax) * rinv, (s * dy - ay) * rinv, (s - az) * rinv], axis=1)
    return v_px * W + u_px, k, s, nrm
