"""Joint order and units between our 14-vectors and ABB's controller (one module owns this conversion).

Ours (``world.types``): per arm *physical* order, body outwards = ABB axes 1, 2, 7, 3, 4, 5, 6, radians; left arm
first. ABB/RAPID/EGM: six robot axes ``rax_1..rax_6`` = axes 1-6 plus the elbow roll (axis 7) carried as the
*external* axis ``eax_a``; degrees (yumi_kinematics.md section 1). So per arm

    robax_deg = deg([p1, p2, p4, p5, p6, p7]),  extax_deg = deg([p3])
    phys      = rad([a1, a2, e_a, a3, a4, a5, a6])
"""

from __future__ import annotations

import numpy as np

from world.types import JointTrajectory

# Physical index of ABB robot axes 1..6 inside a 7-vector in physical order; the remaining index (2) is axis 7.
_ROBAX_FROM_PHYS = (0, 1, 3, 4, 5, 6)
_AXIS7_PHYS = 2

# Axis ranges of the IRB 14000 as read from a real controller over RWS and listed by ABB (yumi_kinematics.md 3 and 5),
# physical order, radians; identical for both arms.
Q_MIN_RAD = np.array([-2.94088, -2.50455, -2.94088, -2.15548, -5.06145, -1.53589, -3.99680])
Q_MAX_RAD = np.array([2.94088, 0.75922, 2.94088, 1.39626, 5.06145, 2.40855, 3.99680])
QD_MAX_RAD_S = np.array([3.14159, 3.14159, 3.14159, 3.14159, 6.98132, 6.98132, 6.98132])  # 180 / 400 deg/s
START_TOLERANCE_RAD = 1e-3  # world.interfaces.Robot contract: a trajectory starts within this of the robot


def phys_to_abb_deg(q_phys_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One arm, physical order, rad (7,) -> (robax (6,), extax (1,)) in degrees, as EGM and RAPID expect."""
    q = np.asarray(q_phys_rad, dtype=float).reshape(7)
    return np.rad2deg(q[list(_ROBAX_FROM_PHYS)]), np.rad2deg(q[[_AXIS7_PHYS]])


def abb_deg_to_phys(robax_deg: np.ndarray, axis7_deg: float) -> np.ndarray:
    """One arm, ABB axes 1-6 (degrees) and axis 7 (degrees) -> physical order, rad (7,)."""
    robax = np.asarray(robax_deg, dtype=float).reshape(6)
    q = np.empty(7)
    q[list(_ROBAX_FROM_PHYS)] = np.deg2rad(robax)
    q[_AXIS7_PHYS] = np.deg2rad(float(axis7_deg))
    return q


def trajectory_problems(traj: JointTrajectory, q_now: np.ndarray | None) -> list[str]:
    """Everything that forbids sending ``traj`` to the controller (empty list = fine). Nothing is clamped.

    The motion layer's limit check (``traj.is_checked``) is the gate; this is the controller-side second look:
    shapes, finite values, strictly increasing time, axis ranges, axis speeds and the start state.
    """
    problems: list[str] = []
    t, q, qd = np.asarray(traj.t_s), np.asarray(traj.q), np.asarray(traj.qd)
    if t.ndim != 1 or len(t) < 2 or q.shape != (len(t), 14) or qd.shape != (len(t), 14):
        return [f"shape: t_s {t.shape}, q {q.shape}, qd {qd.shape}; want (T,), (T, 14), (T, 14) with T >= 2"]
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(q)) and np.all(np.isfinite(qd))):
        return ["non-finite samples"]
    if abs(t[0]) > 1e-9 or np.any(np.diff(t) <= 0):
        problems.append("t_s must start at 0 and increase strictly")
    lo, hi, vmax = np.tile(Q_MIN_RAD, 2), np.tile(Q_MAX_RAD, 2), np.tile(QD_MAX_RAD_S, 2)
    for name, bad in (("below the axis range", q < lo - 1e-9), ("above the axis range", q > hi + 1e-9),
                      ("faster than the axis speed", np.abs(qd) > vmax + 1e-9)):
        if np.any(bad):
            i, j = np.argwhere(bad)[0]
            problems.append(f"joint {j} at sample {i} (t={t[i]:.3f} s) is {name}")
    if q_now is not None:
        err = float(np.max(np.abs(q[0] - np.asarray(q_now))))
        if err > START_TOLERANCE_RAD:
            problems.append(f"starts {err:.4f} rad away from the robot's joints (tolerance {START_TOLERANCE_RAD})")
    return problems


def sample(traj: JointTrajectory, t_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Linear interpolation of (q, qd) at ``t_s``, held at the ends. Returns two (14,) arrays."""
    t = np.asarray(traj.t_s)
    t_s = min(max(t_s, 0.0), float(t[-1]))
    i = int(np.clip(np.searchsorted(t, t_s, side="right") - 1, 0, len(t) - 2))
    a = (t_s - t[i]) / (t[i + 1] - t[i])
    q = (1 - a) * traj.q[i] + a * traj.q[i + 1]
    qd = (1 - a) * traj.qd[i] + a * traj.qd[i + 1]
    return np.asarray(q, dtype=float), np.asarray(qd, dtype=float)
