"""Cartesian straight lines -> continuous joint knots by IK seeded along the line.

A segment moves each of its arms' TCPs on a straight line (position lerp, rotation slerp) from the previous pose to
its goal, both arms with one shared parameter lambda in [0, 1] (a synchronised 14-DoF motion). Knots are found
left to right, each IK seeded from the previous knot (so no branch flip): try the farthest lambda first; accept it
if the joint-space straight line between the knots stays within ``pos_tol_m``/``rot_tol_rad`` of the Cartesian line
(checked at 3 interior points by batched FK) and no joint jumps more than ``max_jump_rad``; otherwise halve the step.
"""

from __future__ import annotations

import math

import numpy as np

from skills.motion.errors import IKError, PlanRefused
from skills.motion.ik import IK, pose_error


def _rotvec(R: np.ndarray) -> np.ndarray:
    ang = math.acos(min(1.0, max(-1.0, (float(np.trace(R)) - 1.0) / 2.0)))
    if ang < 1e-9:
        return np.zeros(3)
    w = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    if np.pi - ang < 1e-6:  # near pi: axis from the symmetric part
        axis = np.sqrt(np.maximum((np.diag(R) + 1.0) / 2.0, 0.0))
        k = int(np.argmax(axis))
        axis[np.arange(3) != k] = (R[k, np.arange(3) != k] + R[np.arange(3) != k, k]) / (4.0 * axis[k])
        return axis / np.linalg.norm(axis) * ang
    return w / (2.0 * np.sin(ang)) * ang


def _exp(rv) -> np.ndarray:
    """Rotation matrix of a rotation vector (Rodrigues), scalar math for speed."""
    x, y, z = float(rv[0]), float(rv[1]), float(rv[2])
    ang = math.sqrt(x * x + y * y + z * z)
    if ang < 1e-12:
        return np.eye(3)
    x, y, z = x / ang, y / ang, z / ang
    s, c = math.sin(ang), math.cos(ang)
    v = 1.0 - c
    return np.array([[c + x * x * v, x * y * v - z * s, x * z * v + y * s],
                     [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
                     [z * x * v - y * s, z * y * v + x * s, c + z * z * v]])


class Line:
    """Straight TCP line from T0 to T1 (4x4 each)."""

    def __init__(self, T0: np.ndarray, T1: np.ndarray):
        self.T0, self.T1 = np.asarray(T0, float), np.asarray(T1, float)
        self.rv = _rotvec(self.T0[:3, :3].T @ self.T1[:3, :3])
        self._p0, self._dp = self.T0[:3, 3].copy(), self.T1[:3, 3] - self.T0[:3, 3]
        self._R0 = self.T0[:3, :3].copy()

    def __call__(self, lam: float) -> np.ndarray:
        T = np.empty((4, 4))
        T[3] = (0.0, 0.0, 0.0, 1.0)
        T[:3, 3] = self._p0 + lam * self._dp
        T[:3, :3] = self._R0 @ _exp(lam * self.rv)
        return T

    @property
    def length_m(self) -> float:
        return float(np.linalg.norm(self._dp))

    @property
    def angle_rad(self) -> float:
        return float(np.linalg.norm(self.rv))


def track_line(ik: IK, lines: dict[str, Line], q_start: np.ndarray, pos_tol_m: float = 0.002,
               rot_tol_rad: float = 0.02, max_jump_rad: float = 0.6, min_step: float = 1.0 / 256,
               segment: int | None = None, collisions: bool = False,
               inner_tol_scale: float = 5.0) -> tuple[np.ndarray, np.ndarray]:
    """Knots (lambda (K,), q (K, 14)) from q_start (lambda 0) to the lines' ends (lambda 1).

    The end knot meets the IK tolerances (0.1 mm / 1 mrad); inner knots ``inner_tol_scale`` times them (0.5 mm /
    5 mrad by default: the chord test below holds the whole joint path to ``pos_tol_m``/``rot_tol_rad`` anyway).

    ``collisions``: IK with PlaCo's self-collision constraint (slow: ~2 ms per iteration)."""
    lams, qs = [0.0], [np.asarray(q_start, float)]
    step = 1.0
    probe = (0.5, 0.25, 0.75)  # the middle deviates most: test it first
    pending = None  # (lambda, IKResult): a solution farther on whose chord from the last knot deviated too much
    while lams[-1] < 1.0:
        la = lams[-1]
        lb = min(1.0, la + step)
        if pending is not None and lb >= pending[0] - 1e-12:  # reached it again: reuse its IK solution
            lb, r = pending
            target = {arm: line(lb) for arm, line in lines.items()}
        else:
            target = {arm: line(lb) for arm, line in lines.items()}
            seed = qs[-1]
            # fewer IK iterations from a seed near the answer: interpolate toward the pending solution, else
            # extrapolate along the last chord (not with the hard collision constraint: its QP needs a
            # collision-free seed)
            if pending is not None:
                seed = qs[-1] + (pending[1].q - qs[-1]) * ((lb - la) / (pending[0] - la))
            elif not collisions and len(qs) > 1:
                seed = qs[-1] + (qs[-1] - qs[-2]) * ((lb - la) / (lams[-1] - lams[-2]))
            r = ik.solve_raw(target, seed, collisions=collisions, tol_scale=1.0 if lb >= 1.0 else inner_tol_scale)
        tol = 1.0 if lb >= 1.0 else inner_tol_scale
        ok = ik.converged(r, tol)
        worst = 0.0  # largest deviation / tolerance seen
        if ok:
            dq = r.q - qs[-1]
            ok = np.abs(dq).max() <= max_jump_rad
        if ok:
            for p in probe:  # joint-linear interior points vs the Cartesian line (PlaCo FK: ~10 us each)
                T = ik.fk(qs[-1] + p * dq)
                for arm, line in lines.items():
                    ep, eo = pose_error(T[arm], line(la + p * (lb - la)))
                    worst = max(worst, ep / pos_tol_m, eo / rot_tol_rad)
                if worst > 1.0:
                    ok = False
                    break
        if ok:
            lams.append(lb)
            qs.append(r.q)
            step = min(1.0, step * 2.0)
            if pending is not None and pending[0] <= lb:
                pending = None
            continue
        # a converged, jump-free solution rejected only for its chord: keep it for later (fast path only)
        pending = (lb, r) if not collisions and ik.converged(r, tol) and worst > 1.0 else None
        if lb - la <= min_step:
            if not ik.converged(r, tol):
                raise IKError(target, r.residual, f"failed on the straight line at lambda={lb:.3f}")
            raise PlanRefused(f"joint path not continuous along the straight line near lambda={lb:.3f} "
                              f"(singularity or branch change)", segment)
        # deviation of a chord grows ~ step^2: aim at 70 % of the tolerance, at least halve
        shrink = 0.5 if worst <= 1.0 else min(0.5, max(0.15, 0.84 / np.sqrt(worst)))
        step = (lb - la) * shrink
    return np.array(lams), np.array(qs)
