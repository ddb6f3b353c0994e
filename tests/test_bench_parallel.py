"""Trials are independent and seeded: the same seed gives the same result with 1 and 2 workers."""

from __future__ import annotations

import io
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from executive.bench.episode import Trial
from executive.bench.parallel import (ProgressBar, RayConnectError, RayUnavailableError, import_ray,
                                      parse_ray_address, probe_ray_address, run_trials)

ROOT = Path(__file__).resolve().parents[1]

KEYS = ("status", "steps", "smoothing_actions", "smoothing_actions_executed", "coverage", "coverage_after_action",
        "duration_s", "sufficiently_smoothed", "folded", "success", "failure")


def trials(backend: str, horizon: int, seeds=(0, 1)) -> list[Trial]:
    return [Trial(f"heuristic-{g}", "trees/instruction_fold.yaml", g, "heuristic", backend, s, i, horizon,
                  instruction=inst)
            for g, inst in (("towel", "experiments/instruction_towel_sim.yaml"),)
            for i, s in enumerate(seeds)]


def rounded(v):
    """Robot time is a difference of clock readings whose offset depends on what the process ran before: equal up
    to float rounding (1e-12 s), so compare at 1 us."""
    if isinstance(v, float):
        return round(v, 6)
    if isinstance(v, (list, tuple)):
        return [rounded(x) for x in v]
    return v


def same(a: list[dict], b: list[dict]) -> None:
    assert [r["seed"] for r in a] == [r["seed"] for r in b]
    for x, y in zip(a, b):
        assert x["status"] != "ERROR", x.get("traceback")
        assert {k: rounded(x.get(k)) for k in KEYS} == {k: rounded(y.get(k)) for k in KEYS}
        assert [(p["primitive"], p["status"]) for p in x["actions"]] == [(p["primitive"], p["status"])
                                                                         for p in y["actions"]]


def test_mock_results_do_not_depend_on_the_number_of_workers():
    ts = trials("mock", horizon=1)
    one = run_trials(ts, workers=1, progress=False)
    two = run_trials(list(reversed(ts)), workers=2, progress=False)  # other order, other processes
    same(one, list(reversed(two)))
    assert one[0]["coverage"] != one[1]["coverage"]  # different seeds, different scenes


@pytest.mark.slow
def test_sim_results_do_not_depend_on_the_number_of_workers():
    ts = trials("sim", horizon=1)
    same(run_trials(ts, workers=1, progress=False), run_trials(ts, workers=2, progress=False))


def test_progress_bar_prints_count_and_eta():
    s = io.StringIO()
    bar = ProgressBar(4, stream=s)
    bar.update("cell seed 0 SUCCESS")
    line = s.getvalue().strip()
    assert line.startswith("[######") and "1/4" in line and "25%" in line and "ETA" in line and "cell seed 0" in line


def test_ray_missing_is_one_clear_error_with_the_install_hint():
    try:
        import ray  # noqa: F401
        pytest.skip("ray is installed")
    except ImportError:
        pass
    with pytest.raises(RayUnavailableError, match=r'pip install "ray\[default\]==2.60.0"'):
        import_ray()


def test_ray_addresses_parse_and_bad_ones_name_the_valid_forms():
    assert parse_ray_address("local") is None and parse_ray_address("auto") is None
    assert parse_ray_address("head:6379") == ("head", 6379)
    assert parse_ray_address("ray://10.0.0.5:10001") == ("10.0.0.5", 10001)
    for bad in ("bogus", "head:", ":6379", "head:port", "head:70000", "ray://head", "http://head:80/x"):
        with pytest.raises(RayConnectError, match=r"not a Ray address; valid addresses: local .*ray://HOST:PORT"):
            parse_ray_address(bad)


def closed_port() -> int:
    with socket.socket() as s:  # a port just freed: nothing listens there
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_an_address_where_nothing_listens_fails_in_seconds_with_one_line():
    port = closed_port()
    t0 = time.monotonic()
    with pytest.raises(RayConnectError, match=rf"--ray 127.0.0.1:{port}: nothing answers at 127.0.0.1:{port} .*"
                                              r"ray start --head"):
        probe_ray_address(f"127.0.0.1:{port}", timeout_s=2.0)
    assert time.monotonic() - t0 < 5.0  # ray.init would retry for minutes, then exit the process
    r = subprocess.run([sys.executable, "-m", "executive", "bench", "experiments/paper.yaml", "--quick",
                        "--ray", f"127.0.0.1:{port}"], capture_output=True, text=True, cwd=ROOT, timeout=60)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith(f"error: --ray 127.0.0.1:{port}: nothing answers")


@pytest.mark.slow
def test_ray_results_match_one_worker():
    """The trials as Ray tasks on a Ray instance this test starts (--ray local): the same records as inline."""
    pytest.importorskip("ray")
    ts = trials("mock", horizon=1)
    same(run_trials(ts, workers=1, progress=False), run_trials(ts, ray_address="local", progress=False))


def test_a_ray_task_started_elsewhere_finds_the_trees(tmp_path, monkeypatch):
    """A Ray worker starts in the directory `ray start` ran in; the task moves to its node's checkout first, so the
    trial's relative paths (trees/, experiments/) resolve. Run here without ray: the task function itself."""
    import executive.bench.parallel as par

    monkeypatch.setattr(par, "init_worker", lambda: None)  # it would send this process's stdout to /dev/null
    monkeypatch.chdir(tmp_path)
    r = par._ray_trial(trials("mock", horizon=1)[0])
    assert r["status"] != "ERROR", r.get("traceback")
    assert Path.cwd() == par.REPO_ROOT


def test_a_refused_ray_connection_is_one_line(monkeypatch):
    """What ray.init raises when it reaches a head but cannot join (here: ray's own error type, as for a wrong
    authentication token) ends as one RayConnectError naming the address, not a traceback."""
    import types

    import executive.bench.parallel as par

    class RayError(Exception):
        pass

    def init(**_):
        raise RayError("RPC error: InvalidAuthToken: Authentication token is missing or incorrect.\nmore lines")

    fake = types.SimpleNamespace(init=init, exceptions=types.SimpleNamespace(RayError=RayError))
    monkeypatch.setattr(par, "import_ray", lambda: fake)
    with pytest.raises(RayConnectError, match=r"^--ray auto: RayError: RPC error: InvalidAuthToken: .*incorrect\.; "
                                              r"valid addresses"):
        par.connect_ray("auto")
