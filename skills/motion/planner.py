"""MotionPlanner: IK, Cartesian and joint motions timed by TOPP-RA, limit-checked. The public face of the layer."""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from skills.motion.cartesian import Line, track_line
from skills.motion.checks import TrajectoryChecker
from skills.motion.collision import CollisionModel
from skills.motion.errors import LimitViolation, PlanRefused
from skills.motion.ik import IK, IKResult, shared_ik
from skills.motion.kinematics import BatchFK
from skills.motion.speeds import ACCEL_LIMITS, FULL_SPEED, TIMING_SAFETY, Speed
from skills.motion.timing import time_path
from world.types import ARMS, GRIPPER_MAX_OPENING_M, JointTrajectory, arm_slice
from world.yumi import COLLISIONS_PATH, FINGER_JOINTS, URDF_PATH

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class Waypoint:
    """One straight-line Cartesian segment: each given TCP moves from where it is to its 4x4 world pose.

    An arm left ``None`` holds its joints. ``speed`` caps the TCP speed of the moving arms on this segment.
    ``zone_m`` > 0 blends the corner at this waypoint's end into the next segment (an ABB zone, e.g. z50 = 0.05 m):
    the path leaves the straight lines where its TCPs come within that distance of the waypoint (at most 0.4 of
    either segment's length) and passes it without stopping, on one spline through the lines' knots either side.
    A corner is blended only when the same arms move on both segments; the last waypoint always stops.
    """

    left: np.ndarray | None = None
    right: np.ndarray | None = None
    speed: Speed = FULL_SPEED
    label: str = ""
    zone_m: float = 0.0

    def targets(self) -> dict[str, np.ndarray]:
        return {a: np.asarray(getattr(self, a), dtype=float) for a in ARMS if getattr(self, a) is not None}


@dataclass(frozen=True)
class PlannedMotion:
    """A checked trajectory plus where its waypoints are (sample indices; the robot is at rest there)."""

    trajectory: JointTrajectory
    waypoint_samples: np.ndarray  # (K+1,): start, then the end of every kept segment
    knots: list = field(default_factory=list)  # per segment: (K_i, 14) joint knots (for inspection / plots)


_I3, _ROW3 = np.eye(3), np.array([0.0, 0.0, 0.0, 1.0])


def _validate_pose(T, where: str) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape != (4, 4) or not np.isfinite(T).all() or np.abs(T[:3, :3].T @ T[:3, :3] - _I3).max() > 1e-6 \
            or np.abs(T[3] - _ROW3).max() > 0 or np.linalg.det(T[:3, :3]) < 0:
        raise PlanRefused(f"{where}: target must be a 4x4 rigid transform (orthonormal rotation, last row 0 0 0 1)")
    return T


class MotionPlanner:
    """Plans checked, timed joint trajectories for the YuMi from TCP waypoints or joint goals.

    ``dt_s`` is the control period of the trajectories (the world's control rate; default 250 Hz). The PlaCo model,
    batched FK and collision model are built once per (urdf, dt) and shared in the process (:func:`planner_for`).
    """

    def __init__(self, urdf: str | Path = URDF_PATH, collisions: str | Path | None = None, dt_s: float = 0.004,
                 accel_limits: np.ndarray = ACCEL_LIMITS, collision_margin_m: float = 0.005,
                 finger_opening_m: float = GRIPPER_MAX_OPENING_M):
        if not dt_s > 0:
            raise PlanRefused(f"dt_s must be > 0, got {dt_s!r}")
        self.urdf = Path(urdf)
        collisions = Path(collisions) if collisions is not None else self.urdf.parent / COLLISIONS_PATH.name
        self.dt_s = float(dt_s)
        self.collisions_path = collisions
        self.ik_solver: IK = shared_ik(str(self.urdf))
        fingers = {n: finger_opening_m for pair in FINGER_JOINTS.values() for n in pair}
        self.batch_fk = BatchFK(self.urdf, fingers)  # fingers open: the widest gripper for collisions
        self.collisions = CollisionModel(self.batch_fk, collisions)
        self.limits, self.vmax = self.batch_fk.joint_limits()
        self.amax = np.asarray(accel_limits, dtype=float)
        self.checker = TrajectoryChecker(self.batch_fk, self.collisions, self.limits, self.vmax, collision_margin_m)

    # -- kinematics --------------------------------------------------------------------------------------------
    def fk(self, q: np.ndarray) -> dict[str, np.ndarray]:
        """{"left": T, "right": T}: world 4x4 poses of left_tcp / right_tcp for one 14-vector."""
        return self.ik_solver.fk(np.asarray(q, dtype=float))

    def min_distance(self, q: np.ndarray) -> float:
        """Smallest signed self-collision distance (m) of one configuration over the collision pairs."""
        return float(self.collisions.min_distance(np.asarray(q, float)[None])[0][0])

    def ik(self, targets: dict[str, np.ndarray], seed: np.ndarray, avoid_collisions: bool = True) -> IKResult:
        """Joint configuration reaching ``targets`` ({"left"/"right": 4x4 TCP pose}) from ``seed`` (14,).

        Arms without a target keep their seed. Raises :class:`IKError` (target, residual) when not reachable
        within 0.1 mm / 1 mrad, or when only self-colliding solutions are found.
        """
        targets = {a: _validate_pose(T, f"ik target {a!r}") for a, T in targets.items()}
        unknown = set(targets) - set(ARMS)
        if unknown:
            raise PlanRefused(f"unknown arm(s) {sorted(unknown)}; valid: {ARMS}")
        check = self.min_distance if avoid_collisions else None
        return self.ik_solver.solve(targets, seed, collision_check=check)

    # -- motions -----------------------------------------------------------------------------------------------
    def plan_cartesian(self, segments: list[Waypoint | dict], q_start: np.ndarray, label: str = "") -> JointTrajectory:
        """Straight-line TCP segments -> one checked JointTrajectory (rest at the start, every waypoint, the end)."""
        return self.plan_cartesian_detailed(segments, q_start, label).trajectory

    def plan_cartesian_detailed(self, segments: list[Waypoint | dict], q_start: np.ndarray,
                                label: str = "") -> PlannedMotion:
        """As :meth:`plan_cartesian`, plus the waypoint sample indices and the joint knots.

        Fast path: IK without collision constraints, then the full check. If the check finds a self-collision,
        the segment it is in is re-planned with PlaCo's hard self-collision constraint in its IK (about 10x slower),
        up to 3 segments, then every segment; a violation that remains is raised."""
        careful: set[int] | bool = set()
        while True:
            try:
                return self._plan_cartesian(segments, q_start, label, collisions=careful)
            except LimitViolation as e:
                if e.kind != "collision" or careful is True:
                    raise
                log.info("plan collides (%s); collision-aware IK for segment %s", e, e.segment)
                if e.segment is None or e.segment in careful or len(careful) >= 3:
                    careful = True
                else:
                    careful.add(e.segment)

    def _plan_cartesian(self, segments, q_start, label, collisions: set[int] | bool = False) -> PlannedMotion:
        q0 = self._validate_q(q_start)
        if not segments:
            raise PlanRefused("no segments given")
        T_cur = self.fk(q0)
        q_cur = q0
        lams, knots_q, speeds, arms, kept, lengths, zones = [], [], [], [], [], [], []
        for k, seg in enumerate(segments):
            if isinstance(seg, dict):
                seg = Waypoint(**seg)
            targets = {a: _validate_pose(T, f"segment {k} {a}") for a, T in seg.targets().items()}
            if not targets:
                raise PlanRefused("segment has no target (give left and/or right)", k)
            if not np.isfinite(seg.zone_m) or seg.zone_m < 0:  # before any IK is spent on the segment
                raise PlanRefused(f"segment {k}: zone_m must be a distance >= 0 (m), got {seg.zone_m!r}", k)
            lines = {a: Line(T_cur[a], targets[a]) for a in targets}
            careful = collisions if isinstance(collisions, bool) else k in collisions
            lam, q = track_line(self.ik_solver, lines, q_cur, segment=k, collisions=careful)
            chord = np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))]
            keep = np.r_[True, np.diff(chord) > 1e-7]
            lam, q = np.asarray(lam, float)[keep], q[keep]
            if len(q) < 2:  # already there
                T_cur.update(targets)
                continue
            kept.append(k)
            lams.append(lam)
            knots_q.append(q)
            speeds.append(seg.speed)
            arms.append(tuple(targets))
            lengths.append(max(line.length_m for line in lines.values()))
            zones.append(float(seg.zone_m))
            q_cur = q[-1]
            T_cur = self.fk(q_cur)
        if not knots_q:
            raise PlanRefused("every segment ends where it starts; nothing to plan")
        knots_s, knots_q, blended = blend_corners(lams, knots_q, lengths, zones, arms)
        try:
            return self._finish(knots_s, knots_q, speeds, arms, label, blended=blended)
        except LimitViolation as e:
            if e.segment is not None:
                e.segment = kept[e.segment]  # index into the caller's segments
            raise

    def plan_joint(self, q_goal: np.ndarray, q_start: np.ndarray, speed: Speed = FULL_SPEED,
                   velocity_scale: float = 1.0, label: str = "", check_workspace: bool = True) -> JointTrajectory:
        """Joint-space straight line q_start -> q_goal (e.g. go home), TCP speed capped by ``speed`` on both arms."""
        q0, q1 = self._validate_q(q_start), self._validate_q(q_goal)
        if not 0 < velocity_scale <= 1:
            raise PlanRefused(f"velocity_scale must be in (0, 1], got {velocity_scale!r}")
        length = float(np.linalg.norm(q1 - q0))
        if length < 1e-9:
            raise PlanRefused("q_goal equals q_start; nothing to plan")
        moving = tuple(a for a in ARMS if np.abs(q1[arm_slice(a)] - q0[arm_slice(a)]).max() > 1e-9)
        return self._finish([np.array([0.0, length])], [np.vstack([q0, q1])], [speed], [moving], label,
                            velocity_scale, check_workspace).trajectory

    def plan_joint_around(self, q_goal: np.ndarray, q_start: np.ndarray, speed: Speed = FULL_SPEED,
                          label: str = "", clearances_m: tuple[float, ...] = (0.01, 0.02),
                          seed: int = 0) -> JointTrajectory:
        """A joint-space path q_start -> q_goal around self-collisions and outside-workspace poses (RRT-Connect,
        ``skills.motion.joint_path``), timed like ``plan_joint`` and limit-checked. Each clearance is tried in turn
        (a larger one when the timed spline cut a corner too close). Raises :class:`PlanRefused` when none works."""
        from skills.motion.joint_path import NoPath, PathParams, densify, rrt_connect

        q0, q1 = self._validate_q(q_start), self._validate_q(q_goal)
        if float(np.linalg.norm(q1 - q0)) < 1e-9:
            raise PlanRefused("q_goal equals q_start; nothing to plan")
        lo, hi = self.checker.workspace_box()
        errors = []
        for clearance in clearances_m:
            def valid(Q, clearance=clearance):
                Q = np.atleast_2d(Q)
                # the clearance grows from 0 at the start over ESCAPE_RAD: a start inside it (arms tangled a few
                # mm beyond the check's margin) can still move away
                ramp = np.clip(np.linalg.norm(Q - q0, axis=1) / ESCAPE_RAD, 0.0, 1.0)
                ok = self.collisions.min_distance(Q)[0] >= self.checker.collision_margin_m + clearance * ramp
                for T in self.batch_fk.tcp(Q).values():
                    p = T[:, :3, 3]
                    ok &= np.all((p >= lo) & (p <= hi), axis=1)
                return ok

            try:
                path = rrt_connect(q0, q1, self.limits, valid, PathParams(seed=seed))
                knots = densify(path, 0.1)
                s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(knots, axis=0), axis=1))])
                return self._finish([s], [knots], [speed], [ARMS], label).trajectory
            except (NoPath, PlanRefused) as e:  # PlanRefused: a limit violation or a stalled timing
                errors.append(f"clearance {clearance * 100:.0f} cm: {e}")
        raise PlanRefused("no joint path around the obstacles: " + "; ".join(errors))

    def check(self, traj: JointTrajectory, check_workspace: bool = True) -> JointTrajectory:
        """Run the limit check on any trajectory; returns it with ``checked_fingerprint`` set or raises."""
        return self.checker.check(traj, check_workspace=check_workspace)

    # -- internals ---------------------------------------------------------------------------------------------
    def _validate_q(self, q) -> np.ndarray:
        q = np.asarray(q, dtype=float)
        if q.shape != (14,) or not np.all(np.isfinite(q)):
            raise PlanRefused(f"joint vector must be 14 finite values (JOINT_NAMES order), got shape {q.shape}")
        lo, hi = self.limits[:, 0], self.limits[:, 1]
        if np.any(q < lo - 1e-9) or np.any(q > hi + 1e-9):
            j = int(np.argmax((q < lo - 1e-9) | (q > hi + 1e-9)))
            raise PlanRefused(f"joint {j} = {q[j]:.4f} rad outside its limits [{lo[j]:.4f}, {hi[j]:.4f}]")
        return q

    def _finish(self, knots_s, knots_q, speeds, arms, label, velocity_scale=1.0, check_workspace=True,
                blended=None):
        args = (knots_s, knots_q, speeds, arms, label, velocity_scale, check_workspace)
        try:
            return self._time_and_check(*args, False, blended)
        except LimitViolation as e:
            if e.kind != "joint_position":
                raise
            # the natural spline overshoots between knots that respect the limit: monotone segments cannot
            return self._time_and_check(*args, True, blended)

    def _time_and_check(self, knots_s, knots_q, speeds, arms, label, velocity_scale, check_workspace, monotone,
                        blended=None):
        timed = time_path(self.batch_fk, knots_s, knots_q, speeds, arms, self.vmax * velocity_scale, self.amax,
                          self.dt_s, TIMING_SAFETY, monotone=monotone, blended=blended)
        traj = JointTrajectory(timed.t_s, timed.q, timed.qd, label=label)
        limits = {}
        for arm in ARMS:
            lim = np.full(len(timed.t_s), np.inf)
            for k, (a, b) in enumerate(zip(timed.waypoint_samples[:-1], timed.waypoint_samples[1:])):
                if arm in arms[k]:
                    lim[a:b + 1] = speeds[k].linear_mps
            limits[arm] = lim
        try:
            checked = self.checker.check(traj, tcp_speed_limits=limits, check_workspace=check_workspace)
        except LimitViolation as e:  # which segment: for the collision-aware re-plan
            e.segment = int(np.clip(np.searchsorted(timed.waypoint_samples, e.sample) - 1, 0, len(knots_q) - 1))
            raise
        return PlannedMotion(checked, timed.waypoint_samples, list(knots_q))


MAX_ZONE_FRACTION = 0.4  # a zone covers at most this fraction of either segment (ABB: half)
MIN_ZONE_M = 1e-3  # smaller zones are corners the robot stops at
BLEND_MARKS = (1.0, 1.5, 2.0, 3.0)  # knots kept at these multiples of a zone's radius from its corner


def blend_corners(lams: list[np.ndarray], knots_q: list[np.ndarray], lengths: list[float], zones: list[float],
                  arms: list[tuple[str, ...]]) -> tuple[list[np.ndarray], list[np.ndarray], list[bool]]:
    """Cut each blended corner out of the segments' knots and parametrise the path by joint-space chord.

    Segment k has knots ``knots_q[k]`` at line parameters ``lams[k]`` (0 at its start, 1 at its waypoint), TCP length
    ``lengths[k]`` (its longest line) and zone radius ``zones[k]`` at its end. The corner after k is blended when the
    zone is at least MIN_ZONE_M (after capping it at MAX_ZONE_FRACTION of both segments) and both move the same arms:
    then the knots within the zone radius of the corner (in line parameter: the TCPs move straight) are dropped and
    knots put at BLEND_MARKS times the radius either side (interpolated joint-linearly between the line's knots,
    which track_line keeps within its tolerance of the line), so the spline through them rounds the corner close
    to it and runs along the lines outside it. Returns (knots_s, knots_q, blended)."""
    K = len(knots_q)
    cut = [0.0] * (K - 1)  # per corner: the zone radius in metres (0: a stop)
    for k in range(K - 1):
        r = min(zones[k], MAX_ZONE_FRACTION * lengths[k], MAX_ZONE_FRACTION * lengths[k + 1])
        cut[k] = r if r >= MIN_ZONE_M and arms[k] == arms[k + 1] else 0.0
    out_q = []
    for k in range(K):
        lam, q = np.asarray(lams[k], float), np.asarray(knots_q[k], float)
        a = cut[k - 1] / lengths[k] if k > 0 and cut[k - 1] else 0.0  # cut from the start (line parameter)
        b = cut[k] / lengths[k] if k < K - 1 and cut[k] else 0.0  # cut from the end
        if a or b:
            marks = [a * m for m in BLEND_MARKS if a] + [1.0 - b * m for m in BLEND_MARKS if b]
            marks = [m for m in marks if a - 1e-12 <= m <= 1.0 - b + 1e-12]
            inside = (lam >= a - 1e-12) & (lam <= 1.0 - b + 1e-12)  # the start / end knot stays where not cut
            new_lam = np.unique(np.r_[lam[inside], marks])
            q = np.column_stack([np.interp(new_lam, lam, q[:, j]) for j in range(q.shape[1])])
            q = q[np.r_[True, np.linalg.norm(np.diff(q, axis=0), axis=1) > 1e-7]]  # marks on top of knots
        out_q.append(q)
    knots_s, s_end = [], 0.0
    for k, q in enumerate(out_q):
        start = s_end + (float(np.linalg.norm(q[0] - out_q[k - 1][-1])) if k else 0.0)
        s = start + np.r_[0.0, np.cumsum(np.linalg.norm(np.diff(q, axis=0), axis=1))]
        knots_s.append(s)
        s_end = float(s[-1])
    return knots_s, out_q, [c > 0 for c in cut]


ESCAPE_RAD = 0.5  # plan_joint_around: joint-space distance from the start over which the clearance ramps up


@lru_cache(maxsize=4)
def planner_for(urdf: str = str(URDF_PATH), dt_s: float = 0.004) -> MotionPlanner:
    """A process-wide MotionPlanner per (urdf, dt_s)."""
    return MotionPlanner(urdf=urdf, dt_s=dt_s)
