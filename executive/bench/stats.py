"""The paper's metrics from episode records (plain dicts, one per trial; see :mod:`executive.bench.episode`).

Definitions (all robot time; the paper's, checked against its Table I where cycle = duration / success rate):

- smoothing actions: executed smoothing primitives (fling, pick-and-place, drag, fling-to-fold, move; candidates
  refused as unreachable or colliding before the robot moved do not count), mean +- standard error over the cell's trials;
- duration: mean +- SE of the episode time of the successful folds (the scene reset is not part of it);
- fold success: successful trials / trials (a trial succeeds when the tree folded every line within H actions AND
  the fold-success rule of :mod:`executive.bench.fold_success` accepts the final state);
- cycle time: total episode time of ALL trials (failures included) / successful folds, i.e. robot time per fold;
  SE = n x SE(episode time) / folds (the paper propagates the duration's SE the same way);
- FPH: 3600 / cycle time = 3600 x folds / total time; SE = FPH x SE(cycle) / cycle;
- grasp success: actions whose grasp still held after the action / actions that grasped (reset and home excluded);
- robot-time breakdown: mean robot time per primitive per successful trial (all trials if none succeeded);
- curves: coverage after k action steps (k = 0 is the first look; a finished episode keeps its last value) and the
  rate of trials declared Sufficiently Smoothed within k steps, k = 0..H (a step is one policy decision and its
  execution, grasp retries included; the coverage is measured once per step).

Trials that end in an exception of our own code (status ERROR) are left out and counted separately, as the paper
left out trials that ended in motion-planning errors.
"""

from __future__ import annotations

import math
from collections import defaultdict

import numpy as np

SMOOTHING = ("fling", "pick_and_place", "drag", "fling_to_fold", "move")  # executive.metrics.SMOOTHING_PRIMITIVES
GRASPING = ("fling", "pick_and_place", "drag", "fling_to_fold", "move", "fold", "two_second_fold")
TIMING_ORDER = ("fling", "drag", "pick_and_place", "fling_to_fold", "move", "fold", "two_second_fold")


def mean_se(xs) -> tuple[float | None, float | None]:
    x = np.asarray([v for v in xs if v is not None], dtype=float)
    if len(x) == 0:
        return None, None
    return float(x.mean()), (float(x.std(ddof=1) / math.sqrt(len(x))) if len(x) > 1 else None)


def executed_smoothing_actions(actions: list[dict]) -> int:
    """Smoothing primitives the robot executed: ok or grasp-failed, or any that took robot time (refused candidates,
    unreachable or colliding before the robot moved, are not actions); moves of the fold phase are not smoothing."""
    return sum(1 for a in actions if a["primitive"] in SMOOTHING and not a.get("folding", False)
               and (a["status"] in ("ok", "grasp_failed") or float(a.get("robot_time_s", 0.0)) > 0.0))


def n_actions(e: dict) -> int:
    """Executed smoothing actions (refused, unreachable candidates are not actions)."""
    return int(e.get("smoothing_actions_executed", e.get("smoothing_actions", 0)))


def valid(episodes: list[dict]) -> list[dict]:
    return [e for e in episodes if e.get("status") != "ERROR"]


def coverage_series(e: dict, horizon: int) -> list[float]:
    s = ([e["coverage"][0]] if e.get("coverage") else []) + list(e.get("coverage_after_action", []))
    if not s:
        return []
    s = s[: horizon + 1]
    return s + [s[-1]] * (horizon + 1 - len(s))


def curves(episodes: list[dict], horizon: int) -> dict:
    eps = valid(episodes)
    series = [s for s in (coverage_series(e, horizon) for e in eps) if s]
    cov = np.asarray(series, dtype=float).reshape(len(series), horizon + 1)
    smoothed = np.array([[bool(e.get("sufficiently_smoothed")) and len(e.get("coverage_after_action", [])) <= k
                          for k in range(horizon + 1)] for e in eps], dtype=float).reshape(len(eps), horizon + 1)

    def se(a):
        return (a.std(axis=0, ddof=1) / math.sqrt(len(a))).tolist() if len(a) > 1 else [None] * (horizon + 1)

    return {"steps": list(range(horizon + 1)),
            "coverage_mean": cov.mean(axis=0).tolist() if len(cov) else [],
            "coverage_se": se(cov) if len(cov) else [],
            "smoothed_rate": smoothed.mean(axis=0).tolist() if len(smoothed) else [],
            "smoothed_se": se(smoothed) if len(smoothed) else [],
            "trials": len(eps)}


def grasp_success(episodes: list[dict]) -> tuple[float | None, int]:
    acts = [a for e in valid(episodes) for a in e.get("actions", [])
            if a["primitive"] in GRASPING and a["status"] in ("ok", "grasp_failed")]
    if not acts:
        return None, 0
    return sum(a["status"] == "ok" for a in acts) / len(acts), len(acts)


def timing(episodes: list[dict]) -> tuple[dict[str, float], str]:
    eps = valid(episodes)
    ok = [e for e in eps if e.get("success")]
    basis, use = ("successful trials", ok) if ok else ("all trials (none succeeded)", eps)
    tot: dict[str, float] = defaultdict(float)
    for e in use:
        for a in e.get("actions", []):
            tot[a["primitive"]] += float(a.get("robot_time_s", 0.0))
    n = max(1, len(use))
    order = [p for p in TIMING_ORDER if p in tot] + sorted(p for p in tot if p not in TIMING_ORDER)
    return {p: tot[p] / n for p in order}, basis


def summarise_cell(episodes: list[dict], horizon: int = 10) -> dict:
    eps = valid(episodes)
    n, k = len(eps), sum(1 for e in eps if e.get("success"))
    t = [float(e["duration_s"]) for e in eps]
    total = float(sum(t))
    _, t_se = mean_se(t)
    sa, sa_se = mean_se([n_actions(e) for e in eps])
    dur, dur_se = mean_se([e["duration_s"] for e in eps if e.get("success")])
    cycle = total / k if k else None
    cycle_se = n * t_se / k if (k and t_se is not None) else None
    fph = 3600.0 * k / total if total > 0 else 0.0
    fph_se = fph * cycle_se / cycle if (cycle and cycle_se is not None) else None
    gs, n_grasps = grasp_success(eps)
    tm, basis = timing(eps)
    return {"trials": n, "errors": len(episodes) - n, "successes": k,
            "success_rate": k / n if n else None,
            "smoothing_actions": sa, "smoothing_actions_se": sa_se,
            "duration_s": dur, "duration_se": dur_se,
            "cycle_s": cycle, "cycle_se": cycle_se, "fph": fph, "fph_se": fph_se,
            "total_robot_time_s": total, "grasp_success": gs, "grasps": n_grasps,
            "timing_s": tm, "timing_basis": basis, "curves": curves(eps, horizon),
            "failures": sorted({e.get("failure", "") for e in eps if not e.get("success")} - {""})}
