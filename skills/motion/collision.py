"""Vectorised self-collision distances of the YuMi primitives (capsules on the arms, boxes on the body).

The URDF writes each capsule as a cylinder plus two end spheres of the same radius; this module reads them back as
exact capsules (segment + radius), a lone sphere as a zero-length capsule, a lone cylinder as the capsule that encloses
it (conservative), and boxes on ``base_link`` as axis-aligned boxes. Pairs come from ``collisions.json``.
Distances are signed (negative = penetration) and agree with PlaCo/hpp-fcl on the same URDF (tests).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from skills.motion.kinematics import BatchFK

_EPS = 1e-12


def _capsules_of_link(link) -> list[tuple[np.ndarray, np.ndarray, float]]:
    """[(p0 (3,), p1 (3,), radius)] in the link frame."""
    spheres = [(T[:3, 3], float(a["radius"])) for kind, T, a in link.collisions if kind == "sphere"]
    used, out = set(), []
    for kind, T, a in link.collisions:
        if kind != "cylinder":
            continue
        r, half = float(a["radius"]), float(a["length"]) / 2
        p0, p1 = T[:3, 3] - T[:3, 2] * half, T[:3, 3] + T[:3, 2] * half
        caps = [i for i, (c, rs) in enumerate(spheres) if abs(rs - r) < 1e-9 and
                min(np.linalg.norm(c - p0), np.linalg.norm(c - p1)) < 1e-6]
        if len(caps) == 2:
            used.update(caps)
            out.append((p0, p1, r))
        else:  # a plain cylinder (the flange disc): the enclosing sphere at its centre
            out.append((T[:3, 3], T[:3, 3], float(np.hypot(r, half))))
    out += [(c, c, r) for i, (c, r) in enumerate(spheres) if i not in used]
    return out


def _arm_of(link: str) -> str | None:
    """"left"/"right" for the YuMi's arm links (yumi_link_N_l, left_tool0, gripper_l_finger_r, ...), else None."""
    if link.startswith(("left_", "right_")):
        return link.split("_")[0]
    for side, arm in (("l", "left"), ("r", "right")):
        if link.startswith(f"gripper_{side}_") or (link.startswith("yumi_link_") and link.endswith(f"_{side}")):
            return arm
    return None


def _unit(x):
    return np.minimum(np.maximum(x, 0.0), 1.0)  # np.clip is ~5x slower on small arrays


def segment_distance(p0, p1, q0, q1) -> np.ndarray:
    """Distance between segments [p0, p1] and [q0, q1]; arrays (..., 3) -> (...)."""
    d1, d2, r = p1 - p0, q1 - q0, p0 - q0
    a, e = (d1 * d1).sum(-1), (d2 * d2).sum(-1)
    b, c, f = (d1 * d2).sum(-1), (d1 * r).sum(-1), (d2 * r).sum(-1)
    a_s, e_s = np.maximum(a, _EPS), np.maximum(e, _EPS)
    denom = a * e - b * b
    s = np.where(denom > 1e-12, _unit((b * f - c * e) / np.maximum(denom, _EPS)), 0.0)
    t = (b * s + f) / e_s
    s = np.where(t < 0.0, _unit(-c / a_s), np.where(t > 1.0, _unit((b - c) / a_s), s))
    t = _unit(t)
    s = np.where(a <= _EPS, 0.0, s)
    t = np.where(a <= _EPS, _unit(f / e_s), t)
    t = np.where(e <= _EPS, 0.0, t)
    s = np.where(e <= _EPS, np.where(a <= _EPS, 0.0, _unit(-c / a_s)), s)
    diff = (p0 + d1 * s[..., None]) - (q0 + d2 * t[..., None])
    return np.linalg.norm(diff, axis=-1)


def _point_box(p, lo, hi) -> np.ndarray:
    return np.linalg.norm(p - np.minimum(np.maximum(p, lo), hi), axis=-1)


def segment_box_distance(p0, p1, lo, hi, refine_below_m: float = 0.15, iters: int = 10) -> np.ndarray:
    """Lower bound of the distance from segment [p0, p1] (..., 3) to the box [lo, hi] (..., 3).

    Cheap bound first (centre distance minus half length). Where that is below ``refine_below_m``: the distance to a
    convex set is convex along the segment, so golden-section search, then subtract the remaining interval's worst
    case (the distance is 1-Lipschitz in arc length). The result never overestimates; it underestimates by
    < 1.2 mm when refined.
    """
    d = p1 - p0
    half = np.linalg.norm(d, axis=-1) / 2
    out = _point_box(p0 + d / 2, lo, hi) - half
    near = np.nonzero((out < refine_below_m).reshape(-1))[0]
    if len(near) == 0:
        return out
    shape = out.shape
    flat = lambda x: np.broadcast_to(x, shape + (3,)).reshape(-1, 3)[near]
    a0, dd, blo, bhi = flat(p0), flat(d), flat(lo), flat(hi)
    g = (np.sqrt(5.0) - 1.0) / 2.0
    a, b = np.zeros(len(near)), np.ones(len(near))
    c, e = b - g, a + g  # c < e inside [a, b]
    fc, fe = _point_box(a0 + dd * c[:, None], blo, bhi), _point_box(a0 + dd * e[:, None], blo, bhi)
    for _ in range(iters):
        left = fc <= fe  # the minimum lies in [a, e]
        a, b = np.where(left, a, c), np.where(left, e, b)
        x = np.where(left, b - g * (b - a), a + g * (b - a))
        fx = _point_box(a0 + dd * x[:, None], blo, bhi)
        c, e, fc, fe = (np.where(left, x, e), np.where(left, c, x), np.where(left, fx, fe), np.where(left, fc, fx))
    best = np.minimum(fc, fe) - np.linalg.norm(dd, axis=-1) * (b - a)
    res = out.reshape(-1).copy()
    res[near] = best
    return res.reshape(shape)


class CollisionModel:
    """Signed distances of the ``collisions.json`` pairs for batches of joint vectors."""

    def __init__(self, fk: BatchFK, pairs_path: str | Path, exact_below_m: float = 0.05):
        self.exact_below_m = exact_below_m  # body distances above this are cheap lower bounds
        self._gripper_cache: dict = {}
        pairs = [tuple(p) for p in json.loads(Path(pairs_path).read_text())]
        self.fk = fk
        caps: list[tuple[str, np.ndarray, np.ndarray, float]] = []
        index: dict[str, list[int]] = {}
        boxes: list[tuple[np.ndarray, np.ndarray]] = []
        for kind, T, a in fk.links["base_link"].collisions:
            if kind != "box" or not np.allclose(T[:3, :3], np.eye(3)):
                raise ValueError("base_link collisions must be axis-aligned boxes")
            size = np.array([float(v) for v in a["size"].split()])
            boxes.append((T[:3, 3] - size / 2, T[:3, 3] + size / 2))
        for link in sorted({n for p in pairs for n in p} - {"base_link"}):
            index[link] = []
            for p0, p1, r in _capsules_of_link(fk.links[link]):
                index[link].append(len(caps))
                caps.append((link, p0, p1, r))
        self.links = sorted(index)
        self._cap_link = [c[0] for c in caps]
        self._p0 = np.array([c[1] for c in caps])  # (C, 3) in link frames
        self._p1 = np.array([c[2] for c in caps])
        self._r = np.array([c[3] for c in caps])
        cc, cb = [], []
        for a, b in pairs:
            if "base_link" in (a, b):
                other = b if a == "base_link" else a
                cb += [(i, k) for i in index[other] for k in range(len(boxes))]
            else:
                cc += [(i, j) for i in index[a] for j in index[b]]
        self._cc = np.array(cc, dtype=int).reshape(-1, 2)
        self._cb = np.array(cb, dtype=int).reshape(-1, 2)
        self._box_lo = np.array([b[0] for b in boxes]).reshape(-1, 3)
        self._box_hi = np.array([b[1] for b in boxes]).reshape(-1, 3)
        self.pair_names = [(self._cap_link[i], self._cap_link[j]) for i, j in self._cc] + \
                          [(self._cap_link[i], "base_link") for i, _ in self._cb]

    def _segments(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # (N, C, 3) world end points
        T = self.fk.frames(q, self.links)
        link_T = np.stack([T[name] for name in self._cap_link], axis=1)  # (N, C, 4, 4)
        R, t = link_T[..., :3, :3], link_T[..., :3, 3]
        return (np.matmul(R, self._p0[:, :, None])[..., 0] + t, np.matmul(R, self._p1[:, :, None])[..., 0] + t)

    def distances(self, q: np.ndarray, pairs: np.ndarray | None = None) -> np.ndarray:
        """Signed distance of every primitive pair: (N, P), order of ``pair_names``; or only of the pair indices
        ``pairs`` (sorted, into ``pair_names``): (N, len(pairs))."""
        w0, w1 = self._segments(q)
        cc, cb = self._cc, self._cb
        if pairs is not None:
            pairs = np.asarray(pairs, dtype=int)
            split = np.searchsorted(pairs, len(cc))
            cc, cb = cc[pairs[:split]], cb[pairs[split:] - len(cc)]
        i, j = cc[:, 0], cc[:, 1]
        d_cc = segment_distance(w0[:, i], w1[:, i], w0[:, j], w1[:, j]) - self._r[i] - self._r[j]
        if not len(cb):
            return d_cc
        i, k = cb[:, 0], cb[:, 1]
        d_cb = segment_box_distance(w0[:, i], w1[:, i], self._box_lo[k], self._box_hi[k],
                                    refine_below_m=self.exact_below_m + self._r[i]) - self._r[i]
        return np.concatenate([d_cc, d_cb], axis=1)

    def min_distance(self, q: np.ndarray) -> tuple[np.ndarray, list[tuple[str, str]]]:
        """Per configuration: smallest signed distance (N,) and the link pair that has it."""
        d = self.distances(q)
        k = np.argmin(d, axis=1)
        return d[np.arange(len(d)), k], [self.pair_names[i] for i in k]

    def gripper_clearance(self, arm: str, T_world_tcp: np.ndarray, q_rest: np.ndarray) -> np.ndarray:
        """(N,) signed clearance of ``arm``'s gripper (tool0 + fingers) placed at the TCP poses ``T_world_tcp``
        (N, 4, 4) from the body and from the other arm standing at ``q_rest`` (14,). Needs no IK: the gripper's pose
        is fixed by the TCP pose (used by the reachability masks)."""
        gi, T_rel, o0, o1, oi = self._gripper_setup(arm, np.asarray(q_rest, dtype=float))
        Tg = np.asarray(T_world_tcp)[:, None] @ T_rel[None]  # (N, G, 4, 4)
        R, t = Tg[..., :3, :3], Tg[..., :3, 3]
        g0 = np.matmul(R, self._p0[gi][:, :, None])[..., 0] + t
        g1 = np.matmul(R, self._p1[gi][:, :, None])[..., 0] + t
        rg, ro = self._r[gi], self._r[oi]
        d_arm = segment_distance(g0[:, :, None], g1[:, :, None], o0[None, None], o1[None, None]) \
            - rg[None, :, None] - ro[None, None]
        lo, hi = self._box_lo[None, None], self._box_hi[None, None]
        d_body = segment_box_distance(g0[:, :, None], g1[:, :, None], lo, hi,
                                      refine_below_m=self.exact_below_m + rg[None, :, None]) - rg[None, :, None]
        return np.minimum(d_arm.min(axis=(1, 2)), d_body.min(axis=(1, 2)))

    def _gripper_setup(self, arm: str, q_rest: np.ndarray) -> tuple:
        """What :meth:`gripper_clearance` needs that depends only on (arm, q_rest): the gripper capsules in the TCP
        frame and the other arm's capsules at rest (cached: the masks call it thousands of times)."""
        key = (arm, q_rest.tobytes())
        cache = self._gripper_cache
        if key not in cache:
            side = arm[0]
            grip = {f"{arm}_tool0", f"gripper_{side}_finger_r", f"gripper_{side}_finger_l"}
            tcp = f"{arm}_tcp"
            frames = self.fk.frames(q_rest[None], self.links + [tcp])
            T_tcp_inv = np.linalg.inv(frames[tcp][0])
            gi = [k for k, name in enumerate(self._cap_link) if name in grip]
            other = "right" if arm == "left" else "left"
            oi = [k for k, name in enumerate(self._cap_link) if _arm_of(name) == other]
            T_rel = np.stack([T_tcp_inv @ frames[self._cap_link[k]][0] for k in gi])  # (G, 4, 4)
            To = np.stack([frames[self._cap_link[k]][0] for k in oi])  # the other arm at rest (world end points)
            o0 = np.einsum("cij,cj->ci", To[:, :3, :3], self._p0[oi]) + To[:, :3, 3]
            o1 = np.einsum("cij,cj->ci", To[:, :3, :3], self._p1[oi]) + To[:, :3, 3]
            if len(cache) > 16:
                cache.clear()
            cache[key] = (gi, T_rel, o0, o1, oi)
        return cache[key]
