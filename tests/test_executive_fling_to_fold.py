"""The fling-to-fold strategy (trees/fling_to_fold.yaml): the fold after a fling-to-fold registers the template
folded along the first line and folds the rest; smoothed without one, every line is folded. Also the registration
of a prefolded template (perception.registration.prefolded / register_prefolded) and the heuristic's fling-to-fold
grasps on the t-shirt template."""

from __future__ import annotations

import numpy as np
import pytest
from py_trees.common import Status

from executive_fakes import (FakePerception, FakePolicy, clear_blackboard, fake_skills, make_ctx,  # noqa: F401
                             run_tree_file)


def _run(script, outcomes=None, lines=3):
    perception = FakePerception(lines=lines)
    ctx = make_ctx(policy=FakePolicy(list(script)), skills=fake_skills(outcomes, ticks=1), perception=perception)
    root = run_tree_file("fling_to_fold", ctx, max_ticks=600)
    return root, ctx, perception


def test_after_a_fling_to_fold_the_remaining_lines_are_folded():
    root, ctx, perception = _run(["fling", "fling_to_fold"])
    assert root.status == Status.SUCCESS and ctx.metrics.folded
    assert [a.primitive for a in ctx.metrics.actions if a.primitive != "fold"] == ["fling", "fling_to_fold"]
    assert perception.prefolded_asked == [1]
    assert len(ctx.skills["fold"].runs) == 2  # 3 lines, the first folded by the fling-to-fold
    assert ctx.policy.offers[:2] == [("fling_to_fold",), ("fling_to_fold",)]


@pytest.mark.parametrize("script", [["fling"], []], ids=["after a fling", "smoothed at the first look"])
def test_smoothed_without_a_fling_to_fold_every_line_is_folded(script):
    root, ctx, perception = _run(script)
    assert root.status == Status.SUCCESS and ctx.metrics.folded
    assert perception.prefolded_asked == [0]
    assert len(ctx.skills["fold"].runs) == 3


def test_a_failed_fold_after_a_fling_to_fold_does_not_start_over_with_every_line():
    root, ctx, perception = _run(["fling_to_fold"], outcomes={"fold": ["unreachable"] * 50})
    assert root.status == Status.FAILURE and not ctx.metrics.folded
    assert perception.prefolded_asked == [1]  # never registered again as a flat shirt
    from executive.runner import failure_reason

    assert failure_reason(root).startswith("PlanShiftForFold")  # the fold's own end, not a branch guard's


# ---- the prefolded template ---------------------------------------------------------------------------------------
def test_a_prefolded_instruction_is_the_template_folded_with_the_remaining_lines():
    from perception.folding import apply_fold
    from perception.instructions import load_instruction
    from perception.registration import prefolded

    inst = load_instruction("tshirt")
    for i, alt in enumerate(inst.alternatives):
        p = prefolded(inst, i, 1)
        assert len(p.alternatives) == 1 and p.alternatives[0].lines == alt.lines[1:]
        assert p.alternatives[0].params_of_line(1) == alt.params_of_line(2)  # the half fold keeps its settings
        assert np.array_equal(p.template, apply_fold(np.asarray(inst.template, bool), alt.lines[0]))
        assert 0.6 < p.template.sum() / inst.template.sum() < 0.9  # a side and its sleeve lie on the body
        assert prefolded(inst, i, 1) is p  # cached: the registration's canvases stay warm
    assert not np.array_equal(prefolded(inst, 0, 1).template, prefolded(inst, 1, 1).template)
    for bad in ((2, 1), (0, 3), (0, -1)):
        with pytest.raises(ValueError, match="tshirt"):
            prefolded(inst, *bad)


@pytest.mark.parametrize("alternative", [0, 1])
def test_registration_tells_which_side_a_garment_shows_folded(alternative):
    """A mask of the shirt with one side folded over, moved and turned: the prefolded template of that side's
    alternative matches it (IoU > 0.9), the other's does not as well."""
    import cv2

    from perception.instructions import load_instruction
    from perception.registration import prefolded, register, register_prefolded
    from perception.segmentation import segmentation_from_mask

    inst = load_instruction("tshirt")
    net = prefolded(inst, alternative, 1).template_net().astype(np.uint8)
    M = cv2.getRotationMatrix2D((128.0, 96.0), 25.0, 1.0)
    M[:, 2] += (6.0, -4.0)
    mask = cv2.warpAffine(net, M, (256, 192), flags=cv2.INTER_NEAREST) > 0
    seg = segmentation_from_mask(mask)
    src, p, reg = register_prefolded(seg, inst, 1)
    assert src == alternative and p is prefolded(inst, alternative, 1) and reg.iou > 0.9
    assert register(seg, prefolded(inst, 1 - alternative, 1)).iou < reg.iou


def test_the_facade_goes_on_with_the_prefolded_alternatives_remaining_lines():
    from executive.adapters.perception import PerceptionFacade
    from perception.instructions import load_instruction
    from perception.registration import prefolded

    inst = load_instruction("tshirt")
    mask = prefolded(inst, 1, 1).template_net()
    obs = _flat_obs(mask)
    f = PerceptionFacade(None, garment="tshirt", flat_area_px=float(inst.template_net().sum()))
    reg = f.register_instruction(mask, obs, "tshirt", prefolded=1)
    assert reg.prefolded_from == 1 and reg.alternative == 0 and len(reg.fold_lines) == 2
    # the half fold (now line 1) keeps its own settings (held at 0.15 / 0.85 of the strip's far edge)
    assert f.fold_settings(reg, index=1).long_fold_edge_picks == (0.15, 0.85)
    assert f.fold_settings(reg, index=0).long_fold_edge_picks != (0.15, 0.85)
    assert f.register_instruction(mask, obs, "tshirt").prefolded_from is None


# ---- the heuristic's fling-to-fold grasps ---------------------------------------------------------------------------
def _flat_obs(mask):
    from world.types import PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

    return Observation((mask * 200).astype(np.uint8), np.full(mask.shape, 1.0, np.float32), network_intrinsics(),
                       PHOXI_T_WORLD_CAMERA, 0.0)


def test_fling_to_fold_points_are_a_sleeve_and_the_bottom_corner_on_its_side():
    """On the t-shirt's template: within 10 px (3 cm) of the garment model's cuff middle (0 of the way to the
    shoulder), shoulder (all the way) and hem corner as the camera sees the flat shirt, image-left side first; the
    halfway grasp on the outline lies between cuff and shoulder, on the template's edge."""
    import cv2

    from executive.adapters.heuristic import _template
    from models.heuristic_f2f import fling_to_fold_points

    t = _template("tshirt")
    # the flat shirt's keypoints (world.garments, as the world lays it) projected into the network view
    expected = {"sleeve_left": (32.6, 56.6), "bottom_left": (57.1, 168.4), "sleeve_right": (214.4, 54.7),
                "bottom_right": (181.7, 174.1), "shoulder_left": (59.6, 16.8), "shoulder_right": (184.5, 13.0)}
    for f, top in ((0.0, "sleeve"), (1.0, "shoulder")):
        left, right = fling_to_fold_points(t, f)
        for got, side in ((left, "left"), (right, "right")):
            for p, n in zip(got, (f"{top}_{side}", f"bottom_{side}")):
                assert np.hypot(*(p - expected[n])) < 10.0, (f, n, p)
    contours, _ = cv2.findContours(t.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outline = np.concatenate([c.reshape(-1, 2) for c in contours]).astype(float)
    for side, pair in zip(("left", "right"), fling_to_fold_points(t, 0.5, on_edge=True)):
        g = pair[0]
        assert np.min(np.hypot(*(outline - g).T)) == 0.0  # on the outline
        cuff, shoulder = (np.array(expected[f"{k}_{side}"]) for k in ("sleeve", "shoulder"))
        assert min(cuff[0], shoulder[0]) - 5 < g[0] < max(cuff[0], shoulder[0]) + 5 and g[1] < cuff[1]


def test_the_heuristic_flings_to_fold_a_spread_shirt_and_not_a_bunched_one():
    from executive.adapters.heuristic import _template
    from models.action import Primitive
    from models.heuristic import HeuristicParams
    from models.heuristic_template import TemplateSmoothingPolicy

    t = _template("tshirt")
    pol = TemplateSmoothingPolicy(HeuristicParams(flat_area_px=float(t.sum()), done_coverage=0.9), t,
                                  fling_template=True)
    assert pol.propose_fling_to_fold(_flat_obs(t)) is None  # Sufficiently Smoothed: folded as it lies
    spread = t.copy()
    spread[:45, 85:165] = False  # the collar and shoulders folded under: not done (the flat shirt reads 0.94)
    prop = pol.propose_fling_to_fold(_flat_obs(spread))
    assert prop is not None and prop.primitive == Primitive.FLING_TO_FOLD
    cands = list(prop)
    kinds = [c.source.split("_")[2] for c in cands]
    assert kinds == sorted(kinds, key=["sleevetop", "cuff"].index) and set(kinds) == {"sleevetop", "cuff"}
    assert {c.source.split("_")[-1] for c in cands} == {"image-left", "image-right"}
    for c in cands:  # the sleeve above (far from the robot), the corner below, on one side of the shirt
        assert c.pose1.v < 100 < c.pose2.v and (c.pose1.u < 128) == (c.pose2.u < 128)
    bunched = np.zeros_like(t)
    bunched[70:130, 90:170] = True  # a pile the template does not fit
    assert pol.propose_fling_to_fold(_flat_obs(bunched)) is None


@pytest.mark.slow
def test_a_fling_to_fold_episode_on_the_simulator():
    """The real path (PyBullet, PlaCo, TOPP-RA, the heuristic): t-shirt seed 9 is flung once, flung-to-fold, and
    its two remaining lines folded (twenty-third session: SUCCESS by the tree in 51.8 s of robot time)."""
    from executive.bench.episode import Trial, run_trial

    r = run_trial(Trial(cell="f2f", tree="trees/fling_to_fold.yaml", garment="tshirt", policy="heuristic",
                        backend="sim", seed=9, index=0))
    done = [(a["primitive"], a["status"]) for a in r["actions"]]
    assert ("fling_to_fold", "ok") in done, done
    after = done[done.index(("fling_to_fold", "ok")) + 1:]
    assert not any(p in ("fling", "pick_and_place", "drag") for p, _ in after)  # smoothing ended with it
    assert r["status"] == "SUCCESS" and r["folded"], r["failure"]
    assert r["fold_rule"]["iou"] > 0.4  # a folded stack, not a flat shirt (0.24)


def test_prefolding_every_line_of_an_instruction_fails_the_episode_with_one_message():
    """A one-line instruction (the 2-second template) after a fling-to-fold: nothing would remain to fold."""
    from executive.adapters.perception import PerceptionFacade
    from executive.runner import failure_reason
    from perception.instructions import load_instruction

    mask = load_instruction("tshirt").template_net()
    obs = _flat_obs(mask)
    with pytest.raises(ValueError, match="one must remain"):
        PerceptionFacade(None, garment="tshirt").register_instruction(mask, obs, "2s", prefolded=1)

    class OneLine(FakePerception):
        def register_instruction(self, mask, obs, instruction, prefolded=0):
            raise ValueError(f"instruction {instruction!r}, alternative 0: prefold 0..0 of its 1 lines (one must "
                             f"remain), not {prefolded}")

    ctx = make_ctx(policy=FakePolicy(["fling_to_fold"]), skills=fake_skills(ticks=1), perception=OneLine())
    root = run_tree_file("fling_to_fold", ctx, max_ticks=600)
    assert root.status == Status.FAILURE and "one must remain" in failure_reason(root)
