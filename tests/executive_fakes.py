"""Test fakes for the executive: a scripted policy, perception and skills, a clock-only world.

``register()`` adds them to ``executive.components`` (policy/perception ``fake``, every skill name, backend
``fakeworld``); the CLI does that through ``--plugin executive_fakes_plugin`` (with tests/ on PYTHONPATH). Importing
this module registers nothing, so in-process tests never see fake skills in the global registry.
Scripts come from environment variables so a subprocess can be steered:
FAKE_POLICY (comma list of primitives, then 'sufficiently_smoothed' forever), FAKE_OUTCOMES (primitive=status|status,...).
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field

import numpy as np
import py_trees
import pytest

from executive import components
from executive.metrics import EpisodeMetrics
from executive.ports import OK, SMOOTHED, Action, EpisodeContext, SkillResult
from executive.recording import Recorder
from world.types import Observation, network_intrinsics


@pytest.fixture(autouse=True)
def clear_blackboard():
    py_trees.blackboard.Blackboard.clear()
    yield
    py_trees.blackboard.Blackboard.clear()


class FakeClock:
    def __init__(self):
        self.t = 0.0

    def now(self) -> float:
        return self.t

    def wait(self, d: float) -> None:
        self.t += d

    def joint_positions(self):
        from world.types import HOME_Q

        return np.asarray(HOME_Q, float)  # the robot stands at home (GoHome has nothing to do)


class FakeCamera:
    def __init__(self, clock):
        self.clock = clock

    def connect(self):
        pass

    def capture(self) -> Observation:
        gray = np.zeros((192, 256), np.uint8)
        gray[60:130, 80:180] = 200
        return Observation(gray, np.full((192, 256), 1.0, np.float32), network_intrinsics(), np.eye(4),
                           self.clock.now())


class FakeWorld:
    """Robot = a clock; camera = a fixed bright rectangle; reset_scene counts."""

    def __init__(self, **_):
        self.robot = FakeClock()
        self.camera = FakeCamera(self.robot)
        self.ground_truth = None
        self.resets = []

    def connect(self):
        pass

    def close(self):
        pass

    def reset_scene(self, seed: int) -> None:
        self.resets.append(seed)
        self.robot.wait(1.0)


class FakePolicy:
    """Answers the scripted primitives in order, then 'sufficiently_smoothed'. Each action has 3 alternatives."""

    def __init__(self, script=None, **_):
        if script is None:
            script = [s for s in os.environ.get("FAKE_POLICY", "fling,fling").split(",") if s]
        self.script, self.calls = list(script), 0

    OFFERABLE = ("fling_to_fold",)

    def act(self, observation, ctx, primitive=None, offer=()):
        self.offers = getattr(self, "offers", []) + [tuple(offer)]
        p = self.script[self.calls] if self.calls < len(self.script) else SMOOTHED
        p = primitive or p
        self.calls += 1
        self.forced = getattr(self, "forced", []) + ([primitive] if primitive else [])
        alts = tuple(Action(p, (0.4, 0.1 * i, 0.0), (0.4, -0.1 * i, 0.0), 0.5 - 0.1 * i) for i in range(1, 4))
        return Action(p, (0.4, 0.2, 0.0), (0.4, -0.2, 0.0), 0.9, pixel_poses=((100, 90, 0), (150, 90, 10)),
                      value_maps=np.random.default_rng(self.calls).random((2, 4, 192, 256)).astype(np.float32),
                      alternatives=alts if p != SMOOTHED else ())


@dataclass
class FakeRegistration:
    fold_lines: list
    fold_area_px: dict = field(default_factory=dict)


class FakePerception:
    def __init__(self, too_far=(), lines=2, fold_far=(), left=(), shift=(), turn=(), side=(), long=(), **_):
        self.too_far_script, self.lines, self.calls = list(too_far), lines, 0
        self.fold_far_script, self.left_script, self.shifts = list(fold_far), list(left), []
        self.shift_script = list(shift)
        self.turn_script = list(turn)
        self.side_script = list(side)  # per line: a side move before it (truthy) or none
        self.long_script = list(long)  # per line: a long-fold move before it (truthy) or none
        self.fold_plans = 0  # fold_action calls (one per plan of a line)

    def segment(self, obs):
        return obs.gray > 90

    def coverage(self, mask, obs):
        return float(mask.mean()) * 5

    def too_far(self, mask, obs):
        return bool(self.too_far_script.pop(0)) if self.too_far_script else False

    def move_closer_action(self, mask, obs):
        return Action("move", (0.5, 0.0, 0.0), (0.3, 0.0, 0.0), 1.0)

    def register_instruction(self, mask, obs, instruction, prefolded=0):
        self.prefolded_asked = getattr(self, "prefolded_asked", []) + [prefolded]
        return FakeRegistration([f"{instruction}-line{i}" for i in range(prefolded, self.lines)])

    def too_far_for_folding(self, mask, obs):
        return bool(self.fold_far_script.pop(0)) if self.fold_far_script else False

    def move_for_folding_action(self, mask, obs, registration=None, index=None):
        self.move_registrations = getattr(self, "move_registrations", []) + [registration]
        self.move_indices = getattr(self, "move_indices", []) + [index]
        return Action("move", (0.5, 0.0, 0.0), (0.3, 0.0, 0.0), 1.0, details={"shift_px": (0.0, 10.0)})

    def turn_for_folding_action(self, mask, obs, centre: bool = False, instruction: str = ""):
        self.turn_centre_asked = getattr(self, "turn_centre_asked", []) + [centre]
        self.turn_instructions = getattr(self, "turn_instructions", []) + [instruction]
        if not self.turn_script or not self.turn_script.pop(0):
            raise ValueError("no turn needed")
        return Action("move", (0.3, 0.0, 0.0), (0.5, 0.0, 0.0), 1.0,
                      details={"shift_xy": (0.0, 0.0), "turn_rad": -1.5708, "centre_xy": (0.4, 0.0)})

    def side_move_for_fold_action(self, reg, index, mask, obs):
        if not self.side_script or not self.side_script.pop(0):
            raise ValueError("no side move")
        return Action("move", (0.5, 0.1, 0.0), (0.3, -0.1, 0.0), 1.0, details={"shift_px": (25.0, 0.0)})

    def long_fold_move_action(self, reg, index, mask, obs):
        if not self.long_script or not self.long_script.pop(0):
            raise ValueError("no long-fold move")
        return Action("move", (0.5, 0.0, 0.0), (0.3, 0.0, 0.0), 1.0, details={"shift_px": (0.0, 8.0)})

    def shift_for_fold_action(self, fold_action, mask, obs, registration=None):
        if not self.shift_script or not self.shift_script.pop(0):
            raise ValueError("no shift helps")
        return Action("move", (0.5, 0.0, 0.0), (0.3, 0.0, 0.0), 1.0, details={"shift_px": (0.0, -12.0)})

    def shift_fold_lines(self, reg, index, shift_px):
        self.shifts.append((index, tuple(shift_px)))
        return FakeRegistration(list(reg.fold_lines), dict(reg.fold_area_px))

    def fold_part_area(self, reg, index, mask, obs):
        return int(self.left_script.pop(0)) if self.left_script else 0

    def fold_action(self, reg, index, mask, obs):
        self.fold_plans += 1
        reg.fold_area_px.setdefault(index, 100)
        one_arm = tuple(Action("fold", (0.4, 0.1 * k, 0.0), None, 0.5 - 0.1 * k,
                               details={"line": reg.fold_lines[index], "single_arm": k}) for k in range(3))
        return Action("fold", (0.4, 0.1, 0.0), (0.4, -0.1, 0.0), 1.0, alternatives=one_arm,
                      details={"line": reg.fold_lines[index]})


class FakeSkill:
    """Takes ``ticks`` world steps of ``step_s`` robot seconds; outcomes are returned in order, then ok."""

    def __init__(self, name, outcomes=(), ticks=2, step_s=1.0, threaded=False):
        self.name, self.outcomes, self.ticks, self.step_s = name, list(outcomes), ticks, step_s
        self.runs = []
        if threaded:
            self.steps = None  # run() goes to a worker thread

    def _outcome(self) -> str:
        return self.outcomes.pop(0) if self.outcomes else OK

    def steps(self, action, ctx):
        self.runs.append(action)
        for i in range(self.ticks):
            if ctx.cancelled():
                return SkillResult("cancelled", "cancelled")
            ctx.world.robot.wait(self.step_s)
            yield f"{self.name} phase {i + 1}/{self.ticks}"
        status = self._outcome()
        traj = np.array([[0.3, 0.2, 0.1], [0.4, 0.2, 0.3], [0.5, 0.2, 0.1]])
        return SkillResult(status, "" if status == OK else f"fake {status}", (False, False),
                           {"motion": self.ticks * self.step_s}, (traj,))

    def run(self, action, ctx):
        gen = FakeSkill.steps(self, action, ctx)
        try:
            while True:
                next(gen)
        except StopIteration as s:
            return s.value


def fake_skills(outcomes: dict | None = None, **kw) -> dict:
    outcomes = outcomes or {}
    names = components.TARGETS["skill"]
    return {n: FakeSkill(n, outcomes.get(n, ()), **kw) for n in names}


def make_ctx(world=None, policy=None, skills=None, perception=None, recorder=None, seed=0, garment="tshirt"):
    world = world or FakeWorld()
    return EpisodeContext(world=world, policy=policy or FakePolicy([]), skills=skills or fake_skills(),
                          perception=perception or FakePerception(), recorder=recorder or Recorder(),
                          rng=np.random.default_rng(seed), metrics=EpisodeMetrics(seed=seed, garment=garment),
                          seed=seed, garment=garment)


def run_tree_file(name: str, ctx, max_ticks: int = 400, params: dict | None = None):
    """Tick trees/<name>.yaml (with tree ``params``) on ``ctx`` until it stops; returns its root."""
    from pathlib import Path

    from py_trees.common import Status

    from executive.build import build_tree
    from executive.loader import load_tree

    root = build_tree(load_tree(Path(__file__).resolve().parent.parent / f"trees/{name}.yaml", params))
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(context=ctx)
    for _ in range(max_ticks):
        tree.tick()
        if root.status != Status.RUNNING:
            break
    return root


def _env_outcomes() -> dict:
    out = {}
    for item in filter(None, os.environ.get("FAKE_OUTCOMES", "").split(",")):
        name, _, statuses = item.partition("=")
        out[name] = statuses.split("|")
    return out


def register() -> None:
    components.register("policy", "fake", lambda world=None, **kw: FakePolicy(**kw))
    components.register("perception", "fake", lambda world=None, **kw: FakePerception(**kw))
    components.register("backend", "fakeworld", lambda world=None, **kw: FakeWorld(**kw))
    skills = fake_skills(_env_outcomes(), ticks=2, step_s=1.5)
    for name, skill in skills.items():
        components.register("skill", name, lambda world=None, _s=skill, **kw: _s)

