"""Leaves for self-supervised data collection and metrics: reward, save a sample, record the outcome."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from py_trees.common import Status

from executive.leaves.decide import primitive_of
from executive.nodes import Leaf, leaf, port
from executive.ports import ActionLike, SkillResult
from world.types import Observation

REWARD_GAIN = 64.0  # reference run.py: tanh(64 * a_b * delta_a); here a_b is the coverage before


@leaf
class ComputeReward(Leaf):
    """Self-supervised reward of one action: tanh(gain * coverage_before * (coverage_after - coverage_before))."""

    INPUT_PORTS = {"coverage_before": port(float, "coverage before the action"),
                   "coverage_after": port(float, "coverage after the action"),
                   "gain": port(float, "tanh gain (reference: 64)", default=REWARD_GAIN)}
    OUTPUT_PORTS = {"reward": port(float, "reward in [-1, 1]")}

    def step(self) -> Status:
        before, after = float(self.inp("coverage_before")), float(self.inp("coverage_after"))
        r = math.tanh(float(self.inp("gain")) * before * (after - before))
        self.out("reward", r)
        self.recorder.log_scalar("metrics/reward", r)
        self.feedback_message = f"reward {r:+.3f} (coverage {before:.3f} -> {after:.3f})"
        return Status.SUCCESS


@leaf
class SaveSample(Leaf):
    """Save one self-supervised sample (before/after frames, action, result, reward) as an .npz + .json pair."""

    INPUT_PORTS = {"before": port(Observation, "frame before the action"),
                   "after": port(Observation, "frame after the action"),
                   "action": port(ActionLike, "the executed action"),
                   "result": port(SkillResult, "the skill's result"),
                   "reward": port(float, "the reward"),
                   "directory": port(str, "output directory ('' = do not write files)", default="")}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        m = self.ctx.metrics
        directory = self.inp("directory")
        if directory:
            out = Path(directory) / f"ep{m.episode:04d}_seed{m.seed}"
            out.mkdir(parents=True, exist_ok=True)
            stem = out / f"{m.samples_saved:03d}"
            b, a = self.inp("before"), self.inp("after")
            np.savez_compressed(stem.with_suffix(".npz"), gray_before=b.gray, depth_before=b.depth_m,
                                gray_after=a.gray, depth_after=a.depth_m)
            act, res = self.inp("action"), self.inp("result")
            meta = {"primitive": primitive_of(act), "score": float(act.score), "reward": float(self.inp("reward")),
                    "status": res.status, "reason": res.reason, "is_self_supervised": True,
                    "poses": [repr(getattr(act, k, None)) for k in ("pose_1", "pose_2")]}
            stem.with_suffix(".json").write_text(json.dumps(meta, indent=1))
        m.samples_saved += 1
        self.feedback_message = f"sample {m.samples_saved} saved" + (f" to {directory}" if directory else "")
        return Status.SUCCESS


@leaf
class RecordMetrics(Leaf):
    """Write a named event with the current coverage into the episode metrics and the recording."""

    INPUT_PORTS = {"event": port(str, "event name, e.g. 'folded'"),
                   "coverage": port(float, "current coverage", required=False)}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        event = self.inp("event")
        if event == "folded":
            self.ctx.metrics.folded = True
        cov = self.inp("coverage") if self.has_input("coverage") else None
        self.recorder.log_event(event, coverage=cov, steps=self.ctx.metrics.steps)
        self.feedback_message = f"{event}" + (f" at coverage {cov:.3f}" if cov is not None else "")
        return Status.SUCCESS
