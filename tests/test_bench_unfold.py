"""benchmarks/unfold.py: one-line errors for bad flags, the ground-truth fold-over really folds a corner, and (slow)
the policy's unfold lays a folded corner back nearer its place."""

import importlib
import sys

import numpy as np
import pytest


def _bench():
    return importlib.import_module("benchmarks.unfold")  # the repository root is on the path (pyproject: pythonpath)


@pytest.mark.parametrize("argv, words", [
    (["--corners", "corner_middle"], "--corners corner_middle: expected among corner_bottom_left"),
    (["--fold-m", "0.5"], "--fold-m 0.5: expected 0.02 to 0.3 m"),
    (["--garment", "tshirt"], "--garment tshirt: its model has no corner_* keypoints"),
    (["--garment", "sock"], "--garment 'sock': expected one of"),
    (["--poses", "0"], "--poses must be at least 1"),
    (["--policy-param", "unfold_kinds=[fold]"], "unfold_kinds must be a non-empty list of distinct kinds"),
])
def test_bad_flags_end_with_one_line(monkeypatch, argv, words):
    monkeypatch.setattr(sys, "argv", ["unfold.py", *argv])
    with pytest.raises(SystemExit) as e:
        _bench().main()
    msg = str(e.value)
    assert msg.startswith("error: ") and words in msg and "\n" not in msg


def _flat_towel():
    from skills import SkillContext
    from skills.planning import make_motion_backend
    from world.garments import FlatPose
    from world.sim import make_sim_world

    world = make_sim_world("towel", seed=0)
    world.lay_flat(FlatPose(0.44, 0.0, 0.0))
    motion = make_motion_backend()
    ctx = SkillContext(robot=world.robot, motion=motion, world=world, garment="towel", rng=np.random.default_rng(0))
    return world, ctx


def test_the_fold_over_carries_the_corner_toward_the_centre():
    world, ctx = _flat_towel()
    try:
        kp = world.scene.model.keypoints["corner_top_left"]
        X0 = world.ground_truth.node_positions()
        assert _bench().fold_corner_over(world, ctx, "corner_top_left", 0.10).ok
        X1 = world.ground_truth.node_positions()
        moved = X1[kp, :2] - X0[kp, :2]
        towards = (X0.mean(axis=0) - X0[kp])[:2]
        assert np.linalg.norm(moved) > 0.05 and moved @ towards > 0  # carried in, not dragged out
    finally:
        world.close()


@pytest.mark.slow
def test_the_policys_unfold_lays_the_corner_back_nearer_its_place():
    from skills.planning import make_motion_backend

    r = _bench().run_one("towel", (0.44, 0.0, 0.0), "corner_top_left", 0.10, make_motion_backend(), {}, False)
    assert not r.get("error"), r.get("error")
    assert r["keypoint_err_max_m"] < r["keypoint_before_m"] - 0.02 and r["coverage"] > r["coverage_before"]
