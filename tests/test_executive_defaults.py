"""What `python -m executive run` does without flags, the default (image-only) policy, recovery and the shipped fold
instructions; the yumi backend path. A full simulated episode is marked slow."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import py_trees
import pytest
from py_trees.common import Status

from executive.build import build_tree
from executive.cli import build_parser
from executive.metrics import ActionRecord, EpisodeMetrics
from executive.spec import TreeSpec  # noqa: F401  (the loader's output type)
from executive_fakes import FakeWorld, clear_blackboard, fake_skills, make_ctx, run_tree_file  # noqa: F401

ROOT = Path(__file__).resolve().parent.parent


def test_run_defaults_are_the_simulator_the_tshirt_and_the_image_only_policy():
    a = build_parser().parse_args(["run", "trees/instruction_fold.yaml"])
    assert (a.backend, a.garment, a.policy, a.seed) == ("sim", "tshirt", "heuristic", 0)


def test_refused_plans_are_attempts_not_smoothing_actions():
    m = EpisodeMetrics()
    m.add_action(ActionRecord("fling", "unreachable", "ik_failed", 0.0, 0.0, {}))
    m.add_coverage(0.3)
    m.add_action(ActionRecord("fling", "ok", "", 0.0, 9.0, {"motion": 9.0}))
    m.add_action(ActionRecord("move", "grasp_failed", "", 9.0, 3.0, {"motion": 3.0}))  # moved: counts
    m.add_coverage(0.6)
    assert (m.smoothing_actions, m.refused_attempts) == (2, 1)
    assert m.coverage_after_action == [0.6]


class _AwayRobot(FakeWorld().robot.__class__):
    """The fake clock robot, standing away from home and holding cloth in the left gripper."""

    def __init__(self):
        super().__init__()
        self.q = np.zeros(14)

    def joint_positions(self):
        return self.q

    def holding(self, arm):
        return arm == "left"


@pytest.mark.parametrize("away", [True, False])
def test_go_home_recovers_only_when_needed(away, tmp_path):
    from executive.loader import load_tree

    src = tmp_path / "go_home.yaml"
    src.write_text("root: {type: GoHome, name: Recover}\n")
    spec = load_tree(src)
    world = FakeWorld()
    if away:
        world.robot = _AwayRobot()
    ctx = make_ctx(world=world, skills=fake_skills(ticks=1))
    tree = py_trees.trees.BehaviourTree(build_tree(spec))
    tree.setup(context=ctx)
    tree.tick()
    if away:  # Expect 1. R (the home skill takes one world step)  2. S
        assert tree.root.status == Status.RUNNING
        tree.tick()
        assert [(a.primitive, a.status) for a in ctx.metrics.actions] == [("home", "ok")]
        assert "holding (left)" in ctx.metrics.actions[0].reason and ctx.metrics.smoothing_actions == 0
    else:  # Expect 1. S at once, nothing run
        assert ctx.metrics.actions == [] and ctx.skills["home"].runs == []
    assert tree.root.status == Status.SUCCESS



def run_fold_lines(ctx, max_ticks: int = 300, params: dict | None = None):
    return run_tree_file("fold_lines", ctx, max_ticks, params)

@pytest.mark.parametrize("outcomes,runs,folded", [
    (["unreachable", "ok", "ok"], [None, 0, None], True),  # line 1: bimanual refused, one arm (middle) ok
    (["grasp_failed", "ok", "ok"], [None, None, None], True),  # a grasp failure retries the (re-planned) fold
    # nothing reachable: each of the 3 passes (from a fresh image) tries every candidate, then a clean FAILURE
    (["collision"] + ["unreachable"] * 11, [None, 0, 1, 2] * 3, False),
])
def test_fold_line_falls_back_to_one_arm_only_when_unreachable(outcomes, runs, folded):
    from executive_fakes import FakePerception

    ctx = make_ctx(skills=fake_skills({"fold": outcomes}, ticks=1), perception=FakePerception(lines=2))
    root = run_fold_lines(ctx)
    assert [a.details.get("single_arm") for a in ctx.skills["fold"].runs] == runs
    assert (root.status == Status.SUCCESS) == folded and ctx.metrics.folded == folded


def test_a_fold_retried_after_a_grasp_failure_is_planned_again_on_a_fresh_image():
    from executive_fakes import FakePerception

    perception = FakePerception(lines=2)
    ctx = make_ctx(skills=fake_skills({"fold": ["grasp_failed", "ok", "ok"]}, ticks=1), perception=perception)
    assert run_fold_lines(ctx).status == Status.SUCCESS
    assert perception.fold_plans == 3  # line 1, its retry, line 2


def test_a_retried_fold_refused_in_planning_goes_to_the_fallbacks_not_the_same_retry_again():
    """After a grasp failure the line is planned again; when that plan is refused (unreachable) the retry does not
    repeat it identically (one wasted home-and-look before the twenty-third session): the one-arm fallback takes
    it."""
    from executive_fakes import FakePerception

    perception = FakePerception(lines=2)
    ctx = make_ctx(skills=fake_skills({"fold": ["grasp_failed", "unreachable", "ok", "ok"]}, ticks=1),
                   perception=perception)
    assert run_fold_lines(ctx).status == Status.SUCCESS
    assert [a.details.get("single_arm") for a in ctx.skills["fold"].runs] == [None, None, 0, None]
    assert perception.fold_plans == 3  # line 1, its one replan, line 2


@pytest.fixture(scope="module")
def mock_towel():
    from world.backends import make_world

    w = make_world("mock", garment="towel", seed=0)
    w.connect()
    yield w
    w.close()


class _NoTruthWorld:
    """Proof that the default policy needs no ground truth: only a camera is reachable."""

    def __init__(self, camera):
        self.camera, self.ground_truth = camera, None


def test_default_policy_is_image_only_flings_crumpled_and_stops_when_flat(mock_towel):
    from executive import components

    # the reachability masks cost ~4 s (the planner is built to key the cache); the slow episode test uses them
    policy = components.resolve("policy", "heuristic", world=None, use_reachability=False)
    ctx = make_ctx(world=_NoTruthWorld(mock_towel.camera), garment="towel")
    policy.bind(ctx)
    flat = policy.act(mock_towel.camera.capture(), ctx)  # connect() laid the towel flat
    assert flat.primitive == "sufficiently_smoothed"
    mock_towel.reset_scene(3)
    crumpled = policy.act(mock_towel.camera.capture(), ctx)
    assert crumpled.primitive == "fling" and len(crumpled.alternatives) >= 2
    poses = {(round(a.pose_1.x, 3), round(a.pose_1.y, 3)) for a in (crumpled, *crumpled.alternatives)}
    assert len(poses) >= 3  # next-best flings along other axes, not copies
    assert all(a.primitive == "fling" and a.pose_2 is not None for a in crumpled.alternatives)


@pytest.mark.parametrize("name,lines,area", [("towel", 3, 0.3), ("tshirt", 3, 0.4), ("tshirt_unseen", 3, 0.4),
                                             ("2s-tshirt", 1, 0.85)])
def test_shipped_instruction_folds_every_line_of_the_flat_garment(name, lines, area):
    from perception.folding import apply_fold, plan_fold
    from perception.instructions import load_instruction
    from perception.registration import choose_alternative, register
    from perception.segmentation import segmentation_from_mask

    inst = load_instruction(name)
    assert Path(inst.source).parent == ROOT / "trees/instructions"
    seg = segmentation_from_mask(inst.template_net())
    reg = register(seg, inst)
    _, alt = choose_alternative(inst, reg)
    assert reg.iou > 0.95 and len(alt.lines) == lines
    for line in alt.lines:
        plan = plan_fold(seg, line)
        assert plan.ok, plan.reason
        seg = segmentation_from_mask(apply_fold(seg.mask, line))
    assert seg.area_px < area * inst.flat_area_net_px  # the ideally folded silhouette


def _cli(*args, timeout=120):
    env = {**os.environ, "PYTHONPATH": str(ROOT / "tests")}
    return subprocess.run([sys.executable, "-m", "executive", *args], cwd=ROOT, capture_output=True, text=True,
                          env=env, timeout=timeout)


def test_yumi_backend_without_a_robot_is_one_clear_connection_error(tmp_path):
    src = (ROOT / "world/yumi_hw/yumi_example.yaml").read_text()
    cfg = tmp_path / "yumi.yaml"
    here = ROOT / "world/yumi_hw"
    src = src.replace("http://192.168.125.1", "http://127.0.0.1:9")  # nothing listens there
    src = src.replace("calibration: phoxi_calibration.yaml", f"calibration: {here / 'phoxi_calibration.yaml'}")
    src = src.replace("recorded_dir: ../../../", f"recorded_dir: {here}/../../../")
    cfg.write_text(src)
    r = _cli("run", "trees/instruction_fold.yaml", "--backend", "yumi", "--config", str(cfg), "--quiet")
    assert r.returncode == 1, r.stderr
    assert "cannot connect to world backend 'yumi'" in r.stderr and "127.0.0.1:9" in r.stderr
    assert "Traceback" not in r.stderr
    r = _cli("run", "trees/instruction_fold.yaml", "--backend", "yumi", "--quiet")
    assert r.returncode == 1 and "--backend yumi needs --config FILE" in r.stderr


@pytest.mark.slow
@pytest.mark.parametrize("garment", ["towel"])
def test_default_command_runs_a_simulated_episode_to_a_terminal_status(garment, tmp_path):
    """The product path: simulator, heuristic policy, real perception/skills/motion (minutes of wall time)."""
    out = tmp_path / "m.json"
    r = _cli("run", "trees/instruction_fold.yaml", "--garment", garment, "--param", "horizon=3", "--quiet",
             "--json", str(out), timeout=3000)
    assert r.returncode in (0, 1), r.stderr[-3000:]
    assert "Traceback" not in r.stderr
    [ep] = json.loads(out.read_text())["episodes"]
    assert ep["status"] in ("SUCCESS", "FAILURE") and ep["duration_s"] > 0 and ep["coverage"]
    assert ep["smoothing_actions"] >= 1 and all(0.0 <= c <= 1.0 for c in ep["coverage"])


def test_default_policy_flings_when_pick_and_place_has_no_candidate(mock_towel):
    """A place outside the image leaves models.heuristic without a pick-and-place candidate: fling, not FAILURE."""
    from executive import components

    policy = components.resolve("policy", "heuristic", world=None, use_reachability=False, fling_below=0.0,
                                place_px=500.0)  # every place lies outside the 256x192 view
    ctx = make_ctx(world=_NoTruthWorld(mock_towel.camera), garment="towel")
    policy.bind(ctx)
    mock_towel.reset_scene(3)
    assert policy.act(mock_towel.camera.capture(), ctx).primitive == "fling"


def test_fold_line_is_folded_again_while_part_of_it_is_left_and_lines_follow_a_move():
    from executive_fakes import FakePerception

    # line 1: the garment is too far (moved first), the first fold leaves 60 % of the part (> 25 %): a second pass;
    # line 2: folded at once
    perception = FakePerception(lines=2, fold_far=(True, False), left=(60, 10, 0))
    ctx = make_ctx(skills=fake_skills(ticks=1), perception=perception)
    root = run_fold_lines(ctx)
    assert root.status == Status.SUCCESS and ctx.metrics.folded
    assert len(ctx.skills["fold"].runs) == 3 and len(ctx.skills["move"].runs) == 1
    assert perception.shifts == [(0, (0.0, 10.0))]
    assert perception.move_indices == [0]  # the move is planned with the line's own settings


def test_an_unreachable_line_shifts_the_garment_and_folds_on_the_next_pass():
    from executive_fakes import FakePerception

    perception = FakePerception(lines=1, shift=(True,), left=(100, 0))  # after the shift the part is still there
    ctx = make_ctx(skills=fake_skills({"fold": ["collision"] + ["unreachable"] * 3}, ticks=1), perception=perception)
    root = run_fold_lines(ctx)
    # pass 1: bimanual + 3 one-arm candidates refused, then the shift; pass 2: the bimanual fold
    assert [a.details.get("single_arm") for a in ctx.skills["fold"].runs] == [None, 0, 1, 2, None]
    assert len(ctx.skills["move"].runs) == 1 and perception.shifts == [(0, (0.0, -12.0))]
    assert root.status == Status.SUCCESS and ctx.metrics.folded


def test_a_line_is_not_folded_when_the_garment_left_the_view():
    from executive_fakes import FakePerception

    skills = fake_skills(ticks=1)

    class GoneAfterAFold(FakePerception):  # the fold carried the garment out of the camera's view
        def segment(self, obs):
            m = super().segment(obs)
            if skills["fold"].runs:  # a corner of it is still seen (an empty mask already fails SegmentGarment)
                m = m.copy()
                m[:, :] = False
                m[60:63, 80:84] = True
            return m

    ctx = make_ctx(skills=skills, perception=GoneAfterAFold(lines=1))
    root = run_fold_lines(ctx)
    # without the check, 0 px "still on the fold side" of an empty mask read as a folded line (seen in simulation)
    assert len(skills["fold"].runs) >= 1
    assert root.status == Status.FAILURE and not ctx.metrics.folded


@pytest.mark.parametrize("turn,outcome,moves", [((), "ok", 0), ((True,), "ok", 1), ((True,), "unreachable", 1),
                                                ((True,), "grasp_failed", 1)])
def test_a_garment_too_deep_for_folding_is_turned_first_and_seen_again(turn, outcome, moves):
    """The turn comes before the registration; whatever the turn did, the instruction is registered on a fresh
    image (one more capture than without a turn), and a failed turn does not stop the fold."""
    from executive_fakes import FakePerception

    perception = FakePerception(lines=1, turn=turn)
    ctx = make_ctx(skills=fake_skills({"move": [outcome]}, ticks=1), perception=perception)
    captures, order = [], []
    capture = ctx.world.camera.capture
    ctx.world.camera.capture = lambda: captures.append(1) or capture()
    register = perception.register_instruction
    perception.register_instruction = lambda m, o, n: order.append(("register", len(captures))) or register(m, o, n)
    root = run_fold_lines(ctx)
    assert root.status == Status.SUCCESS and ctx.metrics.folded
    runs = ctx.skills["move"].runs
    assert len(runs) == moves
    if moves:
        assert runs[0].details["turn_rad"] == pytest.approx(-1.5708)
    assert order == [("register", 1 + moves)]  # HomeBeforeFold's capture, then the one after the turn
    assert all(a.folding for a in ctx.metrics.actions if a.primitive == "move")  # the turn is not smoothing
    # ... and the record names it, so `executive run` prints "move (turn)" and the bench's episodes keep the label
    assert [a.label for a in ctx.metrics.actions if a.primitive == "move"] == ["turn"] * moves


@pytest.mark.parametrize("enabled", [True, False])
@pytest.mark.parametrize("move, param, script, shift_px", [
    ("side_move", "side_move_before_fold", "side", (25.0, 0.0)),
    ("long_fold_move", "long_fold_move", "long", (0.0, 8.0))])
def test_a_move_before_a_fold_line_runs_when_asked_and_its_lines_follow(move, param, script, shift_px, enabled):
    """Line 0 needs no such move, line 1 does: one labelled move before line 1 (a side fold toward the middle, a long
    fold along x into reach), the lines from 1 on shifted by its image shift; with the tree param false neither."""
    from executive_fakes import FakePerception

    perception = FakePerception(lines=2, **{script: (False, True)})
    ctx = make_ctx(skills=fake_skills({"move": ["ok"]}, ticks=1), perception=perception)
    root = run_fold_lines(ctx, params={param: enabled})
    assert root.status == Status.SUCCESS and ctx.metrics.folded
    moves = [a for a in ctx.metrics.actions if a.primitive == "move"]
    assert [a.label for a in moves] == ([move] if enabled else [])
    assert perception.shifts == ([(1, shift_px)] if enabled else [])
    assert all(a.folding for a in moves)


@pytest.mark.parametrize("tree", ["fold_lines", "instruction_fold", "fling_to_fold"])
def test_the_turn_before_folding_can_be_switched_off_by_a_tree_param(tree):
    from executive.loader import load_tree

    params = load_tree(ROOT / f"trees/{tree}.yaml").params
    assert params["turn_before_fold"] is True
    assert params["side_move_before_fold"] is False  # measured: no gain in towel episodes (docs/evaluation.md)
    assert params["centre_before_fold"] is False  # measured: 1/30 vs 4/30 in towel episodes (docs/evaluation.md)
    assert params["long_fold_move"] is True  # only where the fold does not fit (the t-shirt's half; docs/skills.md)
    if tree != "fold_lines":
        return
    from executive_fakes import FakePerception

    perception = FakePerception(lines=1, turn=(True,))
    ctx = make_ctx(skills=fake_skills({"move": ["ok"]}, ticks=1), perception=perception)
    root = run_fold_lines(ctx, params={"turn_before_fold": False})
    assert root.status == Status.SUCCESS and ctx.metrics.folded
    assert ctx.skills["move"].runs == []  # a turn was there to plan, but the tree folded the garment as it lay


@pytest.mark.parametrize("centre", [True, False])
def test_centring_before_folding_is_asked_of_the_turn_by_a_tree_param(centre):
    from executive_fakes import FakePerception

    perception = FakePerception(lines=1, turn=(True,))
    ctx = make_ctx(skills=fake_skills({"move": ["ok"]}, ticks=1), perception=perception)
    root = run_fold_lines(ctx, params={"centre_before_fold": centre})
    assert root.status == Status.SUCCESS and perception.turn_centre_asked == [centre]
