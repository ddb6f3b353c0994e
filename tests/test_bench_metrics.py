"""The paper's metrics on a synthetic set of episode records with known answers."""

from __future__ import annotations

import math

import numpy as np

import pytest

from executive.bench.report import table_md, timing_md
from executive.bench.stats import curves, executed_smoothing_actions, grasp_success, summarise_cell


def ep(success, duration, n_actions, cov, smoothed, actions, status=None):
    return {"cell": "c", "seed": 0, "success": success, "duration_s": duration, "smoothing_actions_executed": n_actions,
            "smoothing_actions": n_actions + 5, "coverage": [cov[0]], "coverage_after_action": cov[1:],
            "sufficiently_smoothed": smoothed, "status": status or ("SUCCESS" if success else "FAILURE"),
            "actions": [{"primitive": p, "status": s, "robot_time_s": t} for p, s, t in actions],
            "failure": "" if success else "horizon"}


F, P, D = "fling", "pick_and_place", "fold"
EPISODES = [
    ep(True, 100.0, 2, [0.3, 0.6, 0.9], True, [(F, "ok", 40), (P, "ok", 5), (D, "ok", 30), ("home", "ok", 2)]),
    ep(True, 110.0, 3, [0.2, 0.5, 0.8, 0.95], True, [(F, "ok", 40), (F, "ok", 40), (P, "ok", 5), (D, "ok", 25)]),
    ep(True, 120.0, 4, [0.4, 0.5, 0.6, 0.7, 0.9], True, [(F, "ok", 40), (D, "ok", 40)]),
    ep(False, 200.0, 10, [0.1, 0.2], False, [(F, "grasp_failed", 30), (F, "unreachable", 0), (F, "ok", 40)]),
    ep(False, 0.0, 0, [0.0], False, [], status="ERROR"),  # our exception: left out, counted as an error
]


def sd(xs):
    m = sum(xs) / len(xs)
    return math.sqrt(sum((x - m) ** 2 for x in xs) / (len(xs) - 1))


def test_table_one_metrics():
    s = summarise_cell(EPISODES, horizon=3)
    assert (s["trials"], s["errors"], s["successes"]) == (4, 1, 3)
    assert s["success_rate"] == pytest.approx(0.75)
    assert s["smoothing_actions"] == pytest.approx(4.75)  # executed actions, not the refused candidates
    assert s["smoothing_actions_se"] == pytest.approx(sd([2, 3, 4, 10]) / 2)
    assert s["duration_s"] == pytest.approx(110.0)  # successful folds only
    assert s["duration_se"] == pytest.approx(10.0 / math.sqrt(3))
    # failures count: 530 s of robot time for 3 folds
    assert s["cycle_s"] == pytest.approx(530.0 / 3)
    assert s["fph"] == pytest.approx(3600 * 3 / 530.0)
    assert s["cycle_se"] == pytest.approx(4 * sd([100, 110, 120, 200]) / 2 / 3)
    assert s["fph_se"] == pytest.approx(s["fph"] * s["cycle_se"] / s["cycle_s"])


def test_cycle_time_matches_the_papers_relation():
    """Table I: cycle = duration / success rate when failed trials take as long as successful ones."""
    eps = [ep(i < 14, 108.7, 3, [0.5], True, []) for i in range(15)]
    s = summarise_cell(eps)
    assert s["cycle_s"] == pytest.approx(108.7 / (14 / 15))
    assert s["fph"] == pytest.approx(3600 / s["cycle_s"])


def test_no_success_means_infinite_cycle_and_zero_fph():
    s = summarise_cell([EPISODES[3]])
    assert s["cycle_s"] is None and s["fph"] == 0.0 and s["duration_s"] is None and s["success_rate"] == 0.0


def test_refused_candidates_are_not_actions():
    acts = [{"primitive": F, "status": "unreachable", "robot_time_s": 0.0},
            {"primitive": "move", "status": "collision", "robot_time_s": 0.0},
            {"primitive": "move", "status": "collision", "robot_time_s": 1.5},  # hit something while moving
            {"primitive": F, "status": "grasp_failed", "robot_time_s": 9.0}, {"primitive": F, "status": "ok"},
            {"primitive": D, "status": "ok", "robot_time_s": 30.0},  # folding is not smoothing
            {"primitive": "move", "status": "ok", "robot_time_s": 4.0, "folding": True}]  # nor a move before a line
    assert executed_smoothing_actions(acts) == 3


def test_a_move_of_the_fold_phase_is_not_a_smoothing_action():
    from executive.metrics import ActionRecord, EpisodeMetrics

    m = EpisodeMetrics()
    m.add_action(ActionRecord("fling", "ok", "", 0.0, 10.0, {}))
    m.add_coverage(0.8)
    m.folding = True  # the instruction was registered
    m.add_action(ActionRecord("move", "ok", "", 10.0, 4.0, {}))
    m.add_coverage(0.8)
    assert m.smoothing_actions == 1 and m.coverage_after_action == [0.8] and m.actions[-1].folding


def test_grasp_success_counts_grasping_actions_that_held():
    rate, n = grasp_success(EPISODES)
    assert n == 11 and rate == pytest.approx(10 / 11)  # home and the unreachable candidate are not grasps


def test_timing_is_per_successful_trial():
    s = summarise_cell(EPISODES, horizon=3)
    assert s["timing_s"] == pytest.approx({F: 160 / 3, P: 10 / 3, D: 95 / 3, "home": 2 / 3})
    assert list(s["timing_s"])[:3] == [F, P, D]  # the paper's order
    assert "successful" in s["timing_basis"]


def test_curves_carry_the_last_coverage_and_count_smoothed_by_step():
    c = curves(EPISODES, horizon=3)
    assert c["trials"] == 4 and c["steps"] == [0, 1, 2, 3]
    assert c["coverage_mean"] == pytest.approx([(0.3 + 0.2 + 0.4 + 0.1) / 4, (0.6 + 0.5 + 0.5 + 0.2) / 4,
                                                (0.9 + 0.8 + 0.6 + 0.2) / 4, (0.9 + 0.95 + 0.7 + 0.2) / 4])
    # smoothed within k actions: ep0 after 2, ep1 after 3, ep2 after 4 (> H), ep3 never
    assert c["smoothed_rate"] == pytest.approx([0.0, 0.0, 0.25, 0.5])


def test_markdown_table_has_the_paper_columns_and_rows():
    cells = [{"name": "c", "method": "BiMaMa-Net", "approach": "Instruction", "garment": "tshirt", "policy": "bimama",
              "table": True, "summary": summarise_cell(EPISODES, 3),
              "paper": {"smoothing_actions": [3.0, 0.4], "success": 0.93, "fph": [30.8, 2.1]}},
             {"name": "s", "method": "Max Value Map", "approach": "Instruction", "garment": "tshirt",
              "policy": "max_value_map", "table": True, "skipped": "no checkpoint"}]
    md = table_md(cells)
    assert "| Smoothing actions | Duration [s] | Fold success | Cycle time [s] | FPH |" in md
    assert "4.8 ± 1.8" in md and "75% (3/4)" in md and "176.7 ± 30.5" in md and "20.4 ± 3.5" in md
    assert "*3.0 ± 0.4*" in md and "*93%*" in md and "skipped: no checkpoint" in md
    assert "| fling | pick_and_place | fold | home |" in timing_md(cells)


def test_the_fold_start_hook_runs_once_when_the_fold_phase_begins_and_is_not_written():
    from executive.metrics import EpisodeMetrics

    calls = []
    m = EpisodeMetrics(on_fold_start=lambda: calls.append(len(m.actions)))
    m.begin_folding()  # e.g. the turn before folding was planned ...
    m.begin_folding()  # ... then the instruction registered: the hand-over happened once
    assert m.folding and calls == [0]
    assert "on_fold_start" not in m.to_dict() and m.to_dict()["folding"] is True


def test_save_handover_keeps_the_cloth_nodes_where_the_fold_begins(tmp_path):
    from types import SimpleNamespace

    from executive.bench.episode import Trial, handover_path, save_handover
    from executive.metrics import EpisodeMetrics

    nodes = np.random.default_rng(0).normal(size=(240, 3))
    world = SimpleNamespace(ground_truth=SimpleNamespace(node_positions=lambda: nodes))
    metrics = EpisodeMetrics(coverage=[0.5, 0.93], steps=4)
    trial = Trial("heuristic-towel", "trees/instruction_fold.yaml", "towel", "heuristic", "sim", 7, 0,
                  save_handover=str(tmp_path / "h"))
    save_handover(trial, SimpleNamespace(world=world, metrics=metrics))
    path = handover_path(trial)
    assert path == tmp_path / "h" / "heuristic-towel-seed7.npz"
    with np.load(path) as z:
        assert np.array_equal(z["nodes"], nodes) and str(z["garment"]) == "towel" and int(z["seed"]) == 7
        assert float(z["coverage"]) == pytest.approx(0.93) and int(z["steps"]) == 4
    assert sorted(p.name for p in path.parent.iterdir()) == [path.name]  # no temporary file left
    save_handover(trial, SimpleNamespace(world=SimpleNamespace(), metrics=metrics))  # no ground truth: nothing


def test_start_states_are_found_by_cell_then_by_seed_and_garment(tmp_path):
    from executive.bench.cli import start_state

    def save(name, garment):
        np.savez(tmp_path / name, nodes=np.zeros((4, 3)), garment=garment)

    save("cell-a-seed3.npz", "towel")
    save("cell-b-seed3.npz", "towel")
    save("cell-c-seed4.npz", "tshirt")
    (tmp_path / "cell-d-seed5.npz").write_text("not an npz")
    assert start_state(str(tmp_path), "cell-b", "towel", 3).endswith("cell-b-seed3.npz")  # its own cell's first
    assert start_state(str(tmp_path), "other", "towel", 3).endswith("cell-a-seed3.npz")  # else the seed's
    assert start_state(str(tmp_path), "other", "towel", 4) == ""  # a t-shirt's state does not start a towel
    assert start_state(str(tmp_path), "other", "towel", 5) == ""  # nor does a broken file
    assert start_state(str(tmp_path / "missing"), "cell-a", "towel", 3) == ""
