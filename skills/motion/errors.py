"""Errors of the motion layer. Each carries its data; the message is built in ``__init__``."""

from __future__ import annotations

import numpy as np


class MotionError(Exception):
    """Base of every error raised by ``skills.motion``."""


class IKError(MotionError):
    """No joint configuration reaches ``target`` within tolerance.

    target: {"left"/"right": (4, 4) world pose of the TCP}; residual: {arm: (position m, orientation rad)}.
    """

    def __init__(self, target: dict, residual: dict, reason: str = "did not converge"):
        self.target, self.residual, self.reason = target, residual, reason
        parts = []
        for arm, (ep, eo) in residual.items():
            xyz = np.round(np.asarray(target[arm])[:3, 3], 4).tolist()
            parts.append(f"{arm} TCP at {xyz}: residual {ep * 1e3:.2f} mm / {np.degrees(eo):.2f} deg")
        super().__init__(f"IK {reason}: " + "; ".join(parts))


class PlanRefused(MotionError):
    """A motion request that cannot be planned (bad input, discontinuous IK, TOPP-RA infeasible, ...)."""

    def __init__(self, reason: str, segment: int | None = None):
        self.reason, self.segment = reason, segment
        where = f" (segment {segment})" if segment is not None else ""
        super().__init__(f"plan refused{where}: {reason}")


class LimitViolation(PlanRefused):
    """A trajectory sample breaks a limit. ``kind`` in joint_position | joint_velocity | tcp_speed | workspace |
    collision | shape; ``sample`` is its index, ``name`` the joint / arm / link pair, ``value`` vs ``limit``."""

    def __init__(self, kind: str, sample: int, name: str, value: float, limit: float, t_s: float | None = None):
        self.kind, self.sample, self.name, self.value, self.limit, self.t_s = kind, sample, name, value, limit, t_s
        at = f" at t={t_s:.3f} s" if t_s is not None else ""
        super().__init__(f"{kind} limit violated at sample {sample}{at}: {name} = {value:.5g} (limit {limit:.5g})")
