"""Inverse kinematics of one or both YuMi TCPs with PlaCo.

One PlaCo robot + solver per URDF per process (:func:`shared_ik`), reused across calls. Each call:

- seeds PlaCo's state with the given 14-vector (fingers and floating base fixed: ``mask_fbase`` + masked finger
  DoFs); an arm without a target is masked, so it keeps its seed exactly;
- frame tasks (position + orientation, soft, weight 1) on ``left_tcp``/``right_tcp``; a weak posture task toward a
  ready posture (default the SpeedFolding home) resolves the 7th DoF; a small |dq|^2 regularisation damps steps;
- hard joint limits and velocity limits with ``dt = step_dt_s``: every iteration moves each joint at most
  ``v_max * step_dt_s`` (0.157 rad on axes 1-3,7 at the default 0.05 s). That keeps consecutive solutions on one
  branch and keeps the hard collision constraint's QP feasible (PlaCo pitfall 2);
- optional PlaCo self-collision constraint on ``collisions.json`` (hard, margin/trigger below). Its distance
  queries cost ~1-2 ms per iteration on this URDF, so :meth:`IK.solve` first solves without it and re-solves with
  it only if the result is closer than the margin (checked with the fast numpy model in ``collision.py``).
  An infeasible QP (``RuntimeError``) is caught and the iteration retried with the constraint soft.

The result is within ``pos_tol_m``/``rot_tol_rad`` of every target or an :class:`IKError` -- never a silently wrong
pose.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import sys
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from skills.motion.errors import IKError
from world.types import ARMS, GRIPPER_MAX_OPENING_M, HOME_Q, JOINT_NAMES, TCP_FRAMES, arm_slice

log = logging.getLogger(__name__)
FINGERS = ("gripper_l_joint", "gripper_l_joint_m", "gripper_r_joint", "gripper_r_joint_m")


@dataclass(frozen=True)
class IKResult:
    q: np.ndarray  # (14,) rad
    residual: dict  # {arm: (position error m, orientation error rad)}
    iterations: int


def pose_error(T_a: np.ndarray, T_b) -> tuple[float, float]:
    """(position m, rotation angle rad) between two 4x4 poses (``T_b`` may be ``_flat(T)`` for speed)."""
    a = T_a.ravel().tolist()
    b = T_b if isinstance(T_b, list) else np.asarray(T_b).ravel().tolist()
    ep = math.sqrt((a[3] - b[3]) ** 2 + (a[7] - b[7]) ** 2 + (a[11] - b[11]) ** 2)
    tr = (a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[4] * b[4] + a[5] * b[5] + a[6] * b[6]
          + a[8] * b[8] + a[9] * b[9] + a[10] * b[10])  # trace(Ra^T Rb), unrolled (called per IK iteration)
    return ep, math.acos(min(1.0, max(-1.0, (tr - 1.0) / 2.0)))


@contextlib.contextmanager
def _quiet_stderr():
    """Silence C++ writes to stderr (fd 2) for the duration: PlaCo's load-time warning about the all-zero pose."""
    sys.stderr.flush()
    saved = os.dup(2)
    try:
        with open(os.devnull, "w") as devnull:
            os.dup2(devnull.fileno(), 2)
            yield
    finally:
        os.dup2(saved, 2)
        os.close(saved)


class IK:
    """PlaCo IK for the YuMi; see the module docstring. Not thread-safe (one per process via :func:`shared_ik`)."""

    def __init__(self, urdf: str | Path, posture: np.ndarray = HOME_Q, step_dt_s: float = 0.05,
                 pos_tol_m: float = 1e-4, rot_tol_rad: float = 1e-3, max_iters: int = 120,
                 posture_weight: float = 1e-5, collision_margin_m: float = 0.01, collision_trigger_m: float = 0.05):
        import placo  # heavy import, deferred

        self.urdf = str(urdf)
        with _quiet_stderr():  # PlaCo lists every pair that collides at q = 0 (a known self-collision pose)
            self.robot = placo.RobotWrapper(self.urdf)  # reads collisions.json next to the URDF
        self.q_index = np.array([self.robot.get_joint_offset(n) for n in JOINT_NAMES])  # into robot.state.q
        if not all(np.all(np.diff(self.q_index[s]) == 1) for s in (slice(0, 7), slice(7, 14))):
            raise ValueError("expected each arm's joints contiguous in PlaCo's q")
        self._run_l = slice(int(self.q_index[0]), int(self.q_index[0]) + 7)
        self._run_r = slice(int(self.q_index[7]), int(self.q_index[7]) + 7)
        self.pos_tol_m, self.rot_tol_rad, self.max_iters = pos_tol_m, rot_tol_rad, max_iters
        self.collision_margin_m, self.collision_trigger_m = collision_margin_m, collision_trigger_m
        self.limits = np.array([self.robot.get_joint_limits(n) for n in JOINT_NAMES])  # (14, 2)
        for n in FINGERS:  # fingers open: the widest gripper, as in the trajectory check's collision model
            self.robot.set_joint(n, GRIPPER_MAX_OPENING_M)
        s = self.solver = placo.KinematicsSolver(self.robot)
        s.mask_fbase(True)
        for n in FINGERS:
            s.mask_dof(n)
        s.enable_joint_limits(True)
        s.enable_velocity_limits(True)
        s.dt = step_dt_s
        self.tasks = {}
        for arm in ARMS:
            t = s.add_frame_task(TCP_FRAMES[arm], np.eye(4))
            t.configure(TCP_FRAMES[arm], "soft", 1.0, 1.0)
            self.tasks[arm] = t
        self.posture = s.add_joints_task()
        self.posture_weight = posture_weight
        self.posture.configure("posture", "soft", posture_weight)
        self.set_posture(posture)
        s.add_regularization_task(1e-4)
        self._masked: set[str] = set()
        self._active: tuple[str, ...] | None = None
        self._collision = None

    def set_posture(self, q14: np.ndarray) -> None:
        self.posture.set_joints({n: float(v) for n, v in zip(JOINT_NAMES, q14)})

    def _set_q(self, q14: np.ndarray) -> None:
        q = self.robot.state.q
        q[self._run_l] = q14[:7]
        q[self._run_r] = q14[7:]
        self.robot.update_kinematics()

    def _get_q(self) -> np.ndarray:
        return np.array(self.robot.state.q[self.q_index])

    def fk(self, q14: np.ndarray) -> dict[str, np.ndarray]:
        """{"left": T, "right": T} world poses of the TCPs (PlaCo)."""
        self._set_q(np.asarray(q14, dtype=float))
        return {arm: self.robot.get_T_world_frame(TCP_FRAMES[arm]) for arm in ARMS}

    def _mask_arms(self, active: tuple[str, ...]) -> None:
        if active == self._active:
            return
        self._active = active
        want = {n for arm in ARMS if arm not in active for n in JOINT_NAMES[arm_slice(arm)]}
        for n in self._masked - want:
            self.solver.unmask_dof(n)
        for n in want - self._masked:
            self.solver.mask_dof(n)
        self._masked = want
        for arm in ARMS:
            w = 1.0 if arm in active else 0.0
            self.tasks[arm].configure(TCP_FRAMES[arm], "soft", w, w)

    def _enable_collisions(self, on: bool, hard: bool = True) -> None:
        if on and self._collision is None:
            c = self._collision = self.solver.add_avoid_self_collisions_constraint()
            c.self_collisions_margin = self.collision_margin_m
            c.self_collisions_trigger = self.collision_trigger_m
        if self._collision is not None:
            if on:
                self._collision.configure("self_collisions", "hard" if hard else "soft", 1.0)
            else:
                self.solver.remove_constraint(self._collision)
                self._collision = None

    def solve_raw(self, targets: dict[str, np.ndarray], seed: np.ndarray, collisions: bool = False,
                  tol_scale: float = 1.0) -> IKResult:
        """Iterate from ``seed`` until converged (tolerances x ``tol_scale``) or stalled; no error raised (see
        ``residual``)."""
        ptol, rtol = self.pos_tol_m * tol_scale, self.rot_tol_rad * tol_scale
        active = tuple(a for a in ARMS if a in targets)
        if not active:
            raise ValueError(f"no target given; valid keys: {ARMS}")
        seed = np.asarray(seed, dtype=float)
        if not (np.all(seed >= self.limits[:, 0]) and np.all(seed <= self.limits[:, 1])):
            seed = np.clip(seed, self.limits[:, 0], self.limits[:, 1])
        self._set_q(seed)
        self._mask_arms(active)
        if collisions or self._collision is not None:
            self._enable_collisions(collisions)
        for arm in active:
            self.tasks[arm].T_world_frame = np.asarray(targets[arm], dtype=float)
        frames = {a: TCP_FRAMES[a] for a in active}
        flat = {a: np.asarray(targets[a], dtype=float).ravel().tolist() for a in active}
        history, it, soft, polish = [], 0, False, False
        res = {a: pose_error(self.robot.get_T_world_frame(f), flat[a]) for a, f in frames.items()}
        if max(ep / self.pos_tol_m + eo / self.rot_tol_rad for ep, eo in res.values()) < 50.0:
            self.posture.configure("posture", "soft", 0.0)  # seed within ~5 mm: polish from the first iteration
            polish = True
        try:
            for it in range(1, self.max_iters + 1):
                try:
                    self.solver.solve(True)
                except RuntimeError as e:  # infeasible QP: soften the collision constraint once, else give up
                    if not collisions or soft:
                        log.debug("IK QP failed (%s); returning the unconverged state", e)
                        break
                    log.debug("IK QP infeasible (%s); collision constraint made soft", e)
                    self._collision.configure("self_collisions", "soft", 1.0)
                    soft = True
                    continue
                self.robot.update_kinematics()
                res = {a: pose_error(self.robot.get_T_world_frame(f), flat[a]) for a, f in frames.items()}
                err = max(ep / self.pos_tol_m + eo / self.rot_tol_rad for ep, eo in res.values())
                if all(ep <= ptol and eo <= rtol for ep, eo in res.values()):
                    break
                if not polish and err < 50.0:  # within ~5 mm: drop the posture pull so it cannot bias the optimum
                    self.posture.configure("posture", "soft", 0.0)
                    polish = True
                history.append(err)
                if len(history) > 12 and history[-1] > 0.98 * history[-12]:
                    break  # stalled (joint limit, out of reach)
            q = self._get_q()
        finally:
            if polish:
                self.posture.configure("posture", "soft", self.posture_weight)
            if collisions:
                self._enable_collisions(False)
        return IKResult(q, res, it)

    def converged(self, result: IKResult, tol_scale: float = 1.0) -> bool:
        ptol, rtol = self.pos_tol_m * tol_scale, self.rot_tol_rad * tol_scale
        return bool(result.residual) and all(ep <= ptol and eo <= rtol for ep, eo in result.residual.values())

    def solve(self, targets: dict[str, np.ndarray], seed: np.ndarray, collision_check=None) -> IKResult:
        """IK or :class:`IKError`. ``collision_check(q) -> min distance`` (m) enables collision avoidance: a solution
        closer than ``collision_margin_m`` is re-solved with PlaCo's hard constraint; if that cannot reach the
        target, the first solution is kept when it still clears half the margin, else IKError."""
        r = self.solve_raw(targets, seed)
        if self.converged(r) and collision_check is not None:
            d = collision_check(r.q)
            if d < self.collision_margin_m:
                r2 = self.solve_raw(targets, seed, collisions=True)
                if self.converged(r2) and collision_check(r2.q) >= 0.5 * self.collision_margin_m:
                    r = r2
                elif d < 0.5 * self.collision_margin_m:
                    raise IKError(targets, r2.residual, "reached only self-colliding poses; nearest collision-free")
        if not self.converged(r):
            raise IKError({a: targets[a] for a in r.residual}, r.residual)
        return r


@lru_cache(maxsize=4)
def shared_ik(urdf: str, step_dt_s: float = 0.05) -> IK:
    """The per-process IK for ``urdf`` (PlaCo model construction costs ~50 ms; reuse it)."""
    return IK(urdf, step_dt_s=step_dt_s)
