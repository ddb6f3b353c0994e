"""Loopback peers for the YuMi hardware tests (127.0.0.1 only, ephemeral ports, bounded waits).

- :class:`FakeEgmArm`: one arm's EGM device. Sends ``EgmRobot`` feedback built with the package's own protobuf
  messages (``abb_robot_client._egm_protobuf.egm_pb2``), waits (bounded) for the ``EgmSensor`` answer, records the
  commanded joints and integrates them (rate-limited) into the joints it reports next. Its controller clock
  (``header.tm``) advances 4 ms per message, so the tests run in lockstep, as fast as the backend answers.
- :class:`FakeRws`: an ``http.server`` in a thread answering the RWS calls the backend uses, in the JSON shapes
  the package parses; the EGM start/stop signals start/stop the fake arms, RUN_SG_ROUTINE runs gripper commands.

The fakes keep ABB order and degrees themselves (written out here, independent of ``world.yumi_hw.joints``).
"""

from __future__ import annotations

import dataclasses
import json
import select
import socket
import threading
import time
import urllib.parse
from pathlib import Path
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

import numpy as np
import yaml
from abb_robot_client._egm_protobuf import egm_pb2

from world.types import JointTrajectory

RECORDED_FRAMES = Path(__file__).resolve().parent / "data" / "speedfolding"
RECORDED_EPISODE = "2022-02-14-09-39-29-655"
LOOPBACK = "127.0.0.1"


def phys_rad_to_abb_deg(q7):  # physical (1, 2, 7, 3, 4, 5, 6) rad -> ABB axes 1..6 deg, axis 7 deg
    q = np.rad2deg(np.asarray(q7, dtype=float))
    return [q[0], q[1], q[3], q[4], q[5], q[6]], [q[2]]


def abb_deg_to_phys_rad(robax, ext):
    a = list(robax)
    return np.deg2rad([a[0], a[1], ext[0], a[2], a[3], a[4], a[5]])


class FakeEgmArm:
    """One arm's EGM peer. ``silent_after``: stop sending feedback after that many messages (watchdog tests)."""

    def __init__(self, q_phys_rad, vmax_rad_s: float = 8.0, period_ms: int = 4, reply_timeout_s: float = 0.05,
                 tick_sleep_s: float = 0.0):
        self.q = np.asarray(q_phys_rad, dtype=float).copy()  # measured joints, physical rad
        self.cmd = self.q.copy()
        self.vmax, self.period_ms, self.reply_timeout_s = vmax_rad_s, period_ms, reply_timeout_s
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((LOOPBACK, 0))
        self.target: tuple[str, int] | None = None
        self.streaming = threading.Event()
        self.silent_after: int | None = None
        self.freeze_after: int | None = None  # keep sending, but the controller clock stops (stale repeats)
        self.tick_sleep_s = tick_sleep_s  # > 0: a slow controller clock (lagging feedback)
        self.motors_on = True
        self.tm, self.seq, self.sent_in_session = 1000, 0, 0
        self.records: list[tuple[int, np.ndarray]] = []  # (tm of the feedback answered, commanded phys rad)
        self.session_tm0: list[int] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def start_streaming(self):
        self.sent_in_session = 0
        self.session_tm0.append(self.tm)
        self.streaming.set()

    def stop_streaming(self):
        self.streaming.clear()

    def close(self):
        self._stop.set()
        self._thread.join(timeout=2)
        self.sock.close()

    def _feedback(self) -> bytes:
        m = egm_pb2.EgmRobot()
        m.header.seqno, m.header.tm = self.seq, self.tm
        m.header.mtype = egm_pb2.EgmHeader.MessageType.Value("MSGTYPE_DATA")
        robax, ext = phys_rad_to_abb_deg(self.q)
        m.feedBack.joints.joints.extend(robax)
        m.feedBack.externalJoints.joints.extend(ext)
        m.motorState.state = (egm_pb2.EgmMotorState.MotorStateType.Value("MOTORS_ON") if self.motors_on
                              else egm_pb2.EgmMotorState.MotorStateType.Value("MOTORS_OFF"))
        m.rapidExecState.state = egm_pb2.EgmRapidCtrlExecState.RapidCtrlExecStateType.Value("RAPID_RUNNING")
        return m.SerializeToString()

    def _run(self):
        while not self._stop.is_set():
            silent = self.silent_after is not None and self.sent_in_session >= self.silent_after
            if not self.streaming.is_set() or self.target is None or silent:
                time.sleep(0.002)
                continue
            tm = self.tm
            self.sock.sendto(self._feedback(), self.target)
            self.seq += 1
            self.sent_in_session += 1
            ready, _, _ = select.select([self.sock], [], [], self.reply_timeout_s)
            if ready:
                msg = egm_pb2.EgmSensor()
                msg.ParseFromString(self.sock.recv(65536))
                if msg.planned.HasField("joints"):
                    self.cmd = abb_deg_to_phys_rad(msg.planned.joints.joints, msg.planned.externalJoints.joints)
                    self.records.append((tm, self.cmd.copy()))
            step = self.vmax * self.period_ms / 1000.0
            self.q = self.q + np.clip(self.cmd - self.q, -step, step)
            if self.freeze_after is None or self.sent_in_session < self.freeze_after:
                self.tm += self.period_ms
            if self.tick_sleep_s:
                time.sleep(self.tick_sleep_s)


class FakeRws:
    """Fake RWS server. ``calls`` lists (method, path, form) in order; ``egm_enabled=False`` = a controller that
    ignores the EGM start signal (silent)."""

    def __init__(self, arms: dict[str, FakeEgmArm], object_mm: dict[str, float] | None = None):
        self.arms, self.object_mm = arms, dict(object_mm or {"left": 0.0, "right": 0.0})
        self.calls: list[tuple[str, str, dict]] = []
        self.signals: dict[str, float] = {"hand_ActualPosition_L": 250.0, "hand_ActualPosition_R": 250.0}
        self.vars: dict[str, str] = {}
        self.ctrlstate, self.opmode, self.execstate, self.speedratio = "motoron", "AUTO", "stopped", 100
        self.egm_enabled = True
        self.elog = [(1, 1, 10010, "Motors ON state"), (2, 3, 50204, "Motion supervision")]
        self.lock = threading.Lock()
        fake = self

        class Handler(BaseHTTPRequestHandler):
            def log_message(self, *a):
                pass

            def do_GET(self):
                fake._handle(self, "GET")

            def do_POST(self):
                fake._handle(self, "POST")

        self.server = ThreadingHTTPServer((LOOPBACK, 0), Handler)
        self.url = f"http://{LOOPBACK}:{self.server.server_address[1]}"
        self._thread = threading.Thread(target=self.server.serve_forever, kwargs={"poll_interval": 0.05},
                                        daemon=True)
        self._thread.start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()

    def calls_to(self, fragment: str) -> list[tuple[str, str, dict]]:
        return [c for c in self.calls if fragment in c[1]]

    def signal_sets(self, name: str) -> list[str]:
        return [c[2].get("lvalue") for c in self.calls if c[0] == "POST" and c[1].endswith("/" + name)]

    # -- request handling ----------------------------------------------------------------------------------------
    def _handle(self, h: BaseHTTPRequestHandler, method: str):
        u = urllib.parse.urlsplit(h.path)
        q = dict(urllib.parse.parse_qsl(u.query))
        n = int(h.headers.get("Content-Length") or 0)
        form = dict(urllib.parse.parse_qsl(h.rfile.read(n).decode())) if n else {}
        path = u.path.strip("/")
        with self.lock:
            self.calls.append((method, path, form))
            state = self._get(path) if method == "GET" else self._post(path, q.get("action", ""), form)
        if state is None:
            h.send_response(204)
            h.end_headers()
            return
        body = json.dumps({"_embedded": {"_state": state}}).encode()
        h.send_response(200)
        h.send_header("Content-Type", "application/json")
        h.send_header("Content-Length", str(len(body)))
        h.end_headers()
        h.wfile.write(body)

    def _get(self, path: str):
        if path == "rw/rapid/tasks":
            return [{"_type": "rap-task-li", "name": t, "type": "norm", "taskstate": "linked",
                     "excstate": "started" if self.execstate == "running" else "ready", "active": "On",
                     "motiontask": "TRUE"} for t in ("T_ROB_L", "T_ROB_R")]
        if path == "rw/rapid/execution":
            return [{"ctrlexecstate": self.execstate, "cycle": "asis"}]
        if path == "rw/panel/ctrlstate":
            return [{"ctrlstate": self.ctrlstate}]
        if path == "rw/panel/opmode":
            return [{"opmode": self.opmode}]
        if path == "rw/panel/speedratio":
            return [{"_type": "pnl-speedratio", "speedratio": str(self.speedratio)}]
        if path.startswith("rw/elog/0"):
            return [{"_title": f"/rw/elog/0/{s}", "msgtype": str(t), "code": str(c), "tstamp": "2026-12-15 T  00:00:00",
                     "title": title, "desc": "", "conseqs": "", "causes": "", "actions": "", "argc": "0"}
                    for s, t, c, title in self.elog]
        if path.startswith("rw/motionsystem/mechunits/") and path.endswith("/jointtarget"):
            arm = {"ROB_L": "left", "ROB_R": "right"}[path.split("/")[3]]
            robax, ext = phys_rad_to_abb_deg(self.arms[arm].q)
            st = {"_type": "ms-jointtarget", **{f"rax_{i + 1}": v for i, v in enumerate(robax)}, "eax_a": ext[0]}
            st.update({f"eax_{c}": 9e9 for c in "bcdef"})
            return [st]
        if path.startswith("rw/iosystem/signals/"):
            return [{"lvalue": str(self.signals.get(path.split("/")[-1], 0))}]
        if path == "logout":
            return None
        raise KeyError(path)

    def _post(self, path: str, action: str, form: dict):
        if path == "rw/rapid/execution" and action == "start":
            self.execstate = "running"
        elif path == "rw/rapid/execution" and action == "stop":
            self.execstate = "stopped"
            for arm in self.arms.values():
                arm.stop_streaming()
        elif path == "rw/panel/speedratio":
            self.speedratio = int(form["speed-ratio"])
        elif path.startswith("rw/iosystem/signals/"):
            name, value = path.split("/")[-1], float(form["lvalue"])
            rising = value > 0 and not self.signals.get(name, 0)
            self.signals[name] = value
            if rising:
                self._on_rising(name)
        elif path.startswith("rw/rapid/symbol/data/RAPID/"):
            self.vars[path[len("rw/rapid/symbol/data/RAPID/"):]] = form["value"]
        return None

    def _on_rising(self, name: str):
        if name == "EGM_START_JOINT" and self.egm_enabled and self.execstate == "running":
            for arm in self.arms.values():
                arm.start_streaming()
        elif name == "EGM_STOP":
            for arm in self.arms.values():
                arm.stop_streaming()
        elif name == "RUN_SG_ROUTINE":
            for arm, task, sig in (("left", "T_ROB_L", "hand_ActualPosition_L"),
                                   ("right", "T_ROB_R", "hand_ActualPosition_R")):
                cmd = int(float(self.vars.get(f"{task}/TRobSG/command_input", "0")))
                if cmd == 4:  # grip in: fingers stop on what is between them
                    self.signals[sig] = self.object_mm[arm] * 10
                elif cmd == 3:
                    self.signals[sig] = float(self.vars[f"{task}/TRobSG/target_position_input"]) * 10
                self.vars[f"{task}/TRobSG/command_input"] = "0"


def write_config(tmp_path, rws_url: str, **overrides) -> "object":
    """A config file for the fakes (ports 0 = ephemeral, short timeouts); ``overrides``: {"safety.dry_run": True}."""
    from world.yumi_hw.calibration import PHOXI_CALIBRATION
    from world.yumi_hw.config import load_config
    frames = tmp_path / "frames"  # one of the authors' recorded frames (a copy ships in tests/data)
    frames.mkdir(exist_ok=True)
    for kind in ("color", "depth"):
        name = f"{RECORDED_EPISODE}-before-{kind}.jpeg"
        (frames / name).write_bytes((RECORDED_FRAMES / name).read_bytes())
    data = {
        "type": "yumi",
        "controller": {"rws_url": rws_url, "http_timeout_s": 1.0},
        "safety": {"speed_ratio": 1.0, "dry_run": False},
        "egm": {"bind_host": LOOPBACK, "ports": {"left": 0, "right": 0}, "watchdog_timeout_s": 0.2,
                "start_timeout_s": 0.5, "settle_timeout_s": 0.5,
                "max_feedback_lag_s": 30.0},  # the lockstep fakes' clock is not wall time,
        "grippers": {"settle_s": 0.05, "poll_s": 0.01, "settle_timeout_s": 1.0},
        "camera": {"source": "recorded", "recorded_dir": str(frames),
                   "calibration": str(PHOXI_CALIBRATION)},
    }
    for key, value in overrides.items():
        d = data
        *head, last = key.split(".")
        for k in head:
            d = d.setdefault(k, {})
        d[last] = value
    path = tmp_path / "yumi_test.yaml"
    path.write_text(yaml.safe_dump(data))
    return load_config(path)


def min_jerk(q0, q1, duration_s: float, dt_s: float = 0.004) -> JointTrajectory:
    """A rest-to-rest minimum-jerk joint trajectory (unchecked)."""
    t = np.arange(0.0, duration_s + 1e-12, dt_s)
    t[-1] = duration_s
    s = t / duration_s
    pos = 10 * s**3 - 15 * s**4 + 6 * s**5
    vel = (30 * s**2 - 60 * s**3 + 30 * s**4) / duration_s
    dq = np.asarray(q1) - np.asarray(q0)
    return JointTrajectory(t_s=t, q=np.asarray(q0) + pos[:, None] * dq, qd=vel[:, None] * dq, label="min-jerk")


def _checked(traj: JointTrajectory) -> JointTrajectory:
    """The motion layer's real limit check (``skills.motion``), as every trajectory sent to the robot gets it."""
    from skills.motion.planner import planner_for
    return planner_for().check(traj)


def _pretend_checked(traj: JointTrajectory) -> JointTrajectory:
    """TEST ONLY: stamp a trajectory as limit-checked WITHOUT checking it -- stands in for a motion-layer bug, to
    show that the backend's own second look (ranges, speeds, start state) still refuses it."""
    return dataclasses.replace(traj, checked_fingerprint=traj.fingerprint())


def test_fake_egm_arm_speaks_the_package_protocol():
    """The fake's feedback parses with the package's EGM client and its commands reach the fake."""
    from world.yumi_hw.egm_channel import _BoundEGM  # the package's EGM client, bound to loopback
    q0 = np.deg2rad([10, -20, 30, 40, -50, 60, -70])
    arm = FakeEgmArm(q0)
    egm = _BoundEGM(LOOPBACK, 0)
    try:
        arm.target = (LOOPBACK, egm.socket.getsockname()[1])
        arm.start_streaming()
        ok, state = egm.receive_from_robot(timeout=1.0)
        assert ok and state.motors_on and state.rapid_running
        assert np.allclose(state.joint_angles, [10, -20, 40, -50, 60, -70])  # ABB axes 1-6
        assert np.allclose(state.external_axes, [30])  # axis 7 = physical joint 3
        assert egm.send_to_robot(np.array([1, 2, 3, 4, 5, 6.0]), external_joints=np.array([7.0]))
        for _ in range(100):
            if arm.records:
                break
            time.sleep(0.01)
        assert np.allclose(np.rad2deg(arm.records[0][1]), [1, 2, 7, 3, 4, 5, 6])
    finally:
        arm.close()
        egm.close()
