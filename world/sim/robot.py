"""SimRobot: the YuMi in the PyBullet scene, kinematically following checked joint trajectories."""

from __future__ import annotations

import logging

import numpy as np

from world.errors import ClothUnstableError, InvalidParameterError
from world.interfaces import Robot
from world.sim.scene import Scene
from world.types import ARMS, ExecutionResult, JointTrajectory

log = logging.getLogger(__name__)
START_TOL_RAD = 1e-3


class SimRobot(Robot):
    """Joint positions are set exactly (resetJointState) at every physics step, interpolated linearly between the
    trajectory's samples; the gripper bodies follow the TCPs; the cloth is stepped at the physics dt in between."""

    def __init__(self, scene: Scene):
        self.scene = scene
        self.last_error: ClothUnstableError | None = None

    def connect(self) -> None:
        self.scene.connect()

    def disconnect(self) -> None:
        self.scene.disconnect()

    def joint_positions(self) -> np.ndarray:
        return self.scene.q.copy()

    def now(self) -> float:
        return self.scene.now()

    def holding(self, arm: str) -> bool:
        self._check_arm(arm)
        return self.scene.grippers[arm].holding

    def tension(self) -> float:
        return self.scene.tension()

    def _check_arm(self, arm: str) -> None:
        if arm not in ARMS:
            raise InvalidParameterError("arm", arm, f"one of {', '.join(ARMS)}")

    def _targets(self) -> dict:
        return {a: self.scene.tcp_pose(a) for a in ARMS}

    def _run_steps(self, n: int) -> None:
        targets = self._targets()
        for _ in range(n):
            self.scene.step(targets)

    def wait(self, duration_s: float) -> None:
        """Arms still; the cloth settles (or sleeps: frozen steps cost nothing)."""
        self._run_steps(int(round(max(0.0, duration_s) / self.scene.dt_s)))

    def set_gripper(self, arm: str, closed: bool, all_layers: bool = False) -> bool:
        self._check_arm(arm)
        half = int(round(0.5 * self.scene.params.gripper_actuation_s / self.scene.dt_s))
        self._run_steps(half)
        if closed:
            self.scene.close_gripper(arm, all_layers=all_layers)
        else:
            self.scene.open_gripper(arm)
        self._run_steps(half)
        return self.holding(arm)

    def execute(self, traj: JointTrajectory, *, stop_on_tension_n: float | None = None) -> ExecutionResult:
        sc = self.scene
        t0 = sc.now()
        q = np.asarray(traj.q, dtype=float)
        if not traj.is_checked:
            return ExecutionResult(False, "refused", 0.0, sc.q.copy(), {"why": "trajectory is not limit-checked"})
        if q.ndim != 2 or q.shape[1] != 14 or len(q) != len(traj.t_s) or len(q) == 0:
            return ExecutionResult(False, "refused", 0.0, sc.q.copy(), {"why": f"bad shape q{q.shape}"})
        err = float(np.abs(q[0] - sc.q).max())
        if err > START_TOL_RAD:
            return ExecutionResult(False, "refused", 0.0, sc.q.copy(),
                                   {"why": f"trajectory starts {err:.4f} rad from the current joints"})
        t = np.asarray(traj.t_s, dtype=float)
        qd = np.asarray(traj.qd, dtype=float)
        dt = sc.dt_s
        # free space fast path: nothing holds the cloth and it rests -> only the end state matters (FK only)
        if sc.frozen and not sc.holding_any and stop_on_tension_n is None:
            n = int(round(t[-1] / dt))
            sc.steps += n
            sc.set_q(q[-1])
            for a in ARMS:
                g = sc.grippers[a]
                g.pos, g.orn = sc.tcp_pose(a)
            return ExecutionResult(True, "", sc.now() - t0, sc.q.copy(), {"fast_path": True})
        k_end = int(round(t[-1] / dt))
        try:
            for k in range(1, k_end + 1):
                tk = k * dt
                i = min(int(np.searchsorted(t, tk, side="right")) - 1, len(t) - 2) if len(t) > 1 else 0
                if len(t) > 1:
                    s = np.clip((tk - t[i]) / (t[i + 1] - t[i]), 0.0, 1.0)
                    sc.set_q(q[i] + s * (q[i + 1] - q[i]), qd[i])
                else:
                    sc.set_q(q[0])
                sc.step(self._targets())
                if stop_on_tension_n is not None and sc.tension() > stop_on_tension_n:
                    sc.set_q(sc.q)  # stop at rest where we are
                    return ExecutionResult(True, "", sc.now() - t0, sc.q.copy(),
                                           {"stopped_on_tension": True, "tension_n": sc.tension()})
            sc.set_q(q[-1])
        except ClothUnstableError as e:
            self.last_error = e
            log.warning("cloth unstable during %r: %s", traj.label, e)
            return ExecutionResult(False, "cloth_unstable", sc.now() - t0, sc.q.copy(), {"error": str(e)})
        return ExecutionResult(True, "", sc.now() - t0, sc.q.copy(), {})
