"""Loader behaviour: params, includes with remapping and namespaces, line numbers, error paths."""

from __future__ import annotations

import textwrap
import time

import py_trees
import pytest

from executive.build import build_tree
from executive.errors import TreeLoadError, TreeValidationError
from executive.loader import load_tree
from executive.nodes import NODE_TYPES
from executive.yaml_lines import load_yaml
from executive_fakes import clear_blackboard, make_ctx  # noqa: F401


def write(tmp_path, name, text):
    p = tmp_path / name
    p.write_text(textwrap.dedent(text))
    return p


def test_yaml_lines_are_kept_for_keys_and_items():
    data = load_yaml("a: 1\nb:\n  - x: 2\n  - y: 3\n", "f.yaml")
    assert data.line == 1 and data.line_of("b") == 2
    assert data["b"].line_of(1) == 4 and data["b"][1].line == 4


def test_params_defaults_overrides_and_interpolation(tmp_path):
    p = write(tmp_path, "t.yaml", """\
        params:
          horizon: {default: 10, doc: H}
          name: fling
        root:
          type: Sequence
          memory: true
          children:
            - {type: CountStep, horizon: $horizon, steps: "{steps}"}
            - {type: RunPrimitive, primitive: "${name}", result: "{result}"}
        """)
    spec = load_tree(p, {"horizon": 3})
    count, run = spec.root.children
    assert count.consts == {"horizon": 3} and run.consts == {"primitive": "fling"}
    assert spec.params == {"horizon": 3, "name": "fling"} and spec.param_docs["horizon"] == "H"
    with pytest.raises(TreeValidationError, match=r"param 'horizon' must be int, got 'x'|unknown param 'nope'"):
        load_tree(p, {"nope": 1})


def test_include_remaps_keys_and_isolates_the_rest(tmp_path):
    write(tmp_path, "sub.yaml", """\
        params: {horizon: 1}
        root:
          type: Sequence
          memory: true
          children:
            - {type: CaptureObservation, observation: "{obs}"}
            - {type: CountStep, horizon: $horizon, steps: "{steps}"}
        """)
    p = write(tmp_path, "main.yaml", """\
        root:
          type: Sequence
          memory: true
          children:
            - {type: Include, file: sub.yaml, name: Inner, remap: {obs: observation}, params: {horizon: 7}}
            - {type: SegmentGarment, observation: "{observation}", mask: "{mask}", coverage: "{coverage}"}
        """)
    spec = load_tree(p)
    inner = spec.root.children[0]
    assert inner.subtree == "Inner (sub.yaml)"
    capture, count = inner.children
    assert capture.wires == {"observation": "/observation"}  # remapped to the outer key
    assert count.wires == {"steps": "/Inner/steps"} and count.consts == {"horizon": 7}


def test_validation_collects_every_error_with_its_line(tmp_path):
    p = write(tmp_path, "t.yaml", """\
        root:
          type: Sequence
          children:
            - {type: Nope}
            - {type: CountStep, horizon: 2.5, steps: "{steps}"}
        """)
    with pytest.raises(TreeValidationError) as ei:
        load_tree(p)
    errs = ei.value.errors
    assert [(e.line, e.problem.split(" ")[0]) for e in errs] == [(2, "Sequence"), (4, "unknown"), (5, "port")]
    assert all(isinstance(e, TreeLoadError) and e.path == str(p) for e in errs)
    assert str(ei.value).startswith("3 problems:\n")


def test_blackboard_seeds_count_as_writers(tmp_path):
    p = write(tmp_path, "t.yaml", """\
        blackboard: {steps: 0}
        root: {type: Guard, key: "{steps}", op: "<", value: 3, child: {type: HorizonReached}}
        """)
    spec = load_tree(p)
    build_tree(spec)
    assert py_trees.blackboard.Blackboard.get("/steps") == 0


def test_float_ports_accept_ints_and_built_leaves_carry_constants(tmp_path):
    p = write(tmp_path, "t.yaml", """\
        root: {type: Timeout, duration_s: 3, child: {type: ResetGarment, seed: 4}}
        """)
    root = build_tree(load_tree(p))
    assert root.duration_s == 3.0 and root.children[0]._consts == {"seed": 4}
    ctx = make_ctx()
    root.setup(context=ctx)
    root.children[0].setup(context=ctx)
    for _ in range(1000):  # the reset runs in a worker thread: RUNNING until it is done
        for _ in root.tick():
            pass
        if root.status != py_trees.common.Status.RUNNING:
            break
        time.sleep(0.001)
    assert root.status == py_trees.common.Status.SUCCESS and ctx.world.resets == [4]


def test_every_leaf_documents_its_ports():
    for name, nt in NODE_TYPES.items():
        assert nt.doc, name
        for p, info in {**nt.inputs, **nt.outputs}.items():
            assert info.description, f"{name}.{p}"


def test_parallel_builds_with_its_policy_and_ticks_children_together(tmp_path):
    p = write(tmp_path, "t.yaml", """\
        root:
          type: Parallel
          policy: success_on_all
          children:
            - {type: CountStep, name: A, horizon: 1, steps: "{a}"}
            - {type: CountStep, name: B, horizon: 1, steps: "{b}"}
        """)
    root = build_tree(load_tree(p))
    assert isinstance(root.policy, py_trees.common.ParallelPolicy.SuccessOnAll)
    ctx = make_ctx()
    for n in root.iterate():
        n.setup(context=ctx)
    # Expect 1. S - [S, S]
    for _ in root.tick():
        pass
    assert [c.status for c in root.children] == [py_trees.common.Status.SUCCESS] * 2
    assert root.status == py_trees.common.Status.SUCCESS


def test_reset_falls_back_to_the_reset_skill_without_a_world_reset(tmp_path):
    from executive_fakes import FakeSkill, FakeWorld

    class HardwareLike(FakeWorld):
        def reset_scene(self, seed):
            raise NotImplementedError

    p = write(tmp_path, "t.yaml", "root: {type: ResetGarment, seed: 9}\n")
    root = build_tree(load_tree(p))
    skill = FakeSkill("reset", ticks=1, threaded=True)
    ctx = make_ctx(world=HardwareLike(), skills={"reset": skill})
    root.setup(context=ctx)
    for _ in range(2000):
        for _ in root.tick():
            pass
        if root.status != py_trees.common.Status.RUNNING:
            break
        time.sleep(0.001)
    assert root.status == py_trees.common.Status.SUCCESS
    assert skill.runs[0].details == {"seed": 9}
