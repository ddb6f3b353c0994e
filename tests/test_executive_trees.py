"""Every shipped tree validates, shows, exports to XML that py_trees parses, and runs against the mock world."""

from __future__ import annotations

from pathlib import Path

import py_trees
import pytest
from py_trees.parsers.behaviour_tree_xml import parse_behaviour_tree_xml

from executive.display import unicode_tree
from executive.loader import load_tree
from executive.runner import RunConfig, run_episodes
from executive.xml_export import to_xml
from executive_fakes import FakePerception, FakePolicy, clear_blackboard, fake_skills  # noqa: F401

TREES = sorted(Path("trees").glob("*.yaml"))
STRATEGIES = ("smooth", "instruction_fold", "two_second_fold", "fling_to_fold", "collect")


def test_the_paper_strategies_and_collection_are_shipped():
    assert set(STRATEGIES) <= {t.stem for t in TREES}


@pytest.mark.parametrize("path", TREES, ids=lambda p: p.stem)
def test_shipped_tree_validates(path):
    spec = load_tree(path)
    assert sum(1 for _ in spec.root.iterate()) > 3


@pytest.mark.parametrize("name", ["instruction_fold", "two_second_fold", "fling_to_fold"])
def test_strategies_share_the_smoothing_subtree(name):
    spec = load_tree(f"trees/{name}.yaml")
    assert str(Path("trees/smooth.yaml")) in spec.files
    assert any(s.subtree == "Smooth (smooth.yaml)" for s in spec.root.iterate())


def test_show_makes_retries_fallbacks_and_the_horizon_visible():
    text = unicode_tree(load_tree("trees/instruction_fold.yaml"))
    for needle in ("GraspRetries [Retry]  (num_failures=2)", "NextBestCandidates [Retry]  (num_failures=20)",
                   "MoveToCentreFallback", "MoveCloser", "HorizonReached", "ActionTimeout [Timeout]",
                   "<subtree Smooth (smooth.yaml)>", "@smooth.yaml:"):
        assert needle in text, needle


@pytest.mark.parametrize("path", TREES, ids=lambda p: p.stem)
def test_xml_export_is_parsed_by_py_trees(path, tmp_path):
    spec = load_tree(path)
    f = tmp_path / "tree.xml"
    f.write_text(to_xml(spec))
    root = parse_behaviour_tree_xml(str(f))
    ours = sorted(s.type for s in spec.root.iterate())
    theirs = sorted(type(n).__name__ for n in root.iterate())
    assert theirs == ours  # same nodes, same types (our leaves are py_trees ports classes)


def test_simple_xml_round_trip_keeps_wiring_and_constants(tmp_path):
    spec = load_tree("trees/smooth.yaml", {"horizon": 4})
    f = tmp_path / "smooth.xml"
    f.write_text(to_xml(spec))
    text = f.read_text()
    assert '<CountStep name="CountStep" horizon="4" steps="{steps}" />' in text
    assert '<Retry name="SmoothingLoop" num_failures="4">' in text
    assert '<Action ID="RunPrimitive">' in text  # the TreeNodesModel Groot2 reads
    root = parse_behaviour_tree_xml(str(f))
    retry = next(n for n in root.iterate() if n.name.endswith("SmoothingLoop"))
    assert retry.num_failures == 4


@pytest.fixture(scope="module")
def mock_world():
    from world.backends import make_world

    world = make_world("mock", garment="tshirt", seed=0)
    world.connect()
    yield world
    world.close()


@pytest.mark.parametrize("path", TREES, ids=lambda p: p.stem)
def test_shipped_tree_runs_end_to_end_on_the_mock_backend(path, mock_world):
    spec = load_tree(path, {"actions": 3} if path.stem == "collect" else None)
    policy = FakePolicy(["fling", "pick_and_place", "fling_to_fold"])
    cfg = RunConfig(episodes=1, seed=3, garment="tshirt", max_ticks=2000)
    t0 = mock_world.robot.now()
    [m] = run_episodes(spec, mock_world, policy, FakePerception(lines=2), cfg, skills=fake_skills())
    assert m.status == "SUCCESS", m.failure
    assert m.duration_s > 0 and mock_world.robot.now() > t0
    if path.stem in ("instruction_fold", "fold_lines", "two_second_fold", "fling_to_fold"):
        assert m.folded
    if path.stem == "fling_to_fold":
        assert [a.primitive for a in m.actions][:3] == ["fling", "pick_and_place", "fling_to_fold"]
    if path.stem == "collect":
        assert m.samples_saved == 3


def test_custom_decorators_survive_the_xml_round_trip(tmp_path):
    from executive.decorators import Guard, Timeout

    src = tmp_path / "g.yaml"
    src.write_text('blackboard: {steps: 0}\n'
                   'root: {type: Guard, key: "{steps}", op: "<", value: 3,\n'
                   '       child: {type: Timeout, duration_s: 7, child: {type: HorizonReached}}}\n')
    f = tmp_path / "g.xml"
    f.write_text(to_xml(load_tree(src)))
    root = parse_behaviour_tree_xml(str(f))
    assert isinstance(root, Guard) and (root.abs_key, root.op_text, root.value) == ("/steps", "<", 3)
    assert isinstance(root.children[0], Timeout) and root.children[0].duration_s == 7.0


def test_reset_time_counts_from_a_rebuilt_scenes_clock():
    """The simulator rebuilds its scene on reset and its clock starts again: the reset's robot time is the new
    clock's, never negative, so the cycle time of a later episode in the same world is not cut short."""
    from executive_fakes import FakeWorld

    class RebuildingWorld(FakeWorld):
        def reset_scene(self, seed: int) -> None:
            self.resets.append(seed)
            self.robot.t = 0.0  # a new scene, a new clock
            self.robot.wait(2.5)  # drop and settle

    world = RebuildingWorld()
    world.robot.wait(40.0)  # an earlier episode ran in this world
    cfg = RunConfig(episodes=2, seed=0, garment="tshirt", max_ticks=500)
    eps = run_episodes(load_tree("trees/smooth.yaml", {"horizon": 1}), world, FakePolicy(["fling"] * 4),
                       FakePerception(), cfg, skills=fake_skills())
    assert world.resets == [0, 1]
    assert [e.reset_s for e in eps] == [2.5, 2.5]
    assert all(e.cycle_time_s >= e.duration_s > 0 for e in eps)
