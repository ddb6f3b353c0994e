"""The fold-success rule on hand-made final states (tests/cases/final_states/*.yaml, expected verdict in each)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from executive.bench.fold_success import (FoldRule, FoldRuleError, fold_layout, fold_target, judge_fold,
                                          partial_fold_errors,
                                          reflect_xy, rigid_fit, silhouette)
from world.types import MATTRESS_TOP_Z_M, PHOXI_T_WORLD_CAMERA, network_intrinsics

CASES = sorted((Path(__file__).parent / "cases" / "final_states").glob("*.yaml"))
K, T = network_intrinsics(), PHOXI_T_WORLD_CAMERA


def build_state(case: dict) -> tuple[np.ndarray, np.ndarray]:
    """(nodes (N, 3), final mask (H, W)) of a hand-made final state."""
    tg = fold_target(case["garment"], case["instruction"])
    lay = case.get("layout", {})
    rng = np.random.default_rng(0)
    xy = fold_layout(tg.flat_xy, [tg.lines_px[0][i] for i in lay.get("fold", [])], K, T)
    if "unfold_near" in lay:
        u = lay["unfold_near"]
        near = np.linalg.norm(tg.flat_xy - tg.flat_xy[tg.keypoints[u["keypoint"]]], axis=1) < u["radius_m"]
        xy[near] = tg.flat_xy[near]
    if lay.get("warp_m"):
        c = xy.mean(axis=0)
        f = rng.uniform(8, 14, (2, 2))
        xy = xy + lay["warp_m"] * np.c_[np.sin(f[0, 0] * (xy[:, 1] - c[1]) + f[0, 1] * (xy[:, 0] - c[0])),
                                          np.cos(f[1, 0] * (xy[:, 0] - c[0]) + f[1, 1] * (xy[:, 1] - c[1]))]
    c = xy.mean(axis=0)
    if lay.get("mirror"):
        xy = reflect_xy(xy, c, c + np.array([1.0, 0.0]))
    a = np.deg2rad(lay.get("yaw_deg", 0.0))
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    xy = (xy - c) @ R.T + c + np.asarray(lay.get("shift_m", [0.0, 0.0]))
    xy = xy + rng.normal(0, lay.get("noise_m", 0.0), xy.shape)
    z = MATTRESS_TOP_Z_M + 0.003 + lay.get("lift_m", 0.0)
    nodes = np.c_[xy, np.full(len(xy), z)]
    mask = silhouette(xy, tg.triangles, K, T)
    if lay.get("mask") == "empty":
        mask = np.zeros_like(mask)
    return nodes, mask


@pytest.mark.parametrize("path", CASES, ids=[p.stem for p in CASES])
def test_fold_rule_on_hand_made_states(path):
    case = yaml.safe_load(path.read_text())
    nodes, mask = build_state(case)
    v = judge_fold(fold_target(case["garment"], case["instruction"]), nodes, mask)
    assert v.success == (case["expect"] == "success"), (path.stem, v.reasons, v.iou, v.keypoint_err_max_m)
    if case["expect"] == "failure":
        assert any(case["reason"] in r for r in v.reasons), v.reasons


def test_cases_cover_both_verdicts():
    expects = [yaml.safe_load(p.read_text())["expect"] for p in CASES]
    assert expects.count("success") >= 5 and expects.count("failure") >= 7


def test_rigid_fit_recovers_rotation_and_mirror():
    rng = np.random.default_rng(1)
    src = rng.normal(size=(30, 2))
    a = 0.7
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    for M in (R, R @ np.diag([1.0, -1.0])):
        dst = src @ M.T + [0.3, -0.2]
        Rf, t = rigid_fit(src, dst, mirror=np.linalg.det(M) < 0)
        assert np.allclose(Rf, M, atol=1e-9) and np.allclose(t, [0.3, -0.2], atol=1e-9)


def test_a_fold_is_idempotent_and_keeps_distances_to_the_line():
    tg = fold_target("towel", "experiments/instruction_towel_sim.yaml")
    ln = tg.lines_px[0][0]
    once = fold_layout(tg.flat_xy, [ln], K, T)
    assert not np.allclose(once, tg.flat_xy)
    assert np.allclose(fold_layout(once, [ln], K, T), once)
    moved = np.any(np.abs(once - tg.flat_xy) > 1e-9, axis=1)
    assert 0.4 < moved.mean() < 0.6  # half of the towel folds over


def test_thresholds_are_the_rules():
    case = yaml.safe_load((CASES[0].parent / "tshirt_sloppy_rotated.yaml").read_text())
    nodes, mask = build_state(case)
    tg = fold_target(case["garment"], case["instruction"])
    assert judge_fold(tg, nodes, mask).success
    strict = judge_fold(tg, nodes, mask, rule=FoldRule(max_keypoint_err_m=0.005))
    assert not strict.success and "keypoint" in strict.reasons[0]


def test_unknown_instruction_is_a_clear_error():
    with pytest.raises(FoldRuleError, match="no-such-instruction"):
        fold_target("tshirt", "no-such-instruction")
    with pytest.raises(FoldRuleError, match="expected"):
        judge_fold(fold_target("towel", "experiments/instruction_towel_sim.yaml"), np.zeros((3, 3)),
                   np.zeros((192, 256), bool))


def _lifted(xy, angle=0.4, shift=(0.05, -0.03)):
    R = np.array([[np.cos(angle), -np.sin(angle)], [np.sin(angle), np.cos(angle)]])
    return np.c_[xy @ R.T + shift, np.full(len(xy), MATTRESS_TOP_Z_M)]


def test_partial_fold_errors_name_the_line_that_went_wrong():
    tg = fold_target("tshirt", "tshirt")
    lines = tg.lines_px[0]
    one = _lifted(fold_layout(tg.flat_xy, lines[:1], K, T))  # the first side fold done ideally, moved and turned
    err = partial_fold_errors(tg, 0, 1, one)
    assert max(err.values()) < 1e-6 and set(err) == set(tg.keypoints)
    # the first line folds the garment's left side: against no line its left sleeve is the worst keypoint, against
    # two lines (the right side not folded yet) the right sleeve (0.30 m: 2 x its distance from the line)
    none, two = partial_fold_errors(tg, 0, 0, one), partial_fold_errors(tg, 0, 2, one)
    assert max(none, key=none.get) == "sleeve_left" and max(two, key=two.get) == "sleeve_right"
    assert min(none["sleeve_left"], two["sleeve_right"]) > 0.25
    assert max(partial_fold_errors(tg, 0, 0, _lifted(tg.flat_xy)).values()) < 1e-6
    # a face-down garment: the mirror image of the ideal layout fits too
    mirrored = one.copy()
    mirrored[:, 1] *= -1
    assert max(partial_fold_errors(tg, 0, 1, mirrored).values()) < 1e-6


def test_partial_fold_errors_reject_a_line_count_or_alternative_the_instruction_lacks():
    tg = fold_target("tshirt", "tshirt")
    nodes = _lifted(tg.flat_xy)
    with pytest.raises(FoldRuleError, match="has 3 lines, not 4"):
        partial_fold_errors(tg, 0, 4, nodes)
    with pytest.raises(FoldRuleError, match="no alternative 9"):
        partial_fold_errors(tg, 9, 1, nodes)


def test_partial_fold_errors_read_a_half_turned_towel_either_way_round():
    from executive.bench.fold_success import half_turned_lines

    tg = fold_target("towel", "towel")
    turned = half_turned_lines(tg, tg.lines_px[0], K, T)
    assert turned is not None and half_turned_lines(fold_target("tshirt", "tshirt"), [], K, T) is None
    # registered the other way round: the half fold and the first gate fold the other half and the other quarter
    two = fold_layout(tg.flat_xy, turned[:2], K, T)
    plain = fold_layout(tg.flat_xy, tg.lines_px[0][:2], K, T)
    R, t = rigid_fit(plain, two, False)
    assert np.abs(plain @ R.T + t - two).max() > 0.1  # not the plain reading's layout ...
    assert max(partial_fold_errors(tg, 0, 2, _lifted(two)).values()) < 1e-6  # ... but read as it was folded
