"""Trials are independent and seeded: the same seed gives the same result with 1 and 2 workers."""

from __future__ import annotations

import io

import pytest

from executive.bench.episode import Trial
from executive.bench.parallel import ProgressBar, RayUnavailableError, import_ray, run_trials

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
