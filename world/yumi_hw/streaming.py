"""Stream a timed joint trajectory to both arms over EGM, in lockstep with the controller's feedback.

The controller clocks the loop: every cycle waits for fresh feedback from *both* arms (the watchdog: at most
``watchdog_timeout_s``; repeated datagrams are not fresh), then sends both arms the sample of the same trajectory
time, so the arms cannot drift apart by more than one EGM period. Feedback whose controller clock falls behind ours
by more than ``max_feedback_lag_s`` (late, queued or slowed feedback) also stops the stream. Trajectory time comes from the controller's own clock (``EgmHeader.tm``) scaled
by the speed ratio, so a slow or late Python cycle skips samples instead of slowing or stretching the motion.
Any problem ends the stream with a reason; the caller (:class:`world.yumi_hw.robot.YumiRobot`) then stops the arms.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from world.types import JointTrajectory
from world.yumi_hw.config import EgmConfig
from world.yumi_hw.egm_channel import EgmChannel, Feedback, wait_readable
from world.yumi_hw.joints import START_TOLERANCE_RAD, sample

ARMS = ("left", "right")


@dataclass(frozen=True)
class StreamResult:
    ok: bool
    reason: str  # "" | "refused" | "timeout" | "hardware"
    message: str
    controller_time_s: float  # robot time from the first feedback to the end
    cycles: int
    q_final: np.ndarray | None  # (14,) last measured joints
    max_tracking_error_rad: float


def next_feedback(channels: dict[str, EgmChannel], timeout_s: float, after_tm: dict[str, int] | None = None
                  ) -> tuple[dict[str, Feedback], list[str]]:
    """Fresh feedback from every arm within ``timeout_s``: newer than ``after_tm`` (controller clock), so repeated
    or reordered datagrams do not count. Returns (feedback by arm, arms without fresh feedback)."""
    deadline = time.monotonic() + timeout_s
    fresh: dict[str, Feedback] = {}
    while len(fresh) < len(channels):
        remaining = deadline - time.monotonic()
        if remaining <= 0:
            break
        for ch in wait_readable([ch for a, ch in channels.items() if a not in fresh], remaining):
            fb = ch.drain()
            if fb is not None and (after_tm is None or fb.tm_ms > after_tm[ch.arm]):
                fresh[ch.arm] = fb
    return fresh, [a for a in channels if a not in fresh]


def _both(fb: dict[str, Feedback]) -> np.ndarray:
    return np.concatenate([fb["left"].q_rad, fb["right"].q_rad])


def stream(channels: dict[str, EgmChannel], traj: JointTrajectory, cfg: EgmConfig, speed_ratio: float,
           on_cycle: Callable[[int, float, np.ndarray], None] | None = None) -> StreamResult:
    """Run ``traj`` (already checked) on both arms. EGM must have been started; returns how it ended."""
    fb, silent = next_feedback(channels, cfg.start_timeout_s)
    if silent:
        return StreamResult(False, "timeout", f"no EGM feedback from the {' and '.join(silent)} arm within "
                            f"{cfg.start_timeout_s} s of the start signal", 0.0, 0, None, 0.0)
    q_meas = _both(fb)
    start_err = float(np.max(np.abs(q_meas - traj.q[0])))
    if start_err > START_TOLERANCE_RAD:
        return StreamResult(False, "refused", f"EGM reports the arms {start_err:.4f} rad from the trajectory start",
                            0.0, 0, q_meas, 0.0)
    dt, tm0 = cfg.period_s, {a: fb[a].tm_ms for a in ARMS}
    duration_ctrl_s = traj.duration_s / speed_ratio
    max_cycles = int(3 * (duration_ctrl_s + cfg.settle_timeout_s) / dt) + 1000
    wall_deadline = time.monotonic() + 3 * (duration_ctrl_s + cfg.settle_timeout_s) + 5.0
    q_prev, q_end, max_err = traj.q[0], traj.q[-1], 0.0
    t_ctrl, settle_since, wall0 = 0.0, None, time.monotonic()

    def end(ok, reason, message, cycle):
        return StreamResult(ok, reason, message, t_ctrl, cycle, q_meas, max_err)

    for cycle in range(max_cycles):
        for a in ARMS:
            if not fb[a].motors_on:
                return end(False, "hardware", f"{a} arm: motors are off (e-stop or guard stop?)", cycle)
            if not fb[a].rapid_running:
                return end(False, "hardware", f"{a} arm: RAPID stopped during the motion", cycle)
        elapsed = {a: (fb[a].tm_ms - tm0[a]) / 1000.0 for a in ARMS}
        if abs(elapsed["left"] - elapsed["right"]) > cfg.watchdog_timeout_s:
            return end(False, "timeout", f"arm feedback out of step by "
                       f"{abs(elapsed['left'] - elapsed['right']):.3f} s", cycle)
        t_ctrl, q_meas = min(elapsed.values()), _both(fb)
        lag_s = (time.monotonic() - wall0) - t_ctrl
        if lag_s > cfg.max_feedback_lag_s:
            return end(False, "timeout", f"EGM feedback lagging: the controller clock is {lag_s:.3f} s behind ours "
                       f"(limit {cfg.max_feedback_lag_s} s)", cycle)
        err = float(np.max(np.abs(q_meas - q_prev)))
        max_err = max(max_err, err)
        if err > cfg.max_tracking_error_rad:
            return end(False, "hardware", f"tracking error {err:.3f} rad > {cfg.max_tracking_error_rad} rad "
                       f"(arm lagging or blocked)", cycle)
        t_traj = (t_ctrl + dt) * speed_ratio  # aim at the next controller sample
        if t_traj >= traj.duration_s:
            q_cmd, qd_cmd = q_end, np.zeros(14)
            if float(np.max(np.abs(q_meas - q_end))) <= cfg.settle_tolerance_rad:
                return end(True, "", "", cycle)
            settle_since = t_ctrl if settle_since is None else settle_since
            if t_ctrl - settle_since > cfg.settle_timeout_s:
                return end(False, "timeout", f"arms did not reach the end within {cfg.settle_timeout_s} s", cycle)
        else:
            q_cmd, qd_cmd = sample(traj, t_traj)
            qd_cmd = qd_cmd * speed_ratio
        for a, sl in (("left", slice(0, 7)), ("right", slice(7, 14))):
            if not channels[a].send(q_cmd[sl], qd_cmd[sl]):
                return end(False, "hardware", f"{a} arm: could not send the EGM command", cycle)
        q_prev = q_cmd
        if on_cycle is not None:
            on_cycle(cycle, t_ctrl, q_cmd)
        fb_new, silent = next_feedback(channels, cfg.watchdog_timeout_s, {a: fb[a].tm_ms for a in ARMS})
        if silent:
            return end(False, "timeout", f"watchdog: no fresh EGM feedback from the {' and '.join(silent)} arm for "
                       f"{cfg.watchdog_timeout_s} s", cycle)
        fb = fb_new
        if time.monotonic() > wall_deadline:
            return end(False, "timeout", "trajectory took far longer than planned", cycle)
    return end(False, "timeout", f"cycle limit {max_cycles} reached", max_cycles)


def hold(channels: dict[str, EgmChannel], cycles: int, timeout_s: float) -> None:
    """Command every arm that still answers to stay where it is (a soft stop), for a few cycles."""
    for _ in range(cycles):
        fb, _silent = next_feedback(channels, timeout_s)
        if not fb:
            return
        for a, f in fb.items():
            channels[a].send(f.q_rad, np.zeros(7))
