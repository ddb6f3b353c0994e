"""Leaves that decide: ask the policy, check Sufficiently Smoothed, next-best candidate, outcomes, the horizon."""

from __future__ import annotations

import dataclasses

import numpy as np
from py_trees.common import Status
from py_trees.ports import NoDataAvailable

from executive.errors import ComponentUnavailableError
from executive.nodes import Leaf, leaf, port
from executive.ports import OUTCOMES, SMOOTHED, ActionLike, SkillResult
from world.types import Observation


def primitive_of(action) -> str:
    p = action.primitive
    return str(getattr(p, "value", p))


@leaf
class AskPolicy(Leaf):
    """Ask the policy for the next action (or 'sufficiently_smoothed')."""

    PORT_CHOICES = {"primitive": ("", "fling", "pick_and_place", "drag", "fling_to_fold"),
                    "offer": ("", "none", "fling_to_fold")}
    INPUT_PORTS = {"observation": port(Observation, "current frame"),
                   "mask": port(np.ndarray, "garment mask (for the recording)", required=False),
                   "primitive": port(str, "force this primitive ('' = the policy decides)", default=""),
                   "offer": port(str, "primitives the strategy lets the policy choose beyond smoothing (comma "
                                      "separated: fling_to_fold; '' or none: nothing); a policy that chooses among "
                                      "every primitive itself (BiMaMa-Net) ignores it", default="")}
    OUTPUT_PORTS = {"action": port(ActionLike, "the chosen action with its next-best alternatives")}

    def connect(self) -> None:
        if self.ctx.policy is None:
            raise ComponentUnavailableError("policy", "?", None, f"leaf {self.name} needs a policy")

    def _offer(self) -> tuple[str, ...]:
        raw = str(self.inp("offer") or "")
        return tuple(o.strip() for o in raw.split(",") if o.strip() and o.strip() != "none")

    def step(self) -> Status:
        forced = self.inp("primitive")
        obs = self.inp("observation")
        offer = tuple(o for o in self._offer() if o in getattr(self.ctx.policy, "OFFERABLE", ()))
        if forced:
            action = self.ctx.policy.act(obs, self.ctx, primitive=forced)
        elif offer:
            action = self.ctx.policy.act(obs, self.ctx, offer=offer)
        else:
            action = self.ctx.policy.act(obs, self.ctx)
        self.out("action", action)
        self.recorder.log_action(action, "policy")
        self.feedback_message = f"{primitive_of(action)} (score {float(action.score):.3f})"
        return Status.SUCCESS


@leaf
class CheckSufficientlySmoothed(Leaf):
    """SUCCESS when the policy answered 'sufficiently_smoothed' (or coverage >= coverage_threshold, if set)."""

    INPUT_PORTS = {"action": port(ActionLike, "the policy's answer"),
                   "coverage": port(float, "current coverage", required=False),
                   "coverage_threshold": port(float, "also done at this coverage; > 1 disables", default=2.0)}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        action = self.inp("action")
        threshold = float(self.inp("coverage_threshold"))
        cov = self.inp("coverage") if self.has_input("coverage") else None
        if primitive_of(action) == SMOOTHED or (cov is not None and cov >= threshold):
            self.ctx.metrics.sufficiently_smoothed = True
            self.feedback_message = "sufficiently smoothed" + (f" (coverage {cov:.3f})" if cov is not None else "")
            return Status.SUCCESS
        return self.fail(f"not smoothed yet: policy chose {primitive_of(action)}")


@leaf
class ActionIs(Leaf):
    """SUCCESS when the action's primitive is one of ``primitives`` (comma separated; 'none' matches nothing)."""

    INPUT_PORTS = {"action": port(ActionLike, "action to test"),
                   "primitives": port(str, "comma-separated primitive names")}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        wanted = {p.strip() for p in self.inp("primitives").split(",")}
        p = primitive_of(self.inp("action"))
        return Status.SUCCESS if p in wanted else self.fail(f"action is {p}, not {'/'.join(sorted(wanted))}")


@leaf
class NextCandidate(Leaf):
    """Replace the action by its next-best alternative (after an IK/collision failure); FAILURE when none is left."""

    INPUT_PORTS = {"action": port(ActionLike, "the action that failed")}
    OUTPUT_PORTS = {"next_action": port(ActionLike, "the next-best candidate (wire to the same key)")}

    def step(self) -> Status:
        action = self.inp("action")
        alts = tuple(getattr(action, "alternatives", ()) or ())
        if not alts:
            return self.fail("no next-best candidate left")
        nxt = alts[0]
        rest = alts[1:]
        if dataclasses.is_dataclass(nxt) and "alternatives" in {f.name for f in dataclasses.fields(nxt)}:
            nxt = dataclasses.replace(nxt, alternatives=rest)
        self.out("next_action", nxt)
        self.recorder.log_action(nxt, "candidate")
        self.feedback_message = f"next-best {primitive_of(nxt)} ({len(rest)} more)"
        return Status.SUCCESS


@leaf
class IsOutcome(Leaf):
    """SUCCESS when the last skill result's status is one of ``outcomes`` (and, if given, its primitive one of
    ``primitives``; 'none' matches nothing). Comma-separated lists."""

    PORT_CHOICES = {"outcomes": OUTCOMES}
    INPUT_PORTS = {"result": port(SkillResult, "the last skill result"),
                   "outcomes": port(str, "comma-separated outcomes: " + ", ".join(OUTCOMES)),
                   "primitives": port(str, "comma-separated primitives the result must come from ('' = any)",
                                      default="")}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        wanted = {o.strip() for o in self.inp("outcomes").split(",")}
        if not self.has_input("result"):  # nothing has run yet (smoothed at the first look)
            return self.fail("no skill has run yet")
        res = self.inp("result")
        if res.status not in wanted:
            return self.fail(f"outcome {res.status}, not {'/'.join(sorted(wanted))}")
        prims = {p.strip() for p in self.inp("primitives").split(",") if p.strip()}
        if prims and res.primitive not in prims:
            return self.fail(f"last primitive was {res.primitive or '?'}, not {'/'.join(sorted(prims))}")
        return Status.SUCCESS


@leaf
class CountStep(Leaf):
    """Count one step against the horizon; FAILURE (without counting) once ``horizon`` steps were taken."""

    INPUT_PORTS = {"horizon": port(int, "maximum number of smoothing steps", default=10)}
    OUTPUT_PORTS = {"steps": port(int, "steps taken so far")}

    def step(self) -> Status:
        try:
            steps = self.get_last_output("steps")
        except NoDataAvailable:
            steps = 0
        horizon = int(self.inp("horizon"))
        if steps >= horizon:
            return self.fail(f"horizon reached: {steps}/{horizon} steps")
        self.out("steps", steps + 1)
        self.ctx.metrics.steps = steps + 1
        self.recorder.log_scalar("metrics/steps", steps + 1)
        self.feedback_message = f"step {steps + 1}/{horizon}"
        return Status.SUCCESS


@leaf
class HorizonReached(Leaf):
    """Always FAILURE: the clean end of an episode that used its whole horizon without being smoothed."""

    INPUT_PORTS = {"horizon": port(int, "the horizon", default=10)}
    OUTPUT_PORTS: dict = {}

    def step(self) -> Status:
        msg = f"horizon of {int(self.inp('horizon'))} actions reached without Sufficiently Smoothed"
        self.ctx.metrics.failure = msg
        return self.fail(msg)

