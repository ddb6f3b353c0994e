"""Time a joint path with TOPP-RA: joint velocity/acceleration limits, a TCP speed limit per segment, rest at every
waypoint that is not blended; sample it at the control rate.

The path is piecewise: segment k is a cubic spline through its joint knots (IK solutions along one Cartesian
straight line), parametrised by joint-space chord length. Segments meet at waypoints with a corner (C0 only);
TOPP-RA is run **once** for the whole path with x = sdot^2 pinned to 0 at every inner waypoint (an ``xbound``
constraint), so the robot stops there, which makes the corner harmless. A **blended** waypoint (an ABB zone: the
caller has cut the knots within the zone radius of the corner, ``skills.motion.planner``) joins its two segments
into one spline through the knots either side, C2 across the rounded corner, and the robot passes it without
stopping. The TCP speed limit is first order in sdot:
|dp/ds| sdot <= v (and the same for the angular speed), i.e. another ``xbound``, with dp/ds from batched FK by a
finite difference along q'(s); it switches from one segment's speed to the next's in the middle of a blend. Each
run of blended segments (a group) is then stretched (slower, limits still met) to a whole number of control
periods, so every stop is an exact sample with zero velocity.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import toppra as ta
import toppra.algorithm as algo
import toppra.constraint as constraint

from skills.motion.errors import PlanRefused
from skills.motion.kinematics import BatchFK, rotation_angle
from skills.motion.speeds import ACCEL_TIMING_SAFETY, Speed

ta.setup_logging("WARNING")
logging.getLogger("toppra").setLevel(logging.ERROR)


class NaturalSpline:
    """Natural cubic spline q(s) through knots s (n,), q (n, dof); two knots give a straight line."""

    def __init__(self, s: np.ndarray, q: np.ndarray):
        s, q = np.asarray(s, float), np.asarray(q, float)
        n = len(s)
        h = np.diff(s)
        M = np.zeros_like(q)
        if n > 2:  # tridiagonal system for the inner second derivatives (Thomas algorithm)
            slope = np.diff(q, axis=0) / h[:, None]
            rhs = 6.0 * (slope[1:] - slope[:-1])  # (n-2, dof)
            diag = 2.0 * (h[:-1] + h[1:])  # (n-2,)
            m = n - 2
            cp, dp = np.zeros(m), np.zeros_like(rhs)
            cp[0], dp[0] = h[1] / diag[0], rhs[0] / diag[0]
            for i in range(1, m):
                den = diag[i] - h[i] * cp[i - 1]
                cp[i] = h[i + 1] / den
                dp[i] = (rhs[i] - h[i] * dp[i - 1]) / den
            x = np.zeros_like(rhs)
            x[-1] = dp[-1]
            for i in range(m - 2, -1, -1):
                x[i] = dp[i] - cp[i] * x[i + 1]
            M[1:-1] = x
        self.s, self.h = s, h
        self.a = q[:-1]
        self.c = M[:-1] / 2.0
        self.d = (M[1:] - M[:-1]) / (6.0 * h[:, None])
        self.b = np.diff(q, axis=0) / h[:, None] - h[:, None] * (2.0 * M[:-1] + M[1:]) / 6.0

    def __call__(self, ss, order: int = 0) -> np.ndarray:
        ss = np.atleast_1d(np.asarray(ss, float))
        i = np.minimum(np.maximum(np.searchsorted(self.s, ss, side="right") - 1, 0), len(self.h) - 1)
        t = (ss - self.s[i])[:, None]
        a, b, c, d = self.a[i], self.b[i], self.c[i], self.d[i]
        if order == 0:
            return a + t * (b + t * (c + t * d))
        if order == 1:
            return b + t * (2.0 * c + 3.0 * t * d)
        if order == 2:
            return 2.0 * c + 6.0 * t * d
        return np.zeros_like(a)


class MonotoneSpline:
    """Monotone piecewise cubic Hermite q(s) (Fritsch-Carlson, as PCHIP): C1, never leaves the range of two
    neighbouring knots, so it cannot overshoot a joint limit the knots respect."""

    def __init__(self, s: np.ndarray, q: np.ndarray):
        s, q = np.asarray(s, float), np.asarray(q, float)
        h = np.diff(s)
        delta = np.diff(q, axis=0) / h[:, None]  # (n-1, dof)
        d = np.zeros_like(q)
        if len(s) == 2:
            d[:] = delta[0]
        else:
            w1, w2 = (2.0 * h[1:] + h[:-1])[:, None], (h[1:] + 2.0 * h[:-1])[:, None]
            same = np.sign(delta[:-1]) * np.sign(delta[1:]) > 0
            with np.errstate(divide="ignore", invalid="ignore"):
                hm = (w1 + w2) / (w1 / delta[:-1] + w2 / delta[1:])
            d[1:-1] = np.where(same, hm, 0.0)
            for end, (h0, h1, d0, d1) in ((0, (h[0], h[1], delta[0], delta[1])),
                                          (-1, (h[-1], h[-2], delta[-1], delta[-2]))):
                e = ((2.0 * h0 + h1) * d0 - h0 * d1) / (h0 + h1)
                e = np.where(np.sign(e) != np.sign(d0), 0.0, e)
                e = np.where((np.sign(d0) != np.sign(d1)) & (np.abs(e) > 3.0 * np.abs(d0)), 3.0 * d0, e)
                d[end] = e
        self.s, self.h = s, h
        self.a, self.b = q[:-1], d[:-1]
        self.c = (3.0 * delta - 2.0 * d[:-1] - d[1:]) / h[:, None]
        self.d = (d[:-1] + d[1:] - 2.0 * delta) / (h[:, None] ** 2)

    __call__ = NaturalSpline.__call__


class PiecewisePath(ta.interpolator.AbstractGeometricPath):
    """Per-segment splines q(s) concatenated; s in [0, S_end]; right-continuous at the waypoints.

    ``blended[k]`` True: the waypoint between segments k and k+1 is blended: their knots form one spline (a group),
    and the segment boundary (for speeds and waypoint samples) lies midway across the gap the caller cut around the
    corner. ``bounds`` are the segments' boundaries, ``stops`` the inner boundaries the path comes to rest at."""

    def __init__(self, knots_s: list[np.ndarray], knots_q: list[np.ndarray], monotone: bool = False,
                 blended: list[bool] | None = None):
        kind = MonotoneSpline if monotone else NaturalSpline
        K = len(knots_s)
        blended = [False] * (K - 1) if blended is None else [bool(b) for b in blended]
        if len(blended) != K - 1:
            raise ValueError(f"blended needs {K - 1} flags (one per inner waypoint), got {len(blended)}")
        self.knots_q = [np.asarray(q, dtype=float) for q in knots_q]
        bounds = [float(knots_s[0][0])]
        for k in range(K - 1):
            a, b = float(knots_s[k][-1]), float(knots_s[k + 1][0])
            if b < a - 1e-12:
                raise ValueError(f"segment {k + 1} starts before segment {k} ends")
            if not blended[k] and b - a > 1e-12:
                raise ValueError(f"segments {k} and {k + 1} leave a gap but their waypoint is not blended")
            bounds.append(0.5 * (a + b))
        bounds.append(float(knots_s[-1][-1]))
        self.bounds = np.array(bounds)
        self.blended = blended
        # groups: runs of segments joined by blends; one spline each
        self.group_of_segment = np.cumsum([0] + [0 if b else 1 for b in blended])
        self.splines, gb = [], [self.bounds[0]]
        for g in range(int(self.group_of_segment[-1]) + 1):
            members = np.flatnonzero(self.group_of_segment == g)
            # within a group every join is blended: the segments' knots follow each other across the cut gap
            self.splines.append(kind(np.concatenate([knots_s[k] for k in members]),
                                     np.vstack([self.knots_q[k] for k in members])))
            gb.append(self.bounds[members[-1] + 1])
        self.group_bounds = np.array(gb)
        self.stops = np.array([self.bounds[k + 1] for k in range(K - 1) if not blended[k]])
        # per blended corner: the gap cut around it, (last knot of segment k, first of k + 1) in s
        self.corner_gaps = [(float(knots_s[k][-1]), float(knots_s[k + 1][0])) for k in range(K - 1) if blended[k]]
        self._dof = knots_q[0].shape[1]

    def __call__(self, ss, order: int = 0):
        ss = np.atleast_1d(np.asarray(ss, dtype=float))
        if len(self.splines) == 1:
            return self.splines[0](ss, order)
        g = np.minimum(np.maximum(np.searchsorted(self.group_bounds, ss, side="right") - 1, 0), len(self.splines) - 1)
        if len(ss) == 1:
            return self.splines[int(g[0])](ss, order)
        out = np.empty((len(ss), self._dof))
        for k in np.unique(g):
            m = g == k
            out[m] = self.splines[k](ss[m], order)
        return out

    @property
    def dof(self) -> int:
        return self._dof

    @property
    def path_interval(self):
        return np.array([self.bounds[0], self.bounds[-1]])

    @property
    def waypoints(self):
        return None


BLEND_GRID_FRACTIONS = tuple(np.arange(1, 8) / 8)  # grid points between the knots of a blended group

# TOPP-RA grid: points per radian of joint-space path (plus one per knot), at most MAX_GRID per segment. TOPP-RA holds
# the limits at the grid points and interpolates between them, so a coarse grid is conservative in one place and
# loose in another: at 8/rad (until 2026-12-25) the 60 primitives of benchmarks/planning.py took 3.57 s of robot
# time (median) with joint accelerations up to 0.99 x the limit (timed at 0.85 x); at 32/rad 3.40 s, up to 0.88 x,
# converging (3.37 s at 128/rad), for ~1.5 ms more planning.
GRID_PER_RAD = 32.0
MAX_GRID = 240

CORNER_MARGIN = 1.5  # a corner's region reaches this many times its gap's length beyond the gap on either side


def _corner_grid(path: "PiecewisePath", sp) -> np.ndarray:
    """Extra TOPP-RA grid points for spline ``sp``: its knots and BLEND_GRID_FRACTIONS between them, in the
    intervals that meet a blended corner's region (the gap cut around the corner, widened by CORNER_MARGIN of its
    length each side: the knots put at the zone's marks, where the spline turns); none elsewhere (the spline runs
    along the straight lines' knots there, timed as a stopping path is)."""
    lo, hi = sp.s[:-1], sp.s[1:]
    near = np.zeros(len(lo), bool)
    for a, b in path.corner_gaps:
        m = CORNER_MARGIN * (b - a)
        near |= (hi > a - m) & (lo < b + m)
    if not near.any():
        return np.zeros(0)
    i = np.flatnonzero(near)
    return np.r_[sp.s[i], sp.s[i + 1], *(sp.s[i] + f * sp.h[i] for f in BLEND_GRID_FRACTIONS)]


STOP_X = 1e-8  # sdot^2 at an inner waypoint: sdot <= 1e-4, i.e. joint speeds < 1e-4 rad/s; sampled as exactly 0


class TcpSpeedAndStops(constraint.LinearConstraint):
    """xbound: TCP linear/angular speed per segment for the moving arms, and sdot = 0 at the inner waypoints that
    are not blended."""

    def __init__(self, fk: BatchFK, path: PiecewisePath, speeds: list[Speed], arms: list[tuple[str, ...]],
                 safety: float):
        super().__init__()
        self.fk, self.pp, self.speeds, self.arms, self.safety = fk, path, speeds, arms, safety
        self._format_string = "    TCP speed per segment + stops\n"

    def compute_constraint_params(self, path, gridpoints, *args, **kwargs):
        q, dq = path(gridpoints), path(gridpoints, 1)
        n = len(gridpoints)
        h = 1e-4 / np.maximum(np.abs(dq).max(axis=1, keepdims=True), 1e-9)  # a 1e-4 rad step along q'
        T = self.fk.tcp(np.vstack([q, q + h * dq]))  # one batched FK pass for both ends of the difference
        seg = np.clip(np.searchsorted(self.pp.bounds, gridpoints, side="right") - 1, 0, len(self.speeds) - 1)
        vlin = np.array([sp.linear_mps for sp in self.speeds])[seg] * self.safety
        vang = np.array([sp.angular_radps for sp in self.speeds])[seg] * self.safety
        xmax = np.full(n, 1e8)
        for arm in ("left", "right"):
            moving = np.array([arm in a for a in self.arms])[seg]
            T0, T1 = T[arm][:n], T[arm][n:]
            dp = np.linalg.norm(T1[:, :3, 3] - T0[:, :3, 3], axis=1) / h[:, 0]
            dr = rotation_angle(T0[:, :3, :3], T1[:, :3, :3]) / h[:, 0]
            for rate, lim in ((dp, vlin), (dr, vang)):
                bound = np.where(rate > 1e-9, (lim / np.maximum(rate, 1e-12)) ** 2, 1e8)
                xmax = np.where(moving, np.minimum(xmax, bound), xmax)
        inner = np.isin(gridpoints, self.pp.stops)
        xmax[inner] = STOP_X  # rest at the waypoint (exact 0 trips the seidel solver's forward pass)
        xb = np.c_[np.zeros(len(gridpoints)), xmax]
        return None, None, None, None, None, None, xb


@dataclass(frozen=True)
class TimedPath:
    t_s: np.ndarray  # (T,)
    q: np.ndarray  # (T, 14)
    qd: np.ndarray  # (T, 14)
    waypoint_samples: np.ndarray  # (K+1,) sample index of every waypoint (start, segment ends)


@lru_cache(maxsize=16)
def _joint_constraints(vmax: tuple, amax: tuple) -> tuple:
    # toppra formats its limits into strings on construction (~1 ms each): build them once
    return (constraint.JointVelocityConstraint(np.array(vmax)), constraint.JointAccelerationConstraint(np.array(amax)))


def time_path(fk: BatchFK, knots_s: list[np.ndarray], knots_q: list[np.ndarray], speeds: list[Speed],
              arms: list[tuple[str, ...]], vmax: np.ndarray, amax: np.ndarray, dt_s: float,
              safety: float, grid_per_rad: float = GRID_PER_RAD, min_grid: int = 5, max_grid: int = MAX_GRID,
              monotone: bool = False, blended: list[bool] | None = None) -> TimedPath:
    """TOPP-RA over the piecewise path; rest at every waypoint not ``blended`` (see :class:`PiecewisePath`); samples
    every ``dt_s``.

    ``monotone``: monotone C1 Hermite segments instead of natural C2 splines (no overshoot past the knots; used
    when a natural spline crosses a joint limit the knots respect)."""
    path = PiecewisePath(knots_s, knots_q, monotone, blended)
    for attempt in range(3):  # a denser grid when the solver trips over a numerical corner case
        try:
            return _time_path(fk, path, speeds, arms, vmax, amax, dt_s, safety,
                              grid_per_rad * (1.7 ** attempt), min_grid + 4 * attempt, max_grid * (attempt + 1))
        except PlanRefused:
            if attempt == 2:
                raise
    raise AssertionError("unreachable")


def _time_path(fk, path, speeds, arms, vmax, amax, dt_s, safety, grid_per_rad, min_grid, max_grid):
    grid = []
    K = len(path.knots_q)
    for k in range(K):
        a, b = path.bounds[k], path.bounds[k + 1]
        n = int(np.clip(np.ceil((b - a) * grid_per_rad) + len(path.knots_q[k]), min_grid, max_grid))
        grid.append(np.linspace(a, b, n + 1)[:-1])
    grid = np.r_[np.concatenate(grid), path.bounds[-1]]
    if any(path.blended):  # a rounded corner curves sharply between its knots: grid points on and between them
        extra = np.unique(np.concatenate([_corner_grid(path, sp) for sp in path.splines]))
        extra = extra[np.r_[True, np.diff(extra) > 1e-7]]
        i = np.clip(np.searchsorted(grid, extra), 1, len(grid) - 1)
        near = np.minimum(np.abs(extra - grid[i - 1]), np.abs(extra - grid[i])) <= 1e-7  # keep the stops exact
        grid = np.unique(np.r_[grid, extra[~near]])
    cons = [*_joint_constraints(tuple(vmax * safety), tuple(amax * ACCEL_TIMING_SAFETY)),
            TcpSpeedAndStops(fk, path, speeds, arms, safety)]
    inst = algo.TOPPRA(cons, path, gridpoints=grid, solver_wrapper="seidel")
    sdd, sd, _ = inst.compute_parameterization(0.0, 0.0)
    if sdd is None or np.any(np.isnan(sd)):
        raise PlanRefused("TOPP-RA found no feasible timing (limits too tight for the path?)")
    x = np.maximum(np.asarray(sd) ** 2, 0.0)
    sd = np.sqrt(x)
    ds = np.diff(grid)
    denom = sd[:-1] + sd[1:]
    if np.any(denom <= 1e-12):
        raise PlanRefused("TOPP-RA timing stalls (zero path velocity inside a segment)")
    dt_int = 2.0 * ds / denom  # exact for constant sddot per interval
    u = (x[1:] - x[:-1]) / (2.0 * ds)
    seg_of_int = np.clip(np.searchsorted(path.bounds, grid[:-1], side="right") - 1, 0, K - 1)
    group_of_int = path.group_of_segment[seg_of_int]
    _check_stall(fk, path.knots_q, dt_int, seg_of_int, speeds, arms, vmax * safety)
    ts, qs, qds, wp = [np.zeros(1)], [path(grid[:1])], [np.zeros((1, path.dof))], [0]
    t_off, n_off = 0.0, 0
    for g in range(len(path.splines)):
        idx = np.nonzero(group_of_int == g)[0]
        tau = np.r_[0.0, np.cumsum(dt_int[idx])]  # interval start times within the group
        n = max(1, int(np.ceil(tau[-1] / dt_s - 1e-9)))
        alpha = n * dt_s / tau[-1]  # >= 1: slower, so every limit still holds
        t_local = np.arange(1, n + 1) * dt_s / alpha  # sample times on the unstretched clock
        j = np.clip(np.searchsorted(tau, t_local, side="right") - 1, 0, len(idx) - 1)
        r = t_local - tau[j]
        i = idx[j]
        s = np.minimum(grid[i] + sd[i] * r + 0.5 * u[i] * r * r, grid[i + 1])
        sdot = np.maximum(sd[i] + u[i] * r, 0.0)
        s[-1], sdot[-1] = grid[idx[-1] + 1], 0.0
        # Evaluate inside group g (its right end belongs to it too).
        q, dq = path.splines[g](s), path.splines[g](s, 1)
        qs.append(q)
        qds.append(dq * (sdot / alpha)[:, None])
        ts.append(t_off + np.arange(1, n + 1) * dt_s)
        # the group's inner (blended) waypoints: the first sample at or past the boundary; its end: the last sample
        for k in np.flatnonzero(path.group_of_segment == g)[:-1]:
            wp.append(n_off + 1 + int(min(np.searchsorted(s, path.bounds[k + 1] - 1e-12), n - 1)))
        t_off += n * dt_s
        n_off += n
        wp.append(n_off)
    q_all = np.vstack(qs)
    return TimedPath(np.arange(len(q_all)) * dt_s, q_all, np.vstack(qds), np.array(wp))


STALL_FACTOR = 10.0  # a segment timed slower than this many times its limit-bound duration ...
STALL_SLACK_S = 5.0  # ... plus this (rest-to-rest acceleration of short moves) is a stalled timing


def _check_stall(fk, knots_q, dt_int, seg_of_int, speeds, arms, vmax) -> None:
    """Refuse a timing that crawls: TOPP-RA can return a path velocity near zero over many grid intervals where the
    spline's curvature is extreme (measured: a 0.6 m fling stroke at 1 m/s timed as 947 s, which every limit
    check passes). The bound per segment is the slower of its joints' travel through the knots at full joint
    speed and its TCPs' straight start-to-end distance at the segment's speed (both cheap lower bounds, hence the
    generous factor)."""
    ends = np.vstack([q[[0, -1]] for q in knots_q])  # (2 K, 14)
    T = fk.tcp(ends)
    for k in np.unique(seg_of_int):
        t_seg = float(dt_int[seg_of_int == k].sum())
        bound = float((np.abs(np.diff(knots_q[k], axis=0)).sum(axis=0) / vmax).max())
        for arm in arms[k]:
            chord = float(np.linalg.norm(T[arm][2 * k + 1, :3, 3] - T[arm][2 * k, :3, 3]))
            bound = max(bound, chord / speeds[k].linear_mps)
        if t_seg > STALL_FACTOR * bound + STALL_SLACK_S:
            raise PlanRefused(f"TOPP-RA timing stalls: segment {k} timed {t_seg:.1f} s, its limits allow "
                              f"{bound:.2f} s")
