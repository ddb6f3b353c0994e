"""Leaves that look: capture an observation, segment it, measure coverage, judge the garment's position."""

from __future__ import annotations

import numpy as np
from py_trees.common import Status

from executive.errors import ComponentUnavailableError
from executive.nodes import Leaf, leaf, port
from executive.ports import ActionLike
from world.types import Observation


@leaf
class CaptureObservation(Leaf):
    """Capture one RGB-D frame from the world's camera."""

    INPUT_PORTS: dict = {}
    OUTPUT_PORTS = {"observation": port(Observation, "the new frame (256x192 network view)")}

    def step(self) -> Status:
        obs = self.ctx.world.camera.capture()
        self.out("observation", obs)
        self.recorder.log_observation(obs)
        self.feedback_message = f"frame at {obs.stamp_s:.2f} s"
        return Status.SUCCESS


class _NeedsPerception(Leaf):
    def connect(self) -> None:
        if self.ctx.perception is None:
            raise ComponentUnavailableError("perception", "default", None, f"leaf {self.name} needs perception")


@leaf
class SegmentGarment(_NeedsPerception):
    """Segment the garment and measure its coverage (fraction of the flat garment's area)."""

    INPUT_PORTS = {"observation": port(Observation, "frame to segment")}
    OUTPUT_PORTS = {"mask": port(np.ndarray, "(H, W) bool garment mask"),
                    "coverage": port(float, "coverage in [0, 1]")}

    def step(self) -> Status:
        obs = self.inp("observation")
        mask = np.asarray(self.ctx.perception.segment(obs), dtype=bool)
        cov = float(self.ctx.perception.coverage(mask, obs))
        self.out("mask", mask)
        self.out("coverage", cov)
        self.ctx.metrics.add_coverage(cov)
        self.recorder.log_mask(mask)
        self.recorder.log_scalar("metrics/coverage", cov)
        if not mask.any():
            return self.fail("no garment in view (empty mask)")
        self.feedback_message = f"coverage {cov:.3f}"
        return Status.SUCCESS


@leaf
class GarmentTooFar(_NeedsPerception):
    """SUCCESS when the garment lies too far from the robot to reach (perception's move heuristic)."""

    INPUT_PORTS = {"observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask")}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        if self.ctx.perception.too_far(self.inp("mask"), self.inp("observation")):
            self.feedback_message = "garment too far: move it closer"
            return Status.SUCCESS
        return self.fail("garment within reach")


@leaf
class PlanMoveCloser(_NeedsPerception):
    """Plan a 'move' action that drags the garment towards the robot / the workspace centre."""

    INPUT_PORTS = {"observation": port(Observation, "current frame"), "mask": port(np.ndarray, "garment mask")}
    OUTPUT_PORTS = {"action": port(ActionLike, "the planned move action")}

    def step(self) -> Status:
        action = self.ctx.perception.move_closer_action(self.inp("mask"), self.inp("observation"))
        self.out("action", action)
        self.recorder.log_action(action, "move")
        self.feedback_message = f"move planned (score {getattr(action, 'score', 0.0):.2f})"
        return Status.SUCCESS
