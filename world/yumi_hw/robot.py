"""The real YuMi as a :class:`world.interfaces.Robot`: joint trajectories over EGM, grippers and state over RWS.

Safety lives here, not in the caller: a trajectory the motion layer has not checked (``not traj.is_checked``) or
that fails the controller-side look (:func:`world.yumi_hw.joints.trajectory_problems`) is refused before anything
is sent; nothing is clamped; every failure during a motion (watchdog, tracking error, motors off, an exception,
Ctrl-C / SIGTERM) ends with EGM stop and RAPID stop, after which the robot refuses to move until reconnected.
``safety.dry_run`` connects and reads state but moves nothing; ``safety.speed_ratio`` slows every stream (and
the controller's own override, which RAPID motions honour).
"""

from __future__ import annotations

import logging
import time
from typing import Callable

import numpy as np

from world.errors import UnknownNameError
from world.interfaces import Robot
from world.types import ARMS, ExecutionResult, JointTrajectory
from world.yumi_hw.config import YumiConfig
from world.yumi_hw.controller import SG_GRIP_IN, SG_MOVE_TO, Controller, ControllerStatus
from world.yumi_hw.egm_channel import EgmChannel
from world.yumi_hw.errors import ControllerError
from world.yumi_hw.joints import trajectory_problems
from world.yumi_hw import safety
from world.yumi_hw.safety import StopGuard
from world.yumi_hw.streaming import hold, stream

log = logging.getLogger(__name__)


class YumiRobot(Robot):
    """Dual-arm YuMi. ``on_cycle(cycle, t_s, q_cmd)`` is called after every EGM command (monitoring, tests)."""

    def __init__(self, cfg: YumiConfig, on_cycle: Callable[[int, float, np.ndarray], None] | None = None):
        self.cfg, self.on_cycle = cfg, on_cycle
        self.control_dt_s = cfg.egm.period_s
        self.controller = Controller(cfg.controller, cfg.grippers)
        ports = {"left": cfg.egm.ports.left, "right": cfg.egm.ports.right}
        self.channels = {a: EgmChannel(a, cfg.egm.bind_host, ports[a], cfg.egm.send_speed_ref) for a in ARMS}
        self.status: ControllerStatus | None = None
        self.fault: str | None = None
        self._connected, self._t0 = False, time.monotonic()
        self._close_commanded = {a: False for a in ARMS}
        self._guard = StopGuard(self._at_exit)

    @property
    def dry_run(self) -> bool:
        return self.cfg.safety.dry_run

    @property
    def egm_ports(self) -> dict[str, int]:
        """The local UDP port of each arm's EGM channel (after ``connect``; useful when configured as 0)."""
        return {a: ch.port for a, ch in self.channels.items()}

    # -- lifecycle ------------------------------------------------------------------------------------------------
    def connect(self) -> None:
        """Open RWS and the EGM sockets, read the state; unless dry run, set the speed ratio, start RAPID and set
        up the grippers. Clears an earlier fault (the operator has looked at the robot)."""
        self.controller.connect()
        try:
            self.controller.check_tasks()
            self.status = self.controller.status()
            if not self.dry_run and not self.status.motors_on:
                raise ControllerError("connect", f"motors are not on (controller state {self.status.ctrl_state!r}); "
                                      "switch them on at the FlexPendant, or set safety.dry_run: true")
            for ch in self.channels.values():
                ch.open()
        except BaseException:
            for ch in self.channels.values():
                ch.close()
            self.controller.close()
            raise
        self._guard.install()
        self._connected, self._t0, self.fault = True, time.monotonic(), None
        log.info("YuMi connected: %s, %s, RAPID %s, speed %.0f %%, dry_run=%s", self.status.ctrl_state,
                 self.status.opmode, self.status.exec_state, self.status.speed_ratio_percent, self.dry_run)
        for e in self.status.errors:
            log.warning("controller event log: %s", e)
        if self.dry_run:
            return
        try:
            self.controller.set_speed_ratio(self.cfg.safety.speed_ratio)
            if self.cfg.controller.start_rapid and self.status.exec_state != "running":
                self.controller.start_rapid()
            if self.cfg.grippers.initialize_on_connect:
                self.controller.gripper_setup()
        except BaseException:
            self.disconnect()
            raise

    def disconnect(self) -> None:
        """Stop EGM (and RAPID if configured), close sockets. Idempotent; the atexit hook calls it too."""
        if not self._connected:
            return
        self._connected = False
        try:
            if not self.dry_run:
                steps = [("EGM stop", self.controller.egm_stop)]
                if self.cfg.controller.stop_rapid_on_close:
                    steps.append(("RAPID stop", self.controller.stop_rapid))
                self._stop_steps(steps)
        finally:
            for ch in self.channels.values():
                ch.close()
            self.controller.close()
            self._guard.uninstall()

    def _at_exit(self) -> None:
        if self._connected and not self.dry_run:
            log.warning("process exits with the YuMi connected: stopping EGM and RAPID")
            try:
                self._stop_steps([("EGM stop", self.controller.egm_stop),
                                  ("RAPID stop", self.controller.stop_rapid)])
            finally:
                self.disconnect()
            return
        self.disconnect()

    def _best_effort(self, what: str, fn) -> bool:
        try:
            fn()
            return True
        except Exception as e:  # a stop must try every step even if one fails
            log.error("%s failed: %s", what, e)
            return False

    def _stop_steps(self, steps) -> None:
        """Try every stop step in order, even if a signal (Ctrl-C, SIGTERM) interrupts one: its exception is raised
        after the last step, never lost."""
        interrupted: BaseException | None = None
        for what, fn in steps:
            try:
                self._best_effort(what, fn)
            except BaseException as e:  # noqa: B902 -- KeyboardInterrupt/SystemExit: finish stopping first
                log.error("%s interrupted by %s; going on stopping", what, type(e).__name__)
                interrupted = interrupted or e
        if interrupted is not None:
            safety.clear_pending()
            raise interrupted

    def emergency_stop(self, why: str) -> None:
        """Hold the arms where they are, stop EGM, stop RAPID; the robot then refuses motions until reconnected."""
        log.error("stopping the arms: %s", why)
        self.fault = why
        self._stop_steps([("EGM hold", lambda: hold(self.channels, 3, 2 * self.cfg.egm.period_s)),
                          ("EGM stop", self.controller.egm_stop), ("RAPID stop", self.controller.stop_rapid)])

    # -- motion -------------------------------------------------------------------------------------------------
    def joint_positions(self) -> np.ndarray:
        return np.concatenate([self.controller.joints("left"), self.controller.joints("right")])

    def _refuse(self, why: str, **details) -> ExecutionResult:
        log.warning("trajectory refused: %s", why)
        return ExecutionResult(ok=False, reason="refused", details={"message": why, **details})

    def execute(self, traj: JointTrajectory, *, stop_on_tension_n: float | None = None) -> ExecutionResult:
        if not traj.is_checked:
            return self._refuse("trajectory has not passed the motion layer's limit check (traj.is_checked)")
        if stop_on_tension_n is not None:
            return self._refuse("this backend has no tension signal, so it cannot stop on tension")
        if not self._connected:
            return self._refuse("not connected")
        if self.fault is not None:
            return ExecutionResult(ok=False, reason="hardware",
                                   details={"message": f"stopped earlier ({self.fault}); reconnect first"})
        problems = trajectory_problems(traj, self.joint_positions())
        if problems:
            return self._refuse("; ".join(problems))
        if self.dry_run:
            return self._refuse("dry run: trajectory checked, nothing sent", dry_run=True)
        safety.clear_pending()
        try:
            for ch in self.channels.values():
                ch.drain()  # forget feedback queued before this motion
            self.controller.egm_start()
            res = stream(self.channels, traj, self.cfg.egm, self.cfg.safety.speed_ratio, self._cycle)
            # A signal swallowed by abb-robot-client's bare ``except:`` in its last sendto/recvfrom shows up as a
            # failed send or a silent arm, and the stream returns normally: it is raised here, not turned into
            # an ExecutionResult.
            safety.raise_pending()
            if res.ok or res.reason == "refused":
                self.controller.egm_stop()
                safety.raise_pending()
        except BaseException as e:  # exceptions, Ctrl-C, SIGTERM: stop first, then let it propagate
            safety.clear_pending()
            try:
                self.emergency_stop(f"{type(e).__name__} during the motion: {e}")
            except BaseException as during_stop:  # a second signal during the stop: the first one still ends it
                log.error("stop interrupted by %s (after every stop step)", type(during_stop).__name__)
            raise
        if not (res.ok or res.reason == "refused"):
            self.emergency_stop(res.message)  # raises a signal that arrives during the stop, after the stop
            safety.raise_pending()  # ... or one that the hold's EGM calls swallowed
        errors = []
        self._best_effort("read event log", lambda: errors.extend(self.controller.new_errors()))
        return ExecutionResult(ok=res.ok, reason=res.reason, duration_s=res.controller_time_s, q_final=res.q_final,
                               details={"message": res.message, "cycles": res.cycles, "controller_errors": errors,
                                        "max_tracking_error_rad": res.max_tracking_error_rad,
                                        "speed_ratio": self.cfg.safety.speed_ratio})

    def _cycle(self, cycle: int, t_s: float, q_cmd: np.ndarray) -> None:
        safety.raise_pending()  # a Ctrl-C / SIGTERM that a library swallowed still ends the motion
        if self.on_cycle is not None:
            self.on_cycle(cycle, t_s, q_cmd)

    # -- grippers -------------------------------------------------------------------------------------------------
    def set_gripper(self, arm: str, closed: bool, all_layers: bool = False) -> bool:  # the fingers take what they take
        if arm not in ARMS:
            raise UnknownNameError("arm", arm, ARMS)
        if self.fault is not None:
            raise ControllerError(f"{arm} gripper", f"robot stopped earlier ({self.fault}); reconnect first")
        if self.dry_run:
            log.warning("dry run: %s gripper not moved", arm)
            return self.holding(arm)
        g = self.cfg.grippers
        before = self.controller.gripper_position_mm(arm)
        if closed:
            self.controller.gripper_command(arm, SG_GRIP_IN)
        else:
            self.controller.gripper_command(arm, SG_MOVE_TO, g.open_position_mm)
        self._close_commanded[arm] = closed
        pos = self._settle(arm, before, None if closed else g.open_position_mm)
        log.info("gripper %s %s at %.1f mm", arm, "closed" if closed else "opened", pos)
        return self.holding(arm)

    def _settle(self, arm: str, before_mm: float, target_mm: float | None) -> float:
        g = self.cfg.grippers
        t_cmd = time.monotonic()
        last, still_since = before_mm, t_cmd
        for _ in range(int(g.settle_timeout_s / g.poll_s) + 2):
            time.sleep(g.poll_s)
            pos, now = self.controller.gripper_position_mm(arm), time.monotonic()
            if abs(pos - last) > 0.05:
                last, still_since = pos, now
            arrived = target_mm is None or abs(pos - target_mm) <= 1.0
            if arrived and now - still_since >= g.settle_s and now - t_cmd >= g.settle_s:
                return pos
            if now - t_cmd > g.settle_timeout_s:
                break
        raise ControllerError(f"{arm} gripper", f"did not settle within {g.settle_timeout_s} s (at {last:.1f} mm)")

    def holding(self, arm: str) -> bool:
        if arm not in ARMS:
            raise UnknownNameError("arm", arm, ARMS)
        if not self._close_commanded[arm]:
            return False
        return self.controller.gripper_position_mm(arm) > self.cfg.grippers.held_min_position_mm

    def tension(self) -> float:
        return 0.0  # no force/tension sensing on the YuMi backend (execute refuses stop_on_tension_n)

    def now(self) -> float:
        return time.monotonic() - self._t0

    def wait(self, duration_s: float) -> None:
        time.sleep(max(0.0, float(duration_s)))
