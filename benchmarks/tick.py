"""Tick overhead of trees/instruction_fold.yaml with the world mocked out (instant stubs).

Every tick of whole episodes is timed (smoothing with retries and next-best candidates, then the fold lines); the
stubs do no real work, so the figure is the behaviour tree's own cost: py_trees traversal, the ports' blackboard
access and type checks, the snapshot visitor the runner installs, our leaves' bookkeeping. Goal: median <= 1 ms.
Usage: python benchmarks/tick.py [--episodes N]. Last line: JSON.
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from dataclasses import dataclass, field

import numpy as np
import py_trees

from executive.build import build_tree
from executive.loader import load_tree
from executive.metrics import EpisodeMetrics
from executive.ports import OK, SMOOTHED, Action, EpisodeContext, SkillResult
from executive.recording import Recorder
from world.types import Observation, network_intrinsics

OBS = Observation(np.zeros((192, 256), np.uint8), np.ones((192, 256), np.float32), network_intrinsics(), np.eye(4), 0)
MASK = np.zeros((192, 256), bool)
MASK[50:120, 60:200] = True


class Clock:
    t = 0.0

    def now(self):
        return self.t

    def wait(self, d):
        self.t += d

    def joint_positions(self):  # always at home: GoHome finishes in the tick it starts
        from world.types import HOME_Q

        return HOME_Q


class World:
    def __init__(self):
        self.robot = Clock()
        self.camera = self
        self.ground_truth = None

    def capture(self):
        return OBS


class Policy:
    def __init__(self, n):
        self.n = n

    def act(self, obs, ctx):
        self.n -= 1
        p = "fling" if self.n >= 0 else SMOOTHED
        alts = tuple(Action(p, (0.4, 0.1, 0.0), (0.4, -0.1, 0.0), 0.5) for _ in range(3))
        return Action(p, (0.4, 0.2, 0.0), (0.4, -0.2, 0.0), 0.9, alternatives=alts)


@dataclass
class Reg:
    fold_lines: list
    fold_area_px: dict = field(default_factory=dict)


class Perception:
    def segment(self, obs):
        return MASK

    def coverage(self, mask, obs):
        return 0.8

    def too_far(self, mask, obs):
        return False

    def move_closer_action(self, mask, obs):
        return Action("move", (0.5, 0, 0), (0.3, 0, 0), 1.0)

    def register_instruction(self, mask, obs, name):
        return Reg(["a", "b", "c"])

    def fold_action(self, reg, i, mask, obs):
        reg.fold_area_px.setdefault(i, 100)
        return Action("fold", (0.4, 0.1, 0), (0.4, -0.1, 0), 1.0)

    def too_far_for_folding(self, mask, obs):
        return False

    def turn_for_folding_action(self, mask, obs):
        raise ValueError("no turn needed")

    def side_move_for_fold_action(self, reg, i, mask, obs):
        raise ValueError("no side move")

    def fold_part_area(self, reg, i, mask, obs):
        return 0


class Skill:
    """Four world steps per run (four RUNNING ticks); every third run fails (grasp, then unreachable)."""

    def __init__(self, failing: bool = True):
        self.k, self.failing = 0, failing

    def steps(self, action, ctx):
        self.k += 1
        for _ in range(4):
            ctx.world.robot.wait(0.5)
            yield "step"
        status = {0: OK, 1: "grasp_failed", 2: "unreachable"}[self.k % 3] if self.failing else OK
        return SkillResult(status, "", (False, False), {"motion": 2.0})


def episode(spec, actions: int, snapshot: bool) -> list[float]:
    py_trees.blackboard.Blackboard.clear()
    skills = {"fling": Skill(), "fold": Skill(False), "move": Skill(False), "home": Skill(False)}
    ctx = EpisodeContext(World(), Policy(actions), skills, Perception(),
                         Recorder(), np.random.default_rng(0), EpisodeMetrics())
    tree = py_trees.trees.BehaviourTree(build_tree(spec))
    if snapshot:
        tree.add_visitor(py_trees.visitors.SnapshotVisitor())
    tree.setup(context=ctx)
    times = []
    for _ in range(5000):
        t0 = time.perf_counter()
        tree.tick()
        times.append(time.perf_counter() - t0)
        if tree.root.status != py_trees.common.Status.RUNNING:
            break
    if tree.root.status != py_trees.common.Status.SUCCESS:
        from executive.runner import failure_reason

        raise SystemExit(f"benchmark episode failed: {failure_reason(tree.root)}")
    return times


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=20)
    a = ap.parse_args()
    spec = load_tree("trees/instruction_fold.yaml")
    nodes = sum(1 for _ in spec.root.iterate())
    episode(spec, 3, True)  # warm-up
    rows = {}
    for snapshot in (False, True):
        ts = []
        for i in range(a.episodes):
            ts += episode(spec, 1 + i % 6, snapshot)
        ms = np.array(ts) * 1e3
        rows[snapshot] = (len(ms), statistics.median(ms), float(np.percentile(ms, 90)), float(ms.max()))
    print(f"instruction_fold.yaml: {nodes} nodes, {a.episodes} episodes per row, world stubbed (machine shared)")
    print(f"{'visitor':<18} {'ticks':>6} {'median ms':>10} {'p90 ms':>8} {'max ms':>8}")
    for snapshot, (n, med, p90, mx) in rows.items():
        print(f"{'SnapshotVisitor' if snapshot else 'none':<18} {n:>6} {med:>10.3f} {p90:>8.3f} {mx:>8.3f}")
    n, med, p90, mx = rows[True]
    print(json.dumps({"tick_ms_median": round(med, 4), "tick_ms_p90": round(p90, 4), "tick_ms_max": round(mx, 3),
                      "tick_ms_median_no_visitor": round(rows[False][1], 4), "ticks": n, "nodes": nodes,
                      "goal_ms": 1.0}))


if __name__ == "__main__":
    main()
