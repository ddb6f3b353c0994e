"""The controller over RWS (``abb_robot_client.rws``): RAPID tasks, speed ratio, EGM start/stop signals,
SmartGrippers, joint and state reads, event-log errors.

Controller-side names (tasks, signals, RAPID symbols) come from the config; the defaults are those of ABB's
"StateMachine Add-In" for YuMi (TRobEGM / TRobSG modules, EGM_START_JOINT / EGM_STOP / RUN_SG_ROUTINE inputs,
``hand_ActualPosition_L/R`` in 0.1 mm). A signal is ``NAME`` (addressed as ``rw/iosystem/signals/NAME``) or
``NETWORK/DEVICE/NAME``. Every call has a timeout (the package's own session has none) and failures become
:class:`ControllerError` naming the action.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field

import numpy as np

from world.yumi_hw._optional import import_abb_robot_client

_, RWS = import_abb_robot_client()  # first, so a missing package gives the install hint
import requests  # noqa: E402  (installed with abb-robot-client)

from world.yumi_hw.config import ControllerConfig, GripperConfig
from world.yumi_hw.errors import ControllerError
from world.yumi_hw.joints import abb_deg_to_phys

log = logging.getLogger(__name__)

# SmartGripper commands of the StateMachine Add-In's TRobSG module.
SG_NONE, SG_INITIALIZE, SG_MOVE_TO, SG_GRIP_IN = 0, 1, 3, 4
ERROR_MSGTYPE = 3  # event log: 1 info, 2 warning, 3 error


class _TimeoutSession(requests.Session):
    """A requests session that never waits forever."""

    def __init__(self, timeout_s: float):
        super().__init__()
        self.timeout_s = timeout_s

    def request(self, method, url, **kwargs):
        if kwargs.get("timeout") is None:
            kwargs["timeout"] = self.timeout_s
        return super().request(method, url, **kwargs)


@dataclass(frozen=True)
class ControllerStatus:
    """What the controller reports: ``ctrl_state`` e.g. motoron/motoroff/guardstop/emergencystop, ``opmode``
    AUTO/MANR/..., ``exec_state`` running/stopped, speed ratio in percent, tasks, new event-log errors."""

    ctrl_state: str
    opmode: str
    exec_state: str
    speed_ratio_percent: float
    tasks: dict[str, dict] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)

    @property
    def motors_on(self) -> bool:
        return self.ctrl_state == "motoron"


class Controller:
    """RWS client for the YuMi. ``connect()`` opens the session; nothing is sent in ``__init__``."""

    def __init__(self, cfg: ControllerConfig, grippers: GripperConfig):
        self.cfg, self.grip = cfg, grippers
        self._rws: RWS | None = None
        self._elog_seen = -1

    # -- plumbing -----------------------------------------------------------------------------------------------
    def connect(self) -> None:
        self._rws = RWS(self.cfg.rws_url.rstrip("/"), self.cfg.username, self.cfg.password)
        self._rws._session = _TimeoutSession(self.cfg.http_timeout_s)  # the package's session has no timeout
        self._elog_seen = max((e.seqnum for e in self._call("read event log", self._rws.read_event_log)),
                              default=-1)

    def close(self) -> None:
        if self._rws is not None:
            self._rws._session.close()
            self._rws = None

    def _call(self, action: str, fn, *args, **kwargs):
        if self._rws is None:
            raise ControllerError(action, "not connected")
        try:
            return fn(*args, **kwargs)
        except requests.RequestException as e:
            raise ControllerError(action, f"no answer from {self.cfg.rws_url} ({type(e).__name__})") from None
        except Exception as e:  # the package raises bare Exception / ABBException with the controller's message
            raise ControllerError(action, str(e) or type(e).__name__) from None

    def _signal_path(self, spec: str) -> tuple[str, ...]:
        parts = tuple(spec.split("/"))
        if len(parts) not in (1, 3) or not all(parts):
            raise ControllerError(f"signal {spec!r}", "write NAME or NETWORK/DEVICE/NAME")
        return parts

    def get_signal(self, spec: str) -> float:
        parts = self._signal_path(spec)
        if len(parts) == 3:
            return self._call(f"read {spec}", self._rws.get_analog_io, parts[2], parts[0], parts[1])
        res = self._call(f"read {spec}", self._rws._do_get, f"rw/iosystem/signals/{spec}")
        return float(res["_embedded"]["_state"][0]["lvalue"])

    def set_signal(self, spec: str, value: int) -> None:
        parts = self._signal_path(spec)
        if len(parts) == 3:
            self._call(f"set {spec}", self._rws.set_digital_io, parts[2], value, parts[0], parts[1])
        else:
            self._call(f"set {spec}", self._rws._do_post, f"rw/iosystem/signals/{spec}?action=set",
                       {"lvalue": "1" if value else "0"})

    def pulse(self, spec: str) -> None:
        """A rising edge (RAPID interrupts on 0 -> 1)."""
        self.set_signal(spec, 0)
        self.set_signal(spec, 1)

    # -- state ----------------------------------------------------------------------------------------------------
    def status(self) -> ControllerStatus:
        r = self._rws
        tasks = {n: {"active": t.active, "excstate": t.excstate, "motiontask": t.motiontask}
                 for n, t in self._call("read tasks", r.get_tasks).items()}
        return ControllerStatus(
            ctrl_state=self._call("read controller state", r.get_controller_state),
            opmode=self._call("read operation mode", r.get_operation_mode),
            exec_state=self._call("read execution state", r.get_execution_state).ctrlexecstate,
            speed_ratio_percent=self._call("read speed ratio", r.get_speedratio),
            tasks=tasks, errors=self.new_errors())

    def new_errors(self) -> list[str]:
        """Event-log errors (message type 3) logged since connect or since the last call."""
        entries = self._call("read event log", self._rws.read_event_log)
        new = [e for e in entries if e.seqnum > self._elog_seen and e.msgtype == ERROR_MSGTYPE]
        self._elog_seen = max([self._elog_seen] + [e.seqnum for e in entries])
        return [f"{e.code}: {e.title}" for e in sorted(new, key=lambda e: e.seqnum)]

    def check_tasks(self) -> None:
        tasks = self._call("read tasks", self._rws.get_tasks)
        for t in (self.cfg.tasks.left, self.cfg.tasks.right):
            if t not in tasks:
                raise ControllerError("check tasks", f"task {t!r} not on the controller; tasks: {', '.join(tasks)}")

    def joints(self, arm: str) -> np.ndarray:
        """One arm's joints from RWS (physical order, rad, (7,))."""
        unit = getattr(self.cfg.mechunits, arm)
        jt = self._call(f"read joints of {unit}", self._rws.get_jointtarget, unit)
        return abb_deg_to_phys(jt.robax, jt.extax[0])

    # -- actions ----------------------------------------------------------------------------------------------------
    def start_rapid(self) -> None:
        self._call("start RAPID", self._rws.start, "asis", [self.cfg.tasks.left, self.cfg.tasks.right])

    def stop_rapid(self) -> None:
        self._call("stop RAPID", self._rws.stop)

    def set_speed_ratio(self, ratio: float) -> None:
        self._call("set speed ratio", self._rws.set_speedratio, max(1, int(round(ratio * 100))))

    def egm_start(self) -> None:
        self.pulse(self.cfg.egm_start_signal)

    def egm_stop(self) -> None:
        self.pulse(self.cfg.egm_stop_signal)

    def _set_num(self, task: str, symbol: str, value: float) -> None:
        self._call(f"set {task}/{symbol}", self._rws.set_rapid_variable, symbol, f"{value:g}", task)

    def gripper_setup(self) -> None:
        g = self.grip
        for task in (self.cfg.tasks.left, self.cfg.tasks.right):
            if g.settings_symbol:
                rec = f"[{g.max_speed_mm_s:g},{g.hold_force_n:g},{g.physical_limit_mm:g}]"
                self._call(f"set {task}/{g.settings_symbol}", self._rws.set_rapid_variable, g.settings_symbol, rec,
                           task)
            self._set_num(task, g.command_symbol, SG_INITIALIZE)
        self.pulse(g.run_signal)

    def gripper_command(self, arm: str, command: int, target_mm: float | None = None) -> None:
        """Run one TRobSG command on ``arm``'s gripper; the other gripper gets 'none'."""
        other = "right" if arm == "left" else "left"
        if target_mm is not None:
            self._set_num(getattr(self.cfg.tasks, arm), self.grip.target_symbol, target_mm)
        self._set_num(getattr(self.cfg.tasks, arm), self.grip.command_symbol, command)
        self._set_num(getattr(self.cfg.tasks, other), self.grip.command_symbol, SG_NONE)
        self.pulse(self.grip.run_signal)

    def gripper_position_mm(self, arm: str) -> float:
        return self.get_signal(getattr(self.grip.position_signals, arm)) * self.grip.position_mm_per_unit
