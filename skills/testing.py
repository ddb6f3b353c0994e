"""Test doubles for robot-free tests of the primitives: a motion backend without IK and a robot that obeys it.

:class:`FakeMotion` encodes each arm's TCP pose directly in its 7 joints (x, y, z, qx, qy, qz, qw), so FK is exact
and "IK" always succeeds inside a reach sphere; trajectories are straight lines in that space, timed by the segment's
linear speed, and marked checked. :class:`FakeRobot` follows them; it holds cloth when it closes where
``cloth_at(xyz)`` is true and reports tension once the hands are farther apart than ``taut_width_m``.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

from skills.types import CartesianSegment, Speed
from world.interfaces import Robot
from world.types import ARMS, ExecutionResult, JointTrajectory


class FakeUnreachableError(Exception):
    pass


class FakeCollisionError(Exception):
    pass


class FakeIKError(Exception):
    """Stands in for the motion layer's IKError ("IK did not converge")."""


def _quat_from_R(R: np.ndarray) -> np.ndarray:
    w = np.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    x = np.sqrt(max(0.0, 1 + R[0, 0] - R[1, 1] - R[2, 2])) / 2
    y = np.sqrt(max(0.0, 1 - R[0, 0] + R[1, 1] - R[2, 2])) / 2
    z = np.sqrt(max(0.0, 1 - R[0, 0] - R[1, 1] + R[2, 2])) / 2
    x = np.copysign(x, R[2, 1] - R[1, 2])
    y = np.copysign(y, R[0, 2] - R[2, 0])
    z = np.copysign(z, R[1, 0] - R[0, 1])
    return np.array([x, y, z, w])


def _R_from_quat(q: np.ndarray) -> np.ndarray:
    x, y, z, w = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def encode(T: np.ndarray) -> np.ndarray:  # (7,)
    return np.r_[T[:3, 3], _quat_from_R(T[:3, :3])]


def decode(q7: np.ndarray) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = _R_from_quat(q7[3:])
    T[:3, 3] = q7[:3]
    return T


SHOULDER = {"left": np.array([0.05, 0.2, 0.4]), "right": np.array([0.05, -0.2, 0.4])}


class FakeMotion:
    """Implements skills.planning.MotionBackend without IK (see module doc)."""

    def __init__(self, dt_s: float = 0.02, reach_m: float = 0.8, min_hand_distance_m: float = 0.04,
                 fail_labels: tuple[str, ...] = ()):
        self.dt_s, self.reach_m, self.min_hand_distance_m = dt_s, reach_m, min_hand_distance_m
        self.fail_labels = fail_labels  # Cartesian segments whose label contains one of these fail with IK
        self.calls = 0

    def fk(self, q: np.ndarray) -> dict[str, np.ndarray]:
        return {"left": decode(q[:7]), "right": decode(q[7:])}

    def _traj(self, knots: list[np.ndarray], speed: Speed, label: str) -> JointTrajectory:
        pts = [knots[0]]
        for k in knots[1:]:
            if np.linalg.norm(k - pts[-1]) > 1e-9:
                pts.append(k)
        if len(pts) == 1:
            pts.append(pts[0])
        seg_t = [max(self.dt_s, max(np.linalg.norm(b[:3] - a[:3]), np.linalg.norm(b[7:10] - a[7:10]))
                     / speed.linear_mps) for a, b in zip(pts[:-1], pts[1:])]
        t = np.r_[0.0, np.cumsum(seg_t)]
        q = np.array(pts)
        for a in range(len(q) - 1):  # keep quaternion hemispheres consistent for interpolation
            for s in (slice(3, 7), slice(10, 14)):
                if np.dot(q[a, s], q[a + 1, s]) < 0:
                    q[a + 1, s] *= -1
        qd = np.gradient(q, t, axis=0) if len(t) > 1 else np.zeros_like(q)
        traj = JointTrajectory(t, q, qd, label=label)
        return JointTrajectory(t, q, qd, checked_fingerprint=traj.fingerprint(), label=label)

    def plan_segment(self, segment: CartesianSegment, q_start: np.ndarray) -> JointTrajectory:
        self.calls += 1
        if any(f in segment.label for f in self.fail_labels):
            raise FakeIKError(f"IK did not converge on {segment.label!r}")
        n = max(len(w) for w in segment.waypoints.values())
        knots = [np.asarray(q_start, dtype=float)]
        for i in range(n):
            q = knots[-1].copy()
            for arm, wps in segment.waypoints.items():
                T = wps[min(i, len(wps) - 1)]
                if np.linalg.norm(T[:3, 3] - SHOULDER[arm]) > self.reach_m:
                    raise FakeUnreachableError(f"{arm} target {T[:3, 3].round(3)} out of reach")
                q[slice(0, 7) if arm == "left" else slice(7, 14)] = encode(T)
            if np.linalg.norm(q[:3] - q[7:10]) < self.min_hand_distance_m:
                raise FakeCollisionError("hands collide")
            knots.append(q)
        return self._traj(knots, segment.speed, segment.label)

    def ik(self, targets: dict[str, np.ndarray], seed: np.ndarray) -> np.ndarray:
        q = np.asarray(seed, dtype=float).copy()
        for arm, T in targets.items():
            if np.linalg.norm(T[:3, 3] - SHOULDER[arm]) > self.reach_m:
                raise FakeUnreachableError(f"{arm} target {T[:3, 3].round(3)} out of reach")
            q[slice(0, 7) if arm == "left" else slice(7, 14)] = encode(T)
        return q

    def plan_joint(self, q_goal, q_start, speed: Speed, label: str) -> JointTrajectory:
        self.calls += 1
        return self._traj([np.asarray(q_start, float), np.asarray(q_goal, float)], speed, label)


def fake_home_q() -> np.ndarray:
    from skills.geometry import top_down
    return np.r_[encode(top_down(0.40, 0.35, 0.365, np.pi)), encode(top_down(0.40, -0.35, 0.3325, np.pi))]


class FakeRobot(Robot):
    def __init__(self, cloth_at: Callable[[np.ndarray], bool] = lambda p: p[2] < 0.06,
                 taut_width_m: float | None = None, q0: np.ndarray | None = None):
        self.q = fake_home_q() if q0 is None else q0.copy()
        self.t = 0.0
        self.cloth_at, self.taut_width_m = cloth_at, taut_width_m
        self.held = {a: False for a in ARMS}
        self.executed: list[str] = []

    def connect(self) -> None: ...

    def disconnect(self) -> None: ...

    def joint_positions(self) -> np.ndarray:
        return self.q.copy()

    def _width(self, q) -> float:
        return float(np.linalg.norm(q[:3] - q[7:10]))

    def execute(self, traj: JointTrajectory, *, stop_on_tension_n: float | None = None) -> ExecutionResult:
        if not traj.is_checked:
            return ExecutionResult(False, "refused")
        if np.max(np.abs(traj.q[0] - self.q)) > 1e-3:
            return ExecutionResult(False, "refused")
        self.executed.append(traj.label)
        t0 = self.t
        if stop_on_tension_n is not None and self.taut_width_m is not None and all(self.held.values()):
            ts = np.linspace(0, traj.duration_s, 200)
            for tk in ts:
                q = np.array([np.interp(tk, traj.t_s, traj.q[:, j]) for j in range(14)])
                if self._width(q) > self.taut_width_m:
                    self.q, self.t = q, t0 + tk
                    return ExecutionResult(True, "", tk, q.copy(), {"stopped_on_tension": True})
        self.q = traj.q[-1].copy()
        self.t += traj.duration_s
        return ExecutionResult(True, "", traj.duration_s, self.q.copy())

    def set_gripper(self, arm: str, closed: bool, all_layers: bool = False) -> bool:
        self.t += 0.3
        s = slice(0, 3) if arm == "left" else slice(7, 10)
        self.held[arm] = bool(closed and self.cloth_at(self.q[s]))
        return self.held[arm]

    def holding(self, arm: str) -> bool:
        return self.held[arm]

    def tension(self) -> float:
        return 0.0

    def now(self) -> float:
        return self.t

    def wait(self, duration_s: float) -> None:
        self.t += duration_s
