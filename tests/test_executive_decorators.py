"""Tick tables for the executive's own decorators and the RUNNING/preemption behaviour of long leaves.

Status letters: S SUCCESS, F FAILURE, R RUNNING, I INVALID.
"""

from __future__ import annotations

import threading
import time

import py_trees
import pytest
from py_trees.common import Status

from executive.decorators import Guard, Timeout
from executive.errors import ExecutiveError
from executive.leaves.act import RunPrimitive
from executive_fakes import FakeSkill, clear_blackboard, make_ctx  # noqa: F401  (autouse fixture)

S, F, R, I = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.INVALID


def tick(root):
    for _ in root.tick():
        pass


def test_timeout_counts_robot_time_not_wall_time():
    ctx = make_ctx()
    child = py_trees.behaviours.Running(name="Running")
    timeout = Timeout("Timeout", child, duration_s=2.0)
    timeout.setup(context=ctx)
    # Expect 1. R - [R]   (t = 0)
    tick(timeout)
    assert (timeout.status, child.status) == (R, R)
    # Expect 2. R - [R]   (t = 1.5 s robot time, however long the wall clock took)
    ctx.world.robot.wait(1.5)
    time.sleep(0.01)
    tick(timeout)
    assert (timeout.status, child.status) == (R, R)
    assert "0.50 s robot time left" in timeout.feedback_message
    # Expect 3. F - [I]   (t = 2.5 s: the child is stopped)
    ctx.world.robot.wait(1.0)
    tick(timeout)
    assert (timeout.status, child.status) == (F, I)
    assert "timed out after 2.50 s robot time" in timeout.feedback_message


def test_timeout_passes_the_childs_result_through_before_the_limit():
    ctx = make_ctx()
    child = py_trees.behaviours.StatusQueue(name="Q", queue=[R, S], eventually=None)
    timeout = Timeout("Timeout", child, duration_s=10.0)
    timeout.setup(context=ctx)
    # Expect 1. R - [R]
    tick(timeout)
    assert timeout.status == R
    # Expect 2. S - [S]
    ctx.world.robot.wait(5.0)
    tick(timeout)
    assert (timeout.status, child.status) == (S, S)


def test_timeout_without_context_fails_at_setup():
    with pytest.raises(ExecutiveError, match="needs context=EpisodeContext"):
        Timeout("T", py_trees.behaviours.Running(name="r"), 1.0).setup()


def test_guard_stops_the_child_once_the_condition_turns_false():
    py_trees.blackboard.Blackboard.set("/coverage", 0.2)
    child = py_trees.behaviours.Running(name="Running")
    guard = Guard("Guard", child, key="{coverage}", op="<", value=0.9)
    # Expect 1. R - [R]   (coverage 0.2 < 0.9)
    tick(guard)
    assert (guard.status, child.status) == (R, R)
    # Expect 2. F - [I]   (coverage 0.95: condition false, child preempted)
    py_trees.blackboard.Blackboard.set("/coverage", 0.95)
    tick(guard)
    assert (guard.status, child.status) == (F, I)
    assert "guard coverage < 0.9 is false" in guard.feedback_message
    # Expect 3. F - [I]   (never ticks the child while false)
    tick(guard)
    assert (guard.status, child.status) == (F, I)


def test_guard_on_a_missing_key_is_false():
    guard = Guard("Guard", py_trees.behaviours.Success(name="s"), key="{nothing}", op="==", value=True)
    tick(guard)
    assert guard.status == F


def _run_leaf(skill, primitive="fling"):
    ctx = make_ctx(skills={"fling": skill})
    leaf = RunPrimitive(name="Run")
    leaf.set_constant("primitive", primitive)
    leaf.setup_ports(port_remappings={"result": "/result"})
    leaf.setup(context=ctx)
    return leaf, ctx


def test_run_primitive_is_running_while_the_world_steps_then_succeeds():
    skill = FakeSkill("fling", ticks=3, step_s=2.0)
    leaf, ctx = _run_leaf(skill)
    # Expect 1-3. R  (one world step of 2 s per tick)
    for i in range(3):
        tick(leaf)
        assert leaf.status == R, i
        assert ctx.now() == pytest.approx(2.0 * (i + 1))
    # Expect 4. S and the result on the blackboard
    tick(leaf)
    assert leaf.status == S
    assert py_trees.blackboard.Blackboard.get("/result").status == "ok"
    assert [a.primitive for a in ctx.metrics.actions] == ["fling"]


def test_run_primitive_failure_explains_the_outcome():
    leaf, ctx = _run_leaf(FakeSkill("fling", outcomes=["grasp_failed"], ticks=1))
    tick(leaf)
    tick(leaf)
    assert leaf.status == F
    assert leaf.feedback_message == "fling grasp_failed: fake grasp_failed"


def test_run_primitive_preempted_closes_the_generator_and_sets_cancel():
    skill = FakeSkill("fling", ticks=10)
    leaf, ctx = _run_leaf(skill)
    tick(leaf)
    assert leaf.status == R
    leaf.stop(I)
    assert ctx.cancelled() and leaf.feedback_message == "preempted"
    assert ctx.now() == pytest.approx(1.0)  # no further world steps


class BlockingSkill:
    """A skill without steps(): blocks in run() until cancelled (checks the event like a real skill would)."""

    def __init__(self):
        self.started = threading.Event()
        self.stopped = threading.Event()

    def run(self, action, ctx):
        self.started.set()
        while not ctx.cancelled():
            time.sleep(0.001)
        self.stopped.set()
        from executive.ports import SkillResult

        return SkillResult("cancelled", "cancelled")


def test_run_primitive_in_a_worker_thread_runs_across_ticks_and_stops_when_preempted():
    skill = BlockingSkill()
    leaf, ctx = _run_leaf(skill)
    tick(leaf)
    assert skill.started.wait(2.0)
    for _ in range(3):
        tick(leaf)
        assert leaf.status == R
    leaf.stop(I)
    assert skill.stopped.is_set()  # terminate() joined the worker


def test_run_primitive_worker_result_arrives():
    skill = FakeSkill("fling", ticks=2, threaded=True)
    leaf, ctx = _run_leaf(skill)
    tick(leaf)
    deadline = time.monotonic() + 5.0
    while leaf.status == R and time.monotonic() < deadline:
        time.sleep(0.001)
        tick(leaf)
    assert leaf.status == S and ctx.now() == pytest.approx(2.0)
