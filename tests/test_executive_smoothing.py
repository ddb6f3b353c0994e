"""The smoothing loop of trees/smooth.yaml, tick by tick, with stub policy/perception/skills.

Status letters: S SUCCESS, F FAILURE, R RUNNING, I INVALID. Skills take one world step (one tick) unless said.
"""

from __future__ import annotations

import py_trees
import pytest
from py_trees.common import Status

from executive.build import build_tree
from executive.loader import load_tree
from executive_fakes import FakePerception, FakePolicy, clear_blackboard, fake_skills, make_ctx  # noqa: F401

S, F, R, I = Status.SUCCESS, Status.FAILURE, Status.RUNNING, Status.INVALID


def setup_tree(params=None, script=(), outcomes=None, too_far=(), ticks=1, step_s=1.0):
    spec = load_tree("trees/smooth.yaml", params or {})
    skills = fake_skills(outcomes, ticks=ticks, step_s=step_s)
    ctx = make_ctx(policy=FakePolicy(list(script)), skills=skills, perception=FakePerception(too_far=too_far))
    root = build_tree(spec)
    tree = py_trees.trees.BehaviourTree(root)
    tree.setup(context=ctx)
    nodes = {n.name: n for n in root.iterate()}
    return tree, ctx, nodes, skills


def statuses(nodes, *names):
    return tuple(nodes[n].status for n in names)


def run_to_end(tree, limit=500):
    for _ in range(limit):
        tree.tick()
        if tree.root.status != R:
            return tree.root.status
    raise AssertionError("tree did not finish")


def test_tick_table_one_fling_then_smoothed():
    tree, ctx, nodes, skills = setup_tree(script=["fling"])
    cols = ("Smooth", "SmoothingLoop", "AskPolicy", "IsSufficientlySmoothed", "CountStep", "Execute", "IsExitPrimitive")
    # Expect 1. R - [R - [S, S, S(fling), F, S, R(Execute)]]
    tree.tick()
    assert statuses(nodes, *cols) == (R, R, S, F, S, R, I)
    # Expect 2. R - [R - [..., Execute S, IsExitPrimitive F]]  (the step fails: look again)
    tree.tick()
    assert statuses(nodes, *cols) == (R, R, S, I, S, S, F)
    assert ctx.metrics.steps == 1
    # Expect 3. S - [S - [S, S, S(smoothed), S]]
    tree.tick()
    assert statuses(nodes, "Smooth", "SmoothingLoop", "AskPolicy", "IsSufficientlySmoothed") == (S, S, S, S)
    assert ctx.metrics.sufficiently_smoothed and ctx.metrics.smoothing_actions == 1
    assert nodes["LastLook"].status == I and nodes["HorizonReached"].status == I


def test_horizon_reached_is_a_clean_failure_after_one_last_look():
    tree, ctx, nodes, skills = setup_tree({"horizon": 3}, script=["fling"] * 10)
    assert run_to_end(tree) == F
    assert ctx.metrics.smoothing_actions == 3 and ctx.metrics.steps == 3
    assert ctx.policy.calls == 4  # 3 steps + the last look
    assert statuses(nodes, "SmoothingLoop", "LastLook", "HorizonReached") == (F, F, F)
    assert nodes["HorizonReached"].feedback_message == "horizon of 3 actions reached without Sufficiently Smoothed"
    assert ctx.metrics.failure == nodes["HorizonReached"].feedback_message


def test_last_look_can_still_say_smoothed():
    tree, ctx, nodes, _ = setup_tree({"horizon": 2}, script=["fling", "drag"])
    assert run_to_end(tree) == S
    assert nodes["IsSmoothedAtLast"].status == S
    assert [a.primitive for a in ctx.metrics.actions] == ["fling", "drag"]


def test_grasp_failures_are_retried_a_bounded_number_of_times():
    tree, ctx, nodes, skills = setup_tree({"horizon": 1, "grasp_retries": 2}, script=["fling"] * 5,
                                          outcomes={"fling": ["grasp_failed"] * 10})
    assert run_to_end(tree) == F
    assert [a.status for a in ctx.metrics.actions] == ["grasp_failed"] * 3  # the try + 2 retries
    assert nodes["OnGraspFailure"].status == F and nodes["MoveToCentreFallback"].status == F


def test_grasp_retry_that_works_ends_the_step():
    tree, ctx, nodes, skills = setup_tree({"horizon": 1}, script=["fling"], outcomes={"fling": ["grasp_failed"]})
    run_to_end(tree)
    assert [a.status for a in ctx.metrics.actions] == ["grasp_failed", "ok"]
    assert nodes["RetryGrasp"].status == S


def test_unreachable_tries_the_next_best_candidates_in_order():
    tree, ctx, nodes, skills = setup_tree({"horizon": 1}, script=["fling"],
                                          outcomes={"fling": ["unreachable", "collision", "ok"]})
    run_to_end(tree)
    scores = [a.score for a in skills["fling"].runs]
    assert scores == pytest.approx([0.9, 0.4, 0.3])  # the choice, then alternatives 1 and 2
    assert nodes["ExecuteNextBest"].status == S and nodes["MoveToCentreFallback"].status == I


def test_move_to_centre_when_every_candidate_is_unreachable():
    tree, ctx, nodes, skills = setup_tree({"horizon": 1, "candidates": 5}, script=["fling"],
                                          outcomes={"fling": ["unreachable"] * 10})
    run_to_end(tree)
    assert len(skills["fling"].runs) == 4  # the choice + its 3 alternatives
    assert nodes["NextCandidate"].feedback_message == "no next-best candidate left"
    assert [a.primitive for a in ctx.metrics.actions][-1] == "move"
    assert nodes["RunMoveToCentre"].status == S


def test_garment_too_far_is_moved_closer_instead_of_acting():
    tree, ctx, nodes, skills = setup_tree({"horizon": 3}, script=["fling"], too_far=[True])
    assert run_to_end(tree) == S
    assert [a.primitive for a in ctx.metrics.actions] == ["move"]
    assert skills["fling"].runs == []


def test_exit_after_fling_to_fold_ends_smoothing():
    tree, ctx, nodes, skills = setup_tree({"exit_after": "fling_to_fold"}, script=["fling", "fling_to_fold", "fling"])
    assert run_to_end(tree) == S
    assert [a.primitive for a in ctx.metrics.actions] == ["fling", "fling_to_fold"]
    assert not ctx.metrics.sufficiently_smoothed


def test_action_timeout_on_the_world_clock_preempts_the_skill():
    tree, ctx, nodes, skills = setup_tree({"horizon": 1, "action_timeout_s": 50.0}, script=["fling"] * 5,
                                          ticks=10, step_s=20.0)
    cancels = []
    ctx.cancel_event.set = lambda _set=ctx.cancel_event.set: (cancels.append(ctx.now()), _set())[1]
    assert run_to_end(tree) == F
    assert "timed out after 60.00 s robot time" in nodes["ActionTimeout"].feedback_message
    assert nodes["Execute"].feedback_message == "preempted" and cancels == [pytest.approx(60.0)]
    assert ctx.now() == pytest.approx(60.0)


def test_exit_after_checks_the_primitive_that_ran_not_the_one_proposed():
    tree, ctx, nodes, skills = setup_tree({"exit_after": "fling_to_fold"}, script=["fling_to_fold"] * 3,
                                          too_far=[True])
    assert run_to_end(tree) == S
    assert [a.primitive for a in ctx.metrics.actions] == ["move", "fling_to_fold"]


def test_unreachable_fling_to_fold_is_replaced_by_a_fling():
    tree, ctx, nodes, skills = setup_tree({"horizon": 1, "candidates": 2}, script=["fling_to_fold"] * 3,
                                          outcomes={"fling_to_fold": ["unreachable"] * 10})
    run_to_end(tree)
    assert ctx.policy.forced == ["fling"]
    assert [a.primitive for a in ctx.metrics.actions] == ["fling_to_fold"] * 3 + ["fling"]
    assert nodes["ExecuteFling"].status == S and nodes["MoveToCentreFallback"].status == I


def test_the_policy_is_offered_fling_to_fold_only_when_the_tree_says_so():
    tree, ctx, nodes, skills = setup_tree({"offer": "fling_to_fold"}, script=["fling"])
    assert run_to_end(tree) == S
    assert ctx.policy.offers == [("fling_to_fold",), ("fling_to_fold",)]
    tree, ctx, nodes, skills = setup_tree(script=["fling"])
    assert run_to_end(tree) == S
    assert ctx.policy.offers == [(), ()]


def test_an_offer_the_policy_cannot_take_is_not_passed_on():
    tree, ctx, nodes, skills = setup_tree({"offer": "fling_to_fold"}, script=["fling"])
    ctx.policy.OFFERABLE = ()
    assert run_to_end(tree) == S
    assert ctx.policy.offers == [(), ()]


def test_an_unknown_offer_is_one_message_naming_the_valid_ones():
    from executive.errors import ExecutiveError

    with pytest.raises(ExecutiveError) as e:
        load_tree("trees/smooth.yaml", {"offer": "origami"})
    assert "'origami' not allowed" in str(e.value) and "fling_to_fold" in str(e.value)
