"""Process-level behaviour of the YuMi backend: the dry-run CLI, and SIGTERM mid-motion stopping the arms."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from test_yumi_hw_fakes import FakeEgmArm, FakeRws, _checked, min_jerk, write_config
from test_yumi_hw_robot import Rig
from world.types import HOME_LEFT, HOME_Q, HOME_RIGHT
from world.yumi_hw.__main__ import main

ROOT = Path(__file__).resolve().parents[1]


def test_dry_run_cli_reads_everything_and_writes_nothing(tmp_path, capsys):
    r = Rig(tmp_path)
    try:
        assert main(["check", "--config", r.cfg.source_path]) == 0
        out = capsys.readouterr().out
        assert "controller: state motoron, mode AUTO" in out and "dry run ok: nothing was moved" in out
        assert "event-log error" not in out  # old errors stay out; new ones would be listed
        assert "left: ABB axes 1-6" in out and "gripper 25.0 mm" in out and "camera: 256x192" in out
        assert not [c for c in r.rws.calls if c[0] == "POST"]
    finally:
        r.close()


def test_cli_bad_config_exits_2_with_one_line(tmp_path, capsys):
    p = tmp_path / "c.yaml"
    p.write_text("type: yumi\ncontroller: {rws_url: http://x}\nsafety: {speed_ratio: 0}\n")
    assert main(["validate", "--config", str(p)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "c.yaml:3: key 'safety.speed_ratio'" in err


_CHILD = textwrap.dedent("""
    import faulthandler, signal, sys
    faulthandler.register(signal.SIGUSR1)  # the parent asks for the stacks if the child hangs
    import numpy as np
    from world.types import JointTrajectory
    from world.yumi_hw import load_config, make_yumi_world
    z = np.load({traj!r})
    traj = JointTrajectory(z["t_s"], z["q"], z["qd"], checked_fingerprint=str(z["fp"]))  # checked by the parent
    assert traj.is_checked
    world = make_yumi_world(config=load_config({cfg!r}))
    world.connect()
    print("ports", world.robot.egm_ports["left"], world.robot.egm_ports["right"], flush=True)
    sys.stdin.readline()
    res = world.robot.execute(traj)
    print("finished without being stopped:", res.ok, res.reason, res.details.get("message"), flush=True)
""")


@pytest.mark.skipif(not hasattr(signal, "SIGTERM") or os.name != "posix", reason="POSIX signals")
def test_sigterm_mid_motion_stops_egm_and_rapid_before_exit(tmp_path):
    arms = {"left": FakeEgmArm(HOME_LEFT), "right": FakeEgmArm(HOME_RIGHT)}
    rws = FakeRws(arms)
    # The fakes run in this (possibly starved) process: generous watchdog/start timeouts so that only the SIGTERM
    # can end the child's 100 s motion early; its stop path is what is under test.
    cfg = write_config(tmp_path, rws.url, **{"safety.speed_ratio": 0.2, "egm.watchdog_timeout_s": 5.0,
                                             "egm.start_timeout_s": 10.0})
    traj = _checked(min_jerk(HOME_Q, HOME_Q + 0.3, 20.0))  # the motion layer's check, here in the parent
    np.savez(tmp_path / "traj.npz", t_s=traj.t_s, q=traj.q, qd=traj.qd, fp=traj.checked_fingerprint)
    script = _CHILD.format(traj=str(tmp_path / "traj.npz"), cfg=cfg.source_path)
    child = subprocess.Popen([sys.executable, "-c", script], cwd=ROOT, stdin=subprocess.PIPE,
                             stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = child.stdout.readline().split()
        assert line[:1] == ["ports"], child.stderr.read()
        arms["left"].target, arms["right"].target = ("127.0.0.1", int(line[1])), ("127.0.0.1", int(line[2]))
        child.stdin.write("go\n")
        child.stdin.flush()
        for _ in range(1500):  # bounded: up to 15 s for the motion to get going (loaded machine)
            if len(arms["left"].records) >= 50:
                break
            time.sleep(0.01)
        assert len(arms["left"].records) >= 50
        child.send_signal(signal.SIGTERM)
        try:
            out, err = child.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            child.send_signal(signal.SIGUSR1)
            time.sleep(1.0)
            child.kill()
            pytest.fail("child still running 15 s after SIGTERM:\n" + child.communicate()[1])
    finally:
        if child.poll() is None:
            child.kill()
        rws.close()
        for a in arms.values():
            a.close()
    report = f"exit code {child.returncode}\n--- child stdout:\n{out}\n--- child stderr:\n{err}"
    assert child.returncode == 128 + signal.SIGTERM and "finished" not in out, report
    posts = [c for c in rws.calls if c[0] == "POST"]
    egm_stop = [i for i, c in enumerate(posts) if c[1].endswith("/EGM_STOP") and c[2].get("lvalue") == "1"]
    rapid_stop = [i for i, c in enumerate(posts) if c[1] == "rw/rapid/execution" and c[2].get("stopmode") == "stop"]
    assert egm_stop and rapid_stop and egm_stop[0] < rapid_stop[0], report
    assert "stopping the arms: SystemExit" in err, report
