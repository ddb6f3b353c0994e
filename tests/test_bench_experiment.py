"""Experiment files: validation (file:line, key, valid choices), expansion, --quick, skipped cells, the CLI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from executive.bench.cli import preflight
from executive.bench.experiment import BenchConfigError, load_experiment

ROOT = Path(__file__).resolve().parents[1]
GOOD = """\
name: t
backend: mock
episodes: 3
cells:
  - name: h
    tree: trees/instruction_fold.yaml
    garment: [towel, tshirt, tshirt_unseen]
    policy: heuristic
  - name: b
    tree: trees/instruction_fold.yaml
    garment: tshirt
    policy: bimama
    checkpoint: /nonexistent/bimama.pt
"""


def write(tmp_path, text: str) -> str:
    p = tmp_path / "exp.yaml"
    p.write_text(text)
    return str(p)


def test_cells_expand_over_lists_and_share_seeds(tmp_path):
    e = load_experiment(write(tmp_path, GOOD))
    assert [c.name for c in e.cells] == ["h-towel", "h-tshirt", "h-tshirt_unseen", "b"]
    assert all(c.episodes == 3 for c in e.cells) and e.seeds(e.cells[0]) == [0, 1, 2] == e.seeds(e.cells[3])
    moved = load_experiment(write(tmp_path, GOOD), episodes=2, seed=30)  # bench's --episodes / --seed
    assert moved.seeds(moved.cells[0]) == [30, 31] == moved.seeds(moved.cells[3])


def test_quick_keeps_two_trials_of_towel_and_tshirt(tmp_path):
    e = load_experiment(write(tmp_path, GOOD), quick=True)
    assert [c.garment for c in e.cells] == ["towel", "tshirt", "tshirt"] and {c.episodes for c in e.cells} == {2}


def test_paper_experiment_loads():
    e = load_experiment(str(ROOT / "experiments/paper.yaml"))
    names = {c.name for c in e.cells}
    assert {"bimama-instruction-tshirt", "maxvaluemap-instruction-tshirt", "bimama-2s-tshirt", "bimama-f2f-tshirt",
            "bimama-instruction-towel-unseen", "bimama-instruction-tshirt-unseen", "onlyflings-tshirt"} <= names
    assert {c.episodes for c in e.cells} == {15} and e.horizon == 10


@pytest.mark.parametrize("old, new, match", [
    ("episodes: 3", "episodez: 3", r"exp.yaml:3: episodez: unknown key in experiment \(valid: name, doc"),
    ("garment: tshirt\n", "garment: sock\n", r"exp.yaml:11: garment: unknown garment 'sock' \(valid: tshirt"),
    ("policy: heuristic", "policy: magic", r"exp.yaml:8: policy: unknown policy 'magic' \(valid: .*bimama"),
    ("tree: trees/instruction_fold.yaml\n    garment: tshirt", "tree: trees/nope.yaml\n    garment: tshirt",
     r"exp.yaml:10: tree: no such tree file 'trees/nope.yaml'"),
    ("backend: mock", "backend: moon", r"exp.yaml:2: backend: unknown backend 'moon' \(valid: mock"),
    ("episodes: 3", "episodes: -1", r"exp.yaml:3: episodes: expected an integer >= 1"),
    ("    policy: bimama\n", "    policy: bimama\n    colour: red\n", r"exp.yaml:13: colour: unknown key in cells\[1\]"),
    ("    policy: bimama\n", "    policy: bimama\n    skill_params: {fold: {nope: 1}}\n",
     r"exp.yaml:13: skill_params: fold.nope: no such field of FoldParams; valid: .*approach_height_step_m"),
    ("    policy: bimama\n", "    policy: bimama\n    skill_params: {fold: {arc_apex_ratio: high}}\n",
     r"exp.yaml:13: skill_params: fold.arc_apex_ratio: takes a number \(default 0.3\), got 'high'"),
    ("    policy: bimama\n", "    policy: bimama\n    skill_params: {flying: {}}\n",
     r"exp.yaml:13: skill_params: unknown primitive 'flying' \(valid: .*fold"),
])
def test_mistakes_name_file_line_key_and_choices(tmp_path, old, new, match):
    assert old in GOOD
    with pytest.raises(BenchConfigError, match=match):
        load_experiment(write(tmp_path, GOOD.replace(old, new, 1)))


def test_missing_checkpoint_skips_the_cell_with_a_reason(tmp_path):
    e = load_experiment(write(tmp_path, GOOD))
    assert "checkpoint /nonexistent/bimama.pt does not exist" in preflight(e.cells[3], "mock")
    assert preflight(e.cells[0], "mock") == ""


def test_cli_bad_file_is_one_line_and_exit_1(tmp_path):
    p = write(tmp_path, GOOD.replace("garment: tshirt\n", "garment: sock\n"))
    r = subprocess.run([sys.executable, "-m", "executive", "bench", p], capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith("error: ") and "unknown garment 'sock'" in r.stderr
    r = subprocess.run([sys.executable, "-m", "executive", "bench", write(tmp_path, GOOD), "--seed", "-1"],
                       capture_output=True, text=True, cwd=ROOT)
    assert r.returncode == 1 and r.stderr.strip().splitlines()[-1] == "error: --seed must be >= 0"


def test_from_jsonl_tables_a_cut_short_run(tmp_path):
    """A run killed mid-way leaves episodes.jsonl (maybe with a torn last line); --from-jsonl writes its results."""
    import json

    exp = write(tmp_path, "name: t\nbackend: mock\nepisodes: 2\nhorizon: 1\ncells:\n  - name: h\n"
                          f"    tree: {ROOT}/trees/instruction_fold.yaml\n    garment: towel\n    policy: heuristic\n")
    run = subprocess.run([sys.executable, "-m", "executive", "bench", exp, "--workers", "1", "--quiet", "--out",
                          str(tmp_path / "full")], capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr
    lines = (tmp_path / "full" / "episodes.jsonl").read_text().splitlines()
    assert len(lines) == 2
    cut = tmp_path / "cut.jsonl"
    cut.write_text(lines[0] + "\n" + lines[1][: len(lines[1]) // 2])  # killed while writing the second trial
    r = subprocess.run([sys.executable, "-m", "executive", "bench", exp, "--from-jsonl", str(cut), "--out",
                        str(tmp_path / "partial")], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 0, r.stderr
    assert "torn last line dropped" in r.stderr
    res = json.loads((tmp_path / "partial" / "results.json").read_text())
    assert "1 of 2 trials" in res["mode"]
    assert json.loads(r.stdout.strip().splitlines()[-1])["h"]["trials"] == 1
    other = tmp_path / "other.jsonl"
    other.write_text(json.dumps({**json.loads(lines[0]), "cell": "nope"}) + "\n")
    bad = subprocess.run([sys.executable, "-m", "executive", "bench", exp, "--from-jsonl", str(other)],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert bad.returncode != 0 and "other.jsonl:1: cell 'nope' is not in the experiment" in bad.stderr
    assert "Traceback" not in bad.stderr


def test_commit_is_read_from_a_git_archive_export(tmp_path):
    """`git archive` fills in executive/bench/COMMIT (export-subst); the bench records that id for the run."""
    import executive.bench.cli as cli

    root = Path(cli.__file__).parents[2]
    if not (root / ".git").exists():
        pytest.skip("not a git checkout")
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True).stdout
    export = tmp_path / "export"
    export.mkdir()
    archive = subprocess.run(["git", "archive", "HEAD", "executive/bench/COMMIT"], cwd=root, capture_output=True)
    subprocess.run(["tar", "-x", "-C", str(export)], input=archive.stdout, check=True)
    stamped = (export / "executive/bench/COMMIT").read_text().strip()
    assert stamped == head.strip()
    assert (root / "executive/bench/COMMIT").read_text().startswith("$Format")  # the checkout keeps the template


def test_commit_prefers_the_stamp_and_marks_local_changes(tmp_path, monkeypatch):
    import executive.bench.cli as cli

    stamp = tmp_path / "COMMIT"
    stamp.write_text("abc1234\n")
    monkeypatch.setattr(cli, "COMMIT_FILE", stamp)
    assert cli._commit() == "abc1234"
    stamp.write_text("$Format:%h$\n")  # an unsubstituted template outside any checkout: unknown, not a guess
    assert cli._commit() == ""


def test_policy_params_reach_the_policy_and_a_wrong_one_is_a_mistake_not_a_skip(tmp_path):
    from executive.bench.policies import policy_kwargs
    from executive.errors import ExecutiveError

    text = GOOD.replace("    policy: heuristic\n", "    policy: heuristic\n    policy_params: {done_coverage: 0.88}\n", 1)
    e = load_experiment(write(tmp_path, text))
    assert e.cells[0].policy_params == {"done_coverage": 0.88} and e.cells[3].policy_params == {}
    assert policy_kwargs("heuristic", "", 4, "towel", e.cells[0].policy_params) == {"garment": "towel",
                                                                                  "done_coverage": 0.88}
    assert preflight(e.cells[0], "mock") == ""
    for bad, says in (("{done_coverage: 1.5}", "done_coverage must be a coverage in [0, 1], got 1.5"),
                      ("{done_coverge: 0.9}", "done_coverge"), ("{corner_flings: maybe}", "true or false")):
        e = load_experiment(write(tmp_path, GOOD.replace("    policy: heuristic\n",
                                                         f"    policy: heuristic\n    policy_params: {bad}\n", 1)))
        with pytest.raises(ExecutiveError, match=r"cell h-towel: policy_params ") as info:
            preflight(e.cells[0], "mock")
        assert says in str(info.value)
    with pytest.raises(BenchConfigError, match=r"exp.yaml:9: policy_params: expected a mapping NAME: VALUE"):
        load_experiment(write(tmp_path, GOOD.replace("    policy: heuristic\n",
                                                     "    policy: heuristic\n    policy_params: [1, 2]\n", 1)))


def test_skill_params_reach_the_trials_primitives(tmp_path):
    from executive.bench.episode import Trial, _skills

    e = load_experiment(write(tmp_path, GOOD.replace("    policy: heuristic\n", "    policy: heuristic\n"
                                                     "    skill_params: {fold: {approach_height_step_m: 0.0, "
                                                     "fallback_apex_ratios: [0.15], grasp: {push_in_m: 0.02}}}\n")))
    cell = e.cells[0]
    assert cell.skill_params == {"fold": {"approach_height_step_m": 0.0, "fallback_apex_ratios": [0.15],
                                          "grasp": {"push_in_m": 0.02}}}
    trial = Trial(cell.name, cell.tree, cell.garment, cell.policy, "mock", 0, 0, skill_params=cell.skill_params)
    fold = _skills(None, trial)["fold"].skill.params
    assert fold.approach_height_step_m == 0.0 and fold.fallback_apex_ratios == (0.15,)
    assert fold.grasp.push_in_m == 0.02 and fold.grasp.approach_height_m == 0.06  # the rest of the grasp kept
    assert _skills(None, Trial(cell.name, cell.tree, cell.garment, cell.policy, "mock", 0, 0))["fold"].skill.params \
        .approach_height_step_m == 0.015  # no skill_params: the defaults


def test_cli_start_states_without_any_state_is_one_line_and_exit_1(tmp_path):
    (tmp_path / "states").mkdir()
    r = subprocess.run([sys.executable, "-m", "executive", "bench", write(tmp_path, GOOD.replace("backend: mock",
                                                                                              "backend: sim")),
                        "--start-states", str(tmp_path / "states"), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "no saved state of any trial's seed and garment (it holds 0 .npz files)" in r.stderr.splitlines()[-1]
    assert "no saved state in" in r.stderr  # each cell's skipped seeds are named
    # cloth states are the simulator's: another backend is refused before anything runs
    r = subprocess.run([sys.executable, "-m", "executive", "bench", write(tmp_path, GOOD), "--save-handover",
                        str(tmp_path / "states"), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.splitlines()[-1] == "error: --save-handover needs the sim backend (this run's backend: mock)"


def test_cli_start_state_of_another_node_count_is_one_line_naming_the_file(tmp_path):
    path = write(tmp_path, GOOD.replace("backend: mock", "backend: sim"))
    exp = load_experiment(path)
    cell = exp.cells[0]
    (tmp_path / "states").mkdir()
    bad = tmp_path / "states" / f"{cell.name}-seed{exp.seed}.npz"
    np.savez(bad, nodes=np.ones((10, 3)), garment=cell.garment)
    r = subprocess.run([sys.executable, "-m", "executive", "bench", path, "--cells", cell.name,
                        "--start-states", str(tmp_path / "states"), "--out", str(tmp_path / "out")],
                       capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert r.stderr.splitlines()[-1].startswith(f"error: --start-states {bad}: nodes of shape (10, 3), the ")
