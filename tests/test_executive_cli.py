"""The CLI in a subprocess: bad trees give one file:line message and no traceback; run records a readable .rrd."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BAD = sorted((ROOT / "tests/cases/bad_trees").glob("*.yaml"))
RERUN = Path(sys.executable).parent / "rerun"


def cli(*args, env=None, timeout=120):
    e = {**os.environ, "PYTHONPATH": str(ROOT / "tests"), **(env or {})}
    return subprocess.run([sys.executable, "-m", "executive", *args], cwd=ROOT, capture_output=True, text=True,
                          env=e, timeout=timeout)


def test_there_are_at_least_twelve_kinds_of_bad_tree():
    assert len(BAD) >= 12


@pytest.mark.parametrize("path", BAD, ids=lambda p: p.stem)
def test_bad_tree_gives_one_clear_message(path):
    expect = path.read_text().splitlines()[0].removeprefix("# expect: ")
    r = cli("validate", str(path.relative_to(ROOT)))
    assert r.returncode == 1
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    assert "Traceback" not in r.stderr + r.stdout
    assert re.match(r"^tests/cases/bad_trees/[\w.]+\.yaml:\d+: ", lines[0]), lines[0]
    assert re.search(expect, lines[0]), lines[0]


def test_run_with_a_bad_tree_fails_before_opening_a_world():
    r = cli("run", "tests/cases/bad_trees/unknown_port.yaml", "--backend", "nonexistent")
    assert r.returncode == 1 and "unknown_port.yaml:4: unknown port 'image'" in r.stderr
    assert "Traceback" not in r.stderr


def test_unknown_backend_names_the_valid_ones():
    r = cli("run", "trees/smooth.yaml", "--backend", "nonexistent")
    assert r.returncode == 1 and "unknown world backend 'nonexistent'" in r.stderr and "mock" in r.stderr
    assert "Traceback" not in r.stderr


def test_validate_every_shipped_tree():
    r = cli("validate", *sorted(str(p.relative_to(ROOT)) for p in (ROOT / "trees").glob("*.yaml")))
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("ok  ") == len(list((ROOT / "trees").glob("*.yaml")))


@pytest.mark.parametrize("sub", ["run", "validate", "show", "list", "export-xml"])
def test_help_of_every_subcommand(sub):
    r = cli(sub, "--help")
    assert r.returncode == 0 and "usage:" in r.stdout


def test_bad_flag_is_one_line_and_exit_2():
    r = cli("show", "trees/smooth.yaml", "--colour")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "unrecognized arguments" in r.stderr


def test_missing_component_is_one_message():
    r = cli("run", "trees/smooth.yaml", "--policy", "nosuchpolicy", "--quiet")
    assert r.returncode == 1 and "policy 'nosuchpolicy'" in r.stderr
    assert "Traceback" not in r.stderr


def test_list_shows_nodes_ports_and_components():
    r = cli("list")
    assert r.returncode == 0
    for needle in ("RunPrimitive:", "in   primitive: str = ''", "out  result: SkillResult", "Timeout:",
                   "skill      fling            skills.fling:Fling"):
        assert needle in r.stdout, needle


def test_show_dot():
    r = cli("show", "trees/smooth.yaml", "--dot")
    assert r.returncode == 0 and r.stdout.lstrip().startswith("digraph")


def rrd_entities(path: Path) -> set[str]:
    out = subprocess.run([str(RERUN), "rrd", "print", str(path)], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    return set(re.findall(r" - (/[^ ]+) - data columns", out.stdout))


def test_run_on_the_mock_backend_prints_a_summary_and_records(tmp_path):
    rrd = tmp_path / "episode.rrd"
    r = cli("--plugin", "executive_fakes_plugin", "run", "trees/instruction_fold.yaml", "--backend", "mock", "--policy",
            "fake", "--perception", "fake", "--episodes", "2", "--seed", "5", "--record", str(rrd),
            "--json", str(tmp_path / "m.json"), env={"FAKE_POLICY": "fling,drag,fling,fling",
                                                     "FAKE_OUTCOMES": "fling=grasp_failed"}, timeout=300)
    assert r.returncode == 0, r.stderr
    assert "FPH" in r.stdout and "cycle time" in r.stdout and "coverage after each action" in r.stdout
    assert re.search(r"^0\s+5\s+SUCCESS\s+5 ", r.stdout, re.M), r.stdout  # fling (grasp failed), its retry, drag, fling, fling
    assert "episode 1: SUCCESS" in r.stderr
    assert "tree success 100%" in r.stdout and "fold rule:" not in r.stdout  # the mock world is not judged
    assert rrd.stat().st_size < 50e6
    ents = rrd_entities(rrd)
    for e in ("/bt/tick", "/bt/tree", "/bt/blackboard", "/world/camera/gray", "/world/camera/depth",
              "/world/camera/mask", "/policy/value_map", "/world/poses", "/world/trajectories/fling",
              "/world/cloth", "/robot/joint_transforms/yumi_joint_1_l", "/metrics/coverage", "/events"):
        assert e in ents, e
    assert any(e.startswith("/robot/yumi") for e in ents)  # the URDF


def test_failed_episode_gives_exit_1_and_the_reason():
    r = cli("--plugin", "executive_fakes_plugin", "run", "trees/smooth.yaml", "--backend", "fakeworld", "--policy", "fake",
            "--perception", "fake", "--param", "horizon=2", "--quiet",
            env={"FAKE_POLICY": "fling,fling,fling,fling"})
    assert r.returncode == 1
    assert "horizon of 2 actions reached without Sufficiently Smoothed" in r.stdout


@pytest.mark.parametrize("verdict,expect", [
    ({"success": True, "iou": 0.85, "keypoint_err_max_m": 0.048, "height_max_m": 0.053, "reasons": []},
     "fold rule (sim ground truth) PASS: IoU 0.85, worst keypoint 4.8 cm, highest node 5.3 cm"),
    ({"success": False, "iou": 0.62, "keypoint_err_max_m": 0.169, "height_max_m": 0.073,
      "reasons": ["mask IoU 0.62 < 0.70", "keypoint shoulder_left 16.9 cm from its folded place (> 6 cm)"]},
     "FAIL: IoU 0.62, worst keypoint 16.9 cm, highest node 7.3 cm -- mask IoU 0.62 < 0.70; keypoint shoulder_left"),
    ({"error": "no instruction 'x'"}, "fold rule not applied: no instruction 'x'"),
])
def test_the_fold_rule_verdict_line(verdict, expect):
    from executive.cli import _verdict_line

    assert expect in _verdict_line(verdict)


@pytest.mark.slow
def test_run_judges_the_folded_flat_towel_by_the_fold_rule(tmp_path):
    """From the flat towel the tree folds its 3 lines; in simulation run prints the rule's verdict and stores it."""
    import json

    out = tmp_path / "m.json"
    r = subprocess.run([sys.executable, "-m", "executive", "run", "trees/fold_lines.yaml", "--garment", "towel",
                        "--no-reset", "--quiet", "--json", str(out)], capture_output=True, text=True, cwd=ROOT,
                       timeout=900)
    assert r.returncode == 0, r.stderr[-2000:]
    assert re.search(r"episode 0: fold rule \(sim ground truth\) (PASS|FAIL): IoU 0\.\d\d", r.stdout)
    assert re.search(r"^fold rule: [01]/1 episodes pass", r.stdout, re.M)
    rule = json.loads(out.read_text())["episodes"][0]["fold_rule"]
    assert rule["iou"] > 0.7 and rule["keypoint_err_max_m"] < 0.08  # measured 0.78 / 5.1 cm (2026-12-15)
