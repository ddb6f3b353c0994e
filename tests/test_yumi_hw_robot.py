"""YuMi hardware backend against loopback fakes: streaming, synchronisation, watchdog, refusals, stops, grippers."""

from __future__ import annotations

import numpy as np
import pytest

from test_yumi_hw_fakes import FakeEgmArm, FakeRws, _checked, _pretend_checked, min_jerk, write_config
from world.types import HOME_LEFT, HOME_Q, HOME_RIGHT
from world.yumi_hw.errors import ControllerError
from world.yumi_hw.robot import YumiRobot

DT = 0.004
GOAL = HOME_Q + np.r_[0.3, -0.2, 0.25, 0.1, -0.4, 0.3, 0.5, -0.3, -0.2, -0.25, 0.1, 0.4, 0.3, -0.5]


class Rig:
    def __init__(self, tmp_path, **overrides):
        self.arms = {"left": FakeEgmArm(HOME_LEFT), "right": FakeEgmArm(HOME_RIGHT)}
        self.rws = FakeRws(self.arms, object_mm={"left": 2.0, "right": 0.0})
        self.cfg = write_config(tmp_path, self.rws.url, **overrides)
        self.robot = YumiRobot(self.cfg)

    def connect(self):
        self.robot.connect()
        for a, arm in self.arms.items():
            arm.target = ("127.0.0.1", self.robot.egm_ports[a])
        return self.robot

    def close(self):
        self.robot.disconnect()
        self.rws.close()
        for arm in self.arms.values():
            arm.close()

    def stopped_cleanly(self) -> bool:
        """EGM stop pulsed (rising edge), then RAPID stopped."""
        posts = [c for c in self.rws.calls if c[0] == "POST"]
        egm_stop = [i for i, c in enumerate(posts) if c[1].endswith("/EGM_STOP") and c[2].get("lvalue") == "1"]
        rapid_stop = [i for i, c in enumerate(posts) if c[1] == "rw/rapid/execution" and c[2].get("stopmode") == "stop"]
        return bool(egm_stop) and bool(rapid_stop) and egm_stop[0] < rapid_stop[0]


@pytest.fixture
def rig(tmp_path):
    r = Rig(tmp_path)
    yield r
    r.close()


def _matches_within_one_period(records, tm0, traj, speed_ratio=1.0, tol_rad=1e-6):
    """Every recorded command equals the plan at a time within one EGM period of the controller's clock."""
    worst = 0.0
    for tm, q_cmd in records:
        t = (tm - tm0) / 1000.0
        taus = np.linspace(t - DT, t + DT, 41) * speed_ratio
        from world.yumi_hw.joints import sample
        err = min(float(np.max(np.abs(sample(traj, tau)[0] - q_cmd))) for tau in taus)
        worst = max(worst, err)
    return worst <= tol_rad, worst


def test_trajectory_streams_to_both_arms_in_step(rig):
    robot = rig.connect()
    assert rig.rws.execstate == "running" and rig.rws.speedratio == 100
    traj = _checked(min_jerk(HOME_Q, GOAL, 1.0))
    res = robot.execute(traj)
    assert res.ok, res.details
    assert np.max(np.abs(robot.joint_positions() - GOAL)) < 1e-3
    left, right = rig.arms["left"].records, rig.arms["right"].records
    assert len(left) >= 0.95 / DT and [tm for tm, _ in left] == [tm for tm, _ in right]  # same controller ticks
    for arm, sl in (("left", slice(0, 7)), ("right", slice(7, 14))):
        sub = type(traj)(traj.t_s, traj.q[:, sl], traj.qd[:, sl])
        ok, worst = _matches_within_one_period(rig.arms[arm].records, rig.arms[arm].session_tm0[0], sub)
        assert ok, f"{arm}: worst {worst} rad"
    assert abs(res.duration_s - 1.0) < 0.1
    assert rig.rws.signal_sets("EGM_START_JOINT") == ["0", "1"] and rig.rws.signal_sets("EGM_STOP") == ["0", "1"]
    assert rig.rws.execstate == "running"  # success: EGM stopped, RAPID left running for the next motion


def test_speed_ratio_slows_the_stream(tmp_path):
    r = Rig(tmp_path, **{"safety.speed_ratio": 0.5})
    try:
        robot = r.connect()
        assert r.rws.speedratio == 50
        traj = _checked(min_jerk(HOME_Q, GOAL, 0.4))
        res = robot.execute(traj)
        assert res.ok and abs(res.duration_s - 0.8) < 0.1  # controller time doubles
        ok, worst = _matches_within_one_period(
            r.arms["left"].records, r.arms["left"].session_tm0[0],
            type(traj)(traj.t_s, traj.q[:, :7], traj.qd[:, :7]), speed_ratio=0.5)
        assert ok, worst
    finally:
        r.close()


def test_unchecked_trajectory_is_refused_before_anything_is_sent(rig):
    robot = rig.connect()
    n_calls = len(rig.rws.calls)
    res = robot.execute(min_jerk(HOME_Q, GOAL, 0.5))  # never limit-checked
    assert not res.ok and res.reason == "refused" and "limit check" in res.details["message"]
    edited = _checked(min_jerk(HOME_Q, GOAL, 0.5))  # passed the real check, then edited
    edited.q[10, 0] += 0.01  # changed after the check: fingerprint no longer matches
    assert robot.execute(edited).reason == "refused"
    assert len(rig.rws.calls) == n_calls and not rig.rws.signal_sets("EGM_START_JOINT")
    assert all(not a.records for a in rig.arms.values())


def test_trajectory_outside_limits_or_elsewhere_is_refused(rig):
    robot = rig.connect()
    over = HOME_Q.copy()
    over[1] = 0.9  # joint 2 upper limit 0.75922 rad
    cases = {
        "above the axis range": _pretend_checked(min_jerk(HOME_Q, over, 1.0)),
        "faster than the axis speed": _pretend_checked(min_jerk(HOME_Q, HOME_Q + 1.0, 0.1)),
        "away from the robot": _checked(min_jerk(HOME_Q + 0.01, GOAL, 1.0)),
    }
    from skills.motion.errors import LimitViolation
    for text, traj in list(cases.items())[:2]:  # the real limit check refuses these already ...
        with pytest.raises(LimitViolation):
            _checked(traj)
    for text, traj in cases.items():  # ... and the backend refuses them even if a buggy check had passed them
        res = robot.execute(traj)
        assert res.reason == "refused" and text in res.details["message"], res.details
    assert not rig.rws.signal_sets("EGM_START_JOINT") and all(not a.records for a in rig.arms.values())


def test_silent_controller_trips_the_watchdog_and_stops(rig):
    robot = rig.connect()
    rig.rws.egm_enabled = False  # RAPID never starts EGM: no feedback at all
    res = robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    assert not res.ok and res.reason == "timeout" and "no EGM feedback" in res.details["message"]
    assert rig.stopped_cleanly() and rig.rws.execstate == "stopped"
    again = robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    assert again.reason == "hardware" and "reconnect" in again.details["message"]


def test_controller_going_silent_mid_motion_trips_the_watchdog(rig):
    robot = rig.connect()
    rig.arms["right"].silent_after = 60  # right arm's feedback stops after 60 cycles (0.24 s)
    res = robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    assert not res.ok and res.reason == "timeout"
    assert "watchdog" in res.details["message"] and "right" in res.details["message"]
    left = rig.arms["left"].records
    assert 58 <= len(left) <= 60 + 3  # not driven on alone: the stream ends, then at most 3 "hold here" commands
    assert np.allclose(left[-1][1], rig.arms["left"].q, atol=1e-9)  # the last command is "stay where you are"
    assert rig.stopped_cleanly()


def test_motors_off_mid_motion_stops(rig):
    robot = rig.connect()
    def cut(cycle, t, q):
        if cycle == 20:
            rig.arms["left"].motors_on = False
    robot.on_cycle = cut
    res = robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    assert res.reason == "hardware" and "motors are off" in res.details["message"]
    assert rig.stopped_cleanly()


def test_ctrl_c_during_motion_stops_the_arms_then_propagates(rig):
    robot = rig.connect()
    def interrupt(cycle, t, q):
        if cycle == 30:
            raise KeyboardInterrupt
    robot.on_cycle = interrupt
    with pytest.raises(KeyboardInterrupt):
        robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    assert rig.stopped_cleanly() and robot.fault is not None


def test_dry_run_reads_state_and_moves_nothing(tmp_path):
    r = Rig(tmp_path, **{"safety.dry_run": True})
    r.rws.ctrlstate = "motoroff"
    try:
        robot = r.connect()
        assert robot.status.ctrl_state == "motoroff" and robot.status.errors == []  # errors before connect are old
        assert np.allclose(robot.joint_positions(), HOME_Q, atol=1e-9)
        res = robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
        assert res.reason == "refused" and res.details["dry_run"]
        assert robot.set_gripper("left", True) is False
        assert not [c for c in r.rws.calls if c[0] == "POST"]  # nothing written to the controller
    finally:
        r.close()


def test_motors_off_refuses_to_connect(tmp_path):
    r = Rig(tmp_path)
    r.rws.ctrlstate = "motoroff"
    try:
        with pytest.raises(ControllerError, match="motors are not on.*dry_run"):
            r.connect()
    finally:
        r.close()


def test_grippers_hold_force_and_holding(rig):
    robot = rig.connect()
    assert rig.rws.vars["T_ROB_L/TRobSG/settings"] == "[25,20,25]"  # 25 mm/s, 20 N, 25 mm
    assert robot.set_gripper("left", True) is True  # 2 mm of cloth between the fingers
    assert robot.set_gripper("right", True) is False  # closed on nothing
    assert robot.holding("left") and not robot.holding("right")
    assert robot.set_gripper("left", False) is False and rig.rws.signals["hand_ActualPosition_L"] == 250
    assert rig.rws.vars["T_ROB_L/TRobSG/target_position_input"] == "25"


def test_event_log_errors_are_reported(rig):
    robot = rig.connect()
    rig.rws.elog.append((3, 3, 50056, "Joint collision"))
    rig.rws.elog.append((4, 1, 10011, "Motors OFF state"))
    assert robot.controller.new_errors() == ["50056: Joint collision"]
    assert robot.controller.new_errors() == []


def test_tension_stop_is_refused(rig):
    robot = rig.connect()
    res = robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)), stop_on_tension_n=3.0)
    assert res.reason == "refused" and "tension" in res.details["message"]


def test_consecutive_trajectories_each_start_and_stop_egm(rig):
    robot = rig.connect()
    for q0, q1 in ((HOME_Q, GOAL), (GOAL, HOME_Q), (HOME_Q, GOAL)):
        res = robot.execute(_checked(min_jerk(q0, q1, 0.3)))
        assert res.ok, res.details
    assert len(rig.arms["left"].session_tm0) == 3 and rig.rws.signal_sets("EGM_STOP") == ["0", "1"] * 3
    assert np.max(np.abs(robot.joint_positions() - GOAL)) < 1e-3


def test_after_a_fault_grippers_refuse_until_reconnected(rig):
    robot = rig.connect()
    rig.rws.egm_enabled = False
    robot.execute(_checked(min_jerk(HOME_Q, GOAL, 0.3)))
    with pytest.raises(ControllerError, match="reconnect"):
        robot.set_gripper("left", True)
    robot.disconnect()
    rig.rws.egm_enabled = True
    rig.connect()  # the operator reconnects (new ephemeral EGM ports): RAPID restarts, motions accepted again
    assert robot.fault is None and rig.rws.execstate == "running"
    assert robot.execute(_checked(min_jerk(HOME_Q, GOAL, 0.3))).ok


def test_signal_swallowed_by_a_library_still_stops_the_motion(rig):
    """abb-robot-client's EGM socket calls have a bare ``except:``; a SIGINT landing there must not be lost."""
    import signal
    from world.yumi_hw import safety
    robot = rig.connect()
    seen = []

    def swallow(cycle, t, q):
        seen.append(cycle)
        if cycle == 20:
            try:
                safety._unwind(signal.SIGINT, None)  # what the handler does ...
            except BaseException:  # ... and what a bare except does with it
                pass
    robot.on_cycle = swallow
    with pytest.raises(KeyboardInterrupt):
        robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    assert seen[-1] == 20 and rig.stopped_cleanly()


def test_frozen_controller_clock_trips_the_watchdog(rig):
    """Datagrams keep coming but repeat the same controller time: not fresh, so the watchdog trips."""
    robot = rig.connect()
    rig.arms["left"].freeze_after = 40
    res = robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    assert res.reason == "timeout" and "no fresh EGM feedback from the left arm" in res.details["message"]
    assert rig.stopped_cleanly()


def test_lagging_feedback_stops(tmp_path):
    r = Rig(tmp_path, **{"egm.max_feedback_lag_s": 0.05})
    for arm in r.arms.values():
        arm.tick_sleep_s = 0.012  # the controller clock advances 4 ms per >= 12 ms of ours
    try:
        robot = r.connect()
        res = robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
        assert res.reason == "timeout" and "feedback lagging" in res.details["message"]
        assert r.stopped_cleanly()
    finally:
        r.close()


class _SwallowingSocket:
    """An EGM socket whose ``call`` (sendto / recvfrom) is hit by a signal on its ``at``-th use: the handler's
    exception is raised inside abb-robot-client's bare ``except:``, which swallows it (as under load, for real)."""

    def __init__(self, sock, call: str, at: int, signum: int):
        self._sock, self._call, self._at, self._signum, self.uses = sock, call, at, signum, 0

    def __getattr__(self, name):
        fn = getattr(self._sock, name)
        if name != self._call:
            return fn

        def hit(*args):
            self.uses += 1
            if self.uses == self._at:
                from world.yumi_hw import safety
                safety._unwind(self._signum, None)
            return fn(*args)
        return hit


@pytest.mark.parametrize("call", ["sendto", "recvfrom"])
def test_sigterm_swallowed_in_the_last_egm_call_is_raised_after_the_stop(rig, call):
    """The signal lands in the bare ``except:`` of send_to_robot (the stream then sees a failed send) or of
    receive_from_robot (a silent arm): the motion must still end in SystemExit(143) after EGM and RAPID stop,
    never in an ExecutionResult."""
    import signal
    robot = rig.connect()
    egm = robot.channels["left"]._egm
    egm.socket = _SwallowingSocket(egm.socket, call, 40, signal.SIGTERM)
    with pytest.raises(SystemExit) as info:
        robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    assert info.value.code == 128 + signal.SIGTERM and egm.socket.uses >= 40
    assert rig.stopped_cleanly() and "SystemExit" in robot.fault


def test_signal_during_the_stop_does_not_skip_rapid_stop(rig):
    """A fault's stop path interrupted by SIGTERM at its EGM stop still stops RAPID, then exits."""
    import signal
    from world.yumi_hw import safety
    robot = rig.connect()
    egm_stop = robot.controller.egm_stop

    def interrupted_egm_stop():
        egm_stop()
        safety._unwind(signal.SIGTERM, None)
    robot.controller.egm_stop = interrupted_egm_stop
    def cut(cycle, t, q):
        if cycle == 20:
            rig.arms["left"].motors_on = False
    robot.on_cycle = cut
    try:
        with pytest.raises(SystemExit):
            robot.execute(_checked(min_jerk(HOME_Q, GOAL, 1.0)))
    finally:
        robot.controller.egm_stop = egm_stop
    assert rig.stopped_cleanly() and "motors are off" in robot.fault
