"""The limit check a trajectory must pass before any backend executes it.

Checked at every sample: shape/finiteness, joint position limits, joint velocity limits (both the reported ``qd`` and
the finite difference of ``q``, so an edited ``q`` cannot hide a jump), TCPs inside the workspace box, optional TCP
speed limits, and no self-collision. The collision test evaluates the exact capsule/box distances
(``collision.py``) at a subset of samples and certifies the rest with a Lipschitz bound per pair: a joint j moving
by dq moves a link downstream of it by at most ``reach_jL * |dq|`` (``reach_jL`` = distance from joint j to the
farthest point of link L, from the URDF), so between two evaluated samples i < k every sample m in between keeps
``d_m >= (d_i + d_k - W_ik) / 2`` with ``W_ik`` the pair's weighted joint travel; uncertified stretches are split
into as many pieces as the bound asks for and evaluated in one batch.

Workspace choice: x and y from ``WORKSPACE_M``; z from ``MATTRESS_TOP_Z_M - 5 mm`` (grasps put the TCP 3-4 mm below
the cloth surface, i.e. into the soft mattress under thin cloth; the TCP sits 3.4 mm inside the fingertips) up to
``WORKSPACE_M["z"][1]``. With the default scene that is 0.035 m, the reference's own lower bound.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from skills.motion.collision import CollisionModel
from skills.motion.errors import LimitViolation
from skills.motion.kinematics import BatchFK
from world.types import ARMS, JOINT_NAMES, MATTRESS_TOP_Z_M, WORKSPACE_M, JointTrajectory

TCP_Z_MIN_M = MATTRESS_TOP_Z_M - 0.005
_TOL = 1e-6  # relative slack for floating point


def capsule_reach(fk: BatchFK, collisions: CollisionModel) -> np.ndarray:
    """(C, 14): bound (m) of the distance from joint j's origin to any point of capsule c (0 if j does not move c)."""
    reach = np.zeros((len(collisions._cap_link), len(JOINT_NAMES)))
    for k, link in enumerate(collisions._cap_link):
        acc = max(np.linalg.norm(collisions._p0[k]), np.linalg.norm(collisions._p1[k])) + collisions._r[k]
        for T, kind, axis, idx, val in reversed(fk.chain(link)):
            if idx is not None:
                reach[k, idx] = acc
            acc += np.linalg.norm(T[:3, 3]) + (abs(val) * np.linalg.norm(axis) if kind == "prismatic" else 0.0)
    return reach


def pair_reach(fk: BatchFK, collisions: CollisionModel) -> np.ndarray:
    """(P, 14) in ``pair_names`` order: how fast each pair's distance can change per radian of each joint (m/rad)."""
    cap = capsule_reach(fk, collisions)
    cc, cb = collisions._cc, collisions._cb
    return np.vstack([cap[cc[:, 0]] + cap[cc[:, 1]], cap[cb[:, 0]]])


@dataclasses.dataclass
class TrajectoryChecker:
    fk: BatchFK
    collisions: CollisionModel
    limits: np.ndarray  # (14, 2) rad
    vmax: np.ndarray  # (14,) rad/s
    collision_margin_m: float = 0.005
    workspace: dict = dataclasses.field(default_factory=lambda: dict(WORKSPACE_M))
    z_min_m: float = TCP_Z_MIN_M

    def __post_init__(self):
        self.pair_reach = pair_reach(self.fk, self.collisions)  # (P, 14)

    def check(self, traj: JointTrajectory, tcp_speed_limits: dict | None = None,
              check_workspace: bool = True) -> JointTrajectory:
        """Return ``traj`` with ``checked_fingerprint`` set, or raise :class:`LimitViolation`.

        tcp_speed_limits: optional {arm: (T,) linear m/s limit per sample (inf = none)}.
        """
        t, q, qd = (np.asarray(a, dtype=float) for a in (traj.t_s, traj.q, traj.qd))
        n = len(t)
        if n < 2 or q.shape != (n, 14) or qd.shape != (n, 14) or not np.all(np.isfinite(q)) \
                or not np.all(np.isfinite(qd)) or t[0] != 0.0 or np.any(np.diff(t) <= 0):
            raise LimitViolation("shape", 0, f"t_s{t.shape} q{q.shape} qd{qd.shape}", float(n), 2.0)
        self._joints(t, q, qd)
        T = self.fk.tcp(q)
        if check_workspace:
            self._workspace(t, T)
        if tcp_speed_limits:
            self._tcp_speed(t, q, qd, T, tcp_speed_limits)
        self._collisions(t, q)
        return dataclasses.replace(traj, checked_fingerprint=traj.fingerprint())

    def _joints(self, t, q, qd):
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        bad = (q < lo - 1e-9) | (q > hi + 1e-9)
        if bad.any():
            i, j = np.argwhere(bad)[0]
            raise LimitViolation("joint_position", int(i), JOINT_NAMES[j], q[i, j], lo[j] if q[i, j] < lo[j] else hi[j],
                                 t[i])
        fd = np.abs(np.diff(q, axis=0)) / np.diff(t)[:, None]
        for vel, offset in ((np.abs(qd), 0), (fd, 1)):
            ratio = vel / self.vmax
            if ratio.max() > 1.0 + _TOL:
                i, j = np.unravel_index(np.argmax(ratio), ratio.shape)
                raise LimitViolation("joint_velocity", int(i + offset), JOINT_NAMES[j], vel[i, j], self.vmax[j],
                                     t[i + offset])

    def workspace_box(self) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) xyz bounds every TCP sample must lie within."""
        ws = self.workspace
        return (np.array([ws["x"][0], ws["y"][0], self.z_min_m]), np.array([ws["x"][1], ws["y"][1], ws["z"][1]]))

    def _workspace(self, t, T):
        lo, hi = self.workspace_box()
        for arm in ARMS:
            p = T[arm][:, :3, 3]
            bad = (p < lo) | (p > hi)
            if bad.any():
                i, k = np.argwhere(bad)[0]
                lim = lo[k] if p[i, k] < lo[k] else hi[k]
                raise LimitViolation("workspace", int(i), f"{arm}_tcp {'xyz'[k]}", p[i, k], lim, t[i])

    def _tcp_speed(self, t, q, qd, T, limits):
        """Sample speeds by central differences of the TCP positions (exact on straight lines at constant speed;
        O(dt^2) otherwise), one-sided at the ends."""
        for arm, lim in limits.items():
            p = T[arm][:, :3, 3]
            v = np.empty(len(p))
            v[1:-1] = np.linalg.norm(p[2:] - p[:-2], axis=1) / (t[2:] - t[:-2])
            v[0] = np.linalg.norm(p[1] - p[0]) / (t[1] - t[0])
            v[-1] = np.linalg.norm(p[-1] - p[-2]) / (t[-1] - t[-2])
            ratio = v / np.asarray(lim)
            if ratio.max() > 1.0 + 1e-3:
                i = int(np.argmax(ratio))
                raise LimitViolation("tcp_speed", i, f"{arm}_tcp", v[i], float(np.asarray(lim)[i]), t[i])

    def _collisions(self, t, q):
        """Exact distances at some samples, Lipschitz certificates for the rest (see the module docstring).

        Each pair has its own bound: only the joints that move one of its two links count, each with the distance
        from that joint to the link, so a pair near the shoulder is bounded far more tightly than the TCP. A new
        sample inside an interval is evaluated exactly only for the pairs that interval leaves uncertified; the
        others get the bound max(d_a - W_am, d_m - W_mb) (>= the margin, since they are certified on [a, b]), which
        keeps them certified on both halves."""
        n = len(q)
        c = np.vstack([np.zeros((1, 14)), np.cumsum(np.abs(np.diff(q, axis=0)), axis=0)])  # (n, 14) rad travelled
        R = self.pair_reach.T  # W_ik = (c[k] - c[i]) @ R bounds how much each pair's distance changes on [i, k]
        m = self.collision_margin_m
        idx = np.unique(np.r_[np.linspace(0, n - 1, min(n, 17)).astype(int), n - 1])
        D = self.collisions.distances(q[idx])  # (K, P) lower bounds of the distances at the samples idx
        self._raise_collision(t, idx, D, np.arange(D.shape[1]), m)
        while True:
            a, b = idx[:-1], idx[1:]
            slack = D[:-1] + D[1:] - 2 * m  # (intervals, P): certified when the motion bound is below this
            span = (c[b] - c[a]) @ R  # (small products only: a big one wakes OpenBLAS's threads)
            open_ = (span > slack) & (b - a > 1)[:, None]
            rows = np.nonzero(open_.any(axis=1))[0]
            if not len(rows):
                return
            need = np.where(open_[rows], np.ceil(span[rows] / np.maximum(slack[rows], 1e-3)), 0).max(axis=1)
            # at least one new sample per open interval: with slack < 1e-3 and span <= 1e-3 the ratio rounds to 1,
            # which added none, and the loop never ended (seen: a home from two arms close together)
            need = np.minimum(np.maximum(need.astype(int), 2), b[rows] - a[rows])
            new = np.unique(np.concatenate([np.linspace(a[r], b[r], k + 1)[1:-1].round().astype(int)
                                            for r, k in zip(rows, need)]))
            new = new[~np.isin(new, idx)]
            iv = np.searchsorted(idx, new) - 1  # the interval each new sample lies in (all in open rows)
            cols = np.nonzero(open_[rows].any(axis=0))[0]  # pairs uncertified somewhere: evaluated exactly
            Dn = np.maximum(D[iv] - (c[new] - c[idx[iv]]) @ R, D[iv + 1] - (c[idx[iv + 1]] - c[new]) @ R)
            Dn[:, cols] = self.collisions.distances(q[new], cols)
            self._raise_collision(t, new, Dn[:, cols], cols, m)
            order = np.argsort(np.r_[idx, new], kind="stable")
            idx, D = np.r_[idx, new][order], np.vstack([D, Dn])[order]

    def _raise_collision(self, t, samples, dist, cols, m):
        k_min = np.argmin(dist, axis=1)
        dmin = dist[np.arange(len(samples)), k_min]
        bad = np.nonzero(dmin < m)[0]
        if len(bad):
            i = bad[0]
            pair = self.collisions.pair_names[cols[k_min[i]]]
            raise LimitViolation("collision", int(samples[i]), " vs ".join(pair), float(dmin[i]), m, t[samples[i]])
