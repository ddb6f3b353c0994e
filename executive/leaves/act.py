"""Leaves that act: run a primitive, reset the garment. Long work returns RUNNING across ticks.

A skill that offers ``steps(action, ctx)`` (a generator) is advanced one step per tick, deterministically; any other
skill's blocking ``run`` goes to a worker thread and the leaf polls it. ``terminate(INVALID)`` (preemption) sets
``ctx.cancel_event`` and closes the generator or waits for the worker; the skill must honour the event.
"""

from __future__ import annotations

import dataclasses
import logging
import threading
from concurrent.futures import Future

from py_trees.common import Status

from executive.nodes import Leaf, leaf, port
from executive.ports import CANCELLED, ERROR, PRIMITIVES, ActionLike, SkillResult, as_skill_result, iterate_steps
from executive.metrics import ActionRecord

log = logging.getLogger(__name__)
JOIN_TIMEOUT_S = 30.0  # wall seconds to wait for a cancelled worker (a trajectory in flight finishes first)


class WorldJob(Leaf):
    """Base: ``begin()`` returns a generator (stepped per tick) or a callable (run in a worker thread)."""

    def initialise(self) -> None:
        self._gen = self._future = None
        self._result = None
        self.ctx.cancel_event.clear()
        self._t0 = self.ctx.now()
        try:
            job = self.begin()
        except Exception as e:
            self._result = SkillResult(ERROR, f"{type(e).__name__}: {e}")
            return
        if hasattr(job, "__next__"):
            self._gen = job
        else:
            self._future = Future()
            fut = self._future

            def work():
                try:
                    fut.set_result(job())
                except BaseException as e:  # delivered to the tick thread
                    fut.set_exception(e)

            self._thread = threading.Thread(target=work, name=f"job:{self.name}", daemon=True)
            self._thread.start()
            self.ctx.pending.add(fut)
            fut.add_done_callback(self.ctx.pending.discard)

    def step(self) -> Status:
        if self._result is None and self._gen is not None:
            try:
                self.feedback_message = str(next(self._gen))
                return Status.RUNNING
            except StopIteration as stop:
                self._result = stop.value
        elif self._result is None and self._future is not None:
            if not self._future.done():
                self.feedback_message = f"running ({self.ctx.now() - self._t0:.1f} s robot time)"
                return Status.RUNNING
            exc = self._future.exception()
            self._result = SkillResult(ERROR, f"{type(exc).__name__}: {exc}") if exc else self._future.result()
        return self.finish(self._result)

    def terminate(self, new_status: Status) -> None:
        if new_status != Status.INVALID or self.status != Status.RUNNING:
            return  # finished or never started: nothing in flight to cancel
        self.ctx.cancel_event.set()
        if self._gen is not None:
            self._gen.close()
        if self._future is not None and not self._future.done():
            self._thread.join(JOIN_TIMEOUT_S)
            if self._thread.is_alive():
                log.error("%s: worker did not stop within %.0f s after cancel", self.name, JOIN_TIMEOUT_S)
        self.feedback_message = "preempted"

    def begin(self):
        raise NotImplementedError

    def finish(self, result) -> Status:
        raise NotImplementedError


@leaf
class RunPrimitive(WorldJob):
    """Run one primitive's skill on the action; RUNNING while the world executes; FAILURE explains the outcome."""

    PORT_CHOICES = {"primitive": PRIMITIVES + ("",)}
    INPUT_PORTS = {"action": port(ActionLike, "the action to execute", required=False),
                   "primitive": port(str, "skill to run; '' = the action's own primitive", default=""),
                   "label": port(str, "what this use of the primitive is called in logs, e.g. 'turn' for a move",
                                 default="")}
    OUTPUT_PORTS = {"result": port(SkillResult, "what the skill reported")}

    def connect(self) -> None:
        fixed = self._consts.get("primitive", "")
        if fixed:
            self.ctx.skill(fixed)  # fail in setup, before the first tick, when the skill is missing

    def begin(self):
        from executive.leaves.decide import primitive_of

        action = self.inp("action") if self.has_input("action") else None
        self.primitive = self.inp("primitive") or (primitive_of(action) if action is not None else "")
        if not self.primitive:
            raise ValueError("no primitive: neither the 'primitive' port nor an action gives one")
        skill = self.ctx.skill(self.primitive)
        gen = iterate_steps(skill, action, self.ctx)
        return gen if gen is not None else (lambda: skill.run(action, self.ctx))

    def finish(self, result) -> Status:
        res = as_skill_result(result)
        if self.ctx.cancelled() and res.ok:
            res = SkillResult(CANCELLED, "cancelled")
        res = dataclasses.replace(res, primitive=self.primitive)
        self.out("result", res)
        m = self.ctx.metrics
        label = self.inp("label")
        m.add_action(ActionRecord(self.primitive, res.status, res.reason, self._t0,
                                  res.robot_time_s or self.ctx.now() - self._t0, dict(res.phase_times_s), label=label))
        self.recorder.log_skill(self.primitive, res)
        name = f"{self.primitive} ({label})" if label else self.primitive
        if res.ok:
            self.feedback_message = f"{name} ok in {res.robot_time_s:.1f} s robot time"
            return Status.SUCCESS
        return self.fail(f"{name} {res.status}" + (f": {res.reason}" if res.reason else ""))


@leaf
class ResetGarment(WorldJob):
    """Bring the garment into a new random crumpled state (world.reset_scene with a seed from the episode rng)."""

    INPUT_PORTS = {"seed": port(int, "scene seed; -1 draws one from the episode's rng", default=-1)}
    OUTPUT_PORTS: dict = {}

    def begin(self):
        seed = int(self.inp("seed"))
        seed = int(self.ctx.rng.integers(0, 2**31 - 1)) if seed < 0 else seed
        self._seed = seed
        ctx = self.ctx

        def job():
            try:
                return ctx.world.reset_scene(seed)
            except NotImplementedError:  # hardware: the 'reset' primitive grasps and drops the garment
                from executive.ports import Action

                return ctx.skill("reset").run(Action("reset", None, None, 1.0, details={"seed": seed}), ctx)

        return job

    def finish(self, result) -> Status:
        if result is not None and not as_skill_result(result).ok:
            return self.fail(f"reset failed: {as_skill_result(result).reason}")
        self.feedback_message = f"scene reset (seed {self._seed})"
        return Status.SUCCESS


@leaf
class GoHome(WorldJob):
    """Recovery before looking: when a gripper still holds cloth or the arms stand away from home (a primitive
    failed mid-way, or ended elsewhere), run the ``home`` skill (open, lift clear, joint move home); SUCCESS at once
    when already home. Keeps the arms out of the camera view and every plan starting from a known state."""

    INPUT_PORTS = {"tolerance_rad": port(float, "joint distance from home that counts as home", default=0.02)}
    OUTPUT_PORTS: dict = {}

    def connect(self) -> None:
        self.ctx.skill("home")

    def begin(self):
        import numpy as np

        from world.types import ARMS, HOME_Q

        robot = self.ctx.robot
        holding = [a for a in ARMS if getattr(robot, "holding", lambda _a: False)(a)]
        dq = float(np.max(np.abs(np.asarray(robot.joint_positions(), float) - np.asarray(HOME_Q, float))))
        self._why = (f"holding ({', '.join(holding)})" if holding else "") or (
            f"{dq:.2f} rad from home" if dq > float(self.inp("tolerance_rad")) else "")
        if not self._why:
            return iter(())  # nothing to do: finishes in this tick
        from executive.ports import Action

        skill, action, ctx = self.ctx.skill("home"), Action("home", None, None, 1.0), self.ctx
        gen = iterate_steps(skill, action, ctx)
        return gen if gen is not None else (lambda: skill.run(action, ctx))

    def finish(self, result) -> Status:
        if result is None:
            self.feedback_message = "at home"
            return Status.SUCCESS
        res = dataclasses.replace(as_skill_result(result), primitive="home")
        self.ctx.metrics.add_action(ActionRecord("home", res.status, f"recovery: {self._why}; {res.reason}".strip(),
                                                 self._t0, res.robot_time_s or self.ctx.now() - self._t0,
                                                 dict(res.phase_times_s)))
        self.recorder.log_skill("home", res)
        if res.ok:
            self.feedback_message = f"back home ({self._why})"
            return Status.SUCCESS
        return self.fail(f"cannot go home ({self._why}): {res.status} {res.reason}")
