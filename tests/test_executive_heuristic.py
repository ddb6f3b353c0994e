"""The default heuristic policy's adapter: per-garment policy and threshold, the recentre move, unsticking after an
action that changed nothing (synthetic frames, no simulator)."""

import math
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from executive.adapters.heuristic import DONE_COVERAGE, DONE_COVERAGE_BY_GARMENT, HeuristicPolicy
from models.corner_geometry import template_sides_px
from models.heuristic import HeuristicSmoothingPolicy
from models.heuristic_corners import CornerFlingPolicy
from models.heuristic_template import TemplateSmoothingPolicy, _affine
from perception.instructions import load_instruction
from perception.segmentation import segment_observation
from perception.synthetic import observation_from_mask


def _obs(mask):
    return observation_from_mask(mask)


def _policy(garment, **kw):
    p = HeuristicPolicy(use_reachability=False, **kw)
    p.bind(SimpleNamespace(garment=garment, perception=None))
    return p


def _shirt(angle_deg=0.0, shift=(0.0, 0.0), drop=None):
    t = load_instruction("tshirt").template_net().copy()
    if drop is not None:
        t[drop] = False
    v, u = np.nonzero(t)
    c = np.array([u.mean(), v.mean()])
    A = _affine(c, math.radians(angle_deg), c + np.asarray(shift, float))
    return cv2.warpAffine(t.astype(np.uint8), A, (256, 192), flags=cv2.INTER_NEAREST) > 0


def test_per_garment_policy_and_threshold():
    shirt, towel = _policy("tshirt"), _policy("towel")
    assert isinstance(shirt.policy, TemplateSmoothingPolicy)
    assert shirt.policy.params.done_coverage == DONE_COVERAGE_BY_GARMENT["tshirt"] > DONE_COVERAGE
    assert not isinstance(towel.policy, TemplateSmoothingPolicy) and isinstance(towel.policy, CornerFlingPolicy)
    assert towel.policy.params.done_coverage == DONE_COVERAGE_BY_GARMENT.get("towel", DONE_COVERAGE)
    assert type(_policy("towel", corner_flings=False).policy) is HeuristicSmoothingPolicy
    assert towel.policy.unfolds and not _policy("towel", corner_unfolds=False).policy.unfolds  # --policy-param
    with pytest.raises(ValueError, match="corner_unfolds must be true or false"):
        _policy("towel", corner_unfolds="yes")
    assert _policy("towel", unfold_kinds=["mirror", "edge"]).policy.base.unfold_kinds == ("mirror", "edge")
    for bad in ("raised", [], ["raised", "raised"], ["fold"]):
        with pytest.raises(ValueError, match="unfold_kinds must be a non-empty list of distinct kinds from raised, edge"):
            _policy("towel", unfold_kinds=bad)
    assert towel.policy.corner_fling_below == 0.92  # the towel's done coverage: corner flings, not pulls, up to it
    assert _policy("towel", corner_fling_below=0.8).policy.corner_fling_below == 0.8
    assert towel.policy.short_edges_first and not _policy("towel", corner_short_edges_first=False).policy.short_edges_first
    with pytest.raises(ValueError, match="corner_short_edges_first must be true or false"):
        _policy("towel", corner_short_edges_first="yes")
    assert towel.policy.pair_edge_deg is None and _policy("towel", corner_pair_edge_deg=20).policy.pair_edge_deg == 20
    with pytest.raises(ValueError, match=r"corner_pair_edge_deg must be an angle in \(0, 90\) degrees"):
        _policy("towel", corner_pair_edge_deg=95)
    with pytest.raises(ValueError, match=r"corner_fling_below must be a coverage in \[0, 1\]"):
        _policy("towel", corner_fling_below=1.5)
    assert _policy("towel", done_gap_px=9).policy.done_gap_px == 9 and towel.policy.done_gap_px is None
    with pytest.raises(ValueError, match="done_gap_px must be a number of pixels > 0"):
        _policy("towel", done_gap_px=0)
    assert _policy("towel", done_max_raised=0.01).policy.done_max_raised == 0.01
    assert towel.policy.done_max_raised is None
    with pytest.raises(ValueError, match=r"done_max_raised must be a fraction in \[0, 1\]"):
        _policy("towel", done_max_raised=2)
    assert _policy("tshirt", done_coverage=0.9).policy.params.done_coverage == 0.9  # --policy-param wins
    assert _policy("tshirt").policy.min_f2f_iou == 0.6
    assert _policy("tshirt", fling_to_fold_min_iou=0.8).policy.min_f2f_iou == 0.8
    with pytest.raises(ValueError, match=r"fling_to_fold_min_iou must be a template IoU in \[0, 1\]"):
        _policy("tshirt", fling_to_fold_min_iou=-0.1)
    assert not isinstance(_policy("tshirt", use_template=False).policy, TemplateSmoothingPolicy)


def test_flat_shirt_is_done_and_sleeve_folded_shirt_is_unfolded():
    pol = _policy("tshirt")
    assert pol.act(_obs(_shirt(5.0)), None).primitive == "sufficiently_smoothed"
    both = np.zeros((192, 256), bool)
    both[0:100, 0:90] = both[0:100, 165:256] = True  # both sleeves and shoulders folded in: coverage 0.67
    a = pol.act(_obs(_shirt(-10.0, drop=both)), None)
    assert a.primitive == "pick_and_place" and a.pose_1 is not None and a.pose_2 is not None


def test_recentre_moves_a_shirt_cut_by_the_view_away_from_the_edge():
    pol = _policy("tshirt")
    # 75 px lower: the hem leaves the view (and what lies over the robot's feet is not garment): coverage 0.67,
    # done at 0.70
    cut = _shirt(0.0, (0.0, 75.0))
    cov = segment_observation(_obs(cut)).area_px / pol.policy.params.flat_area_px
    assert pol.policy.params.fling_below <= cov < pol.policy.params.done_coverage
    a = pol.act(_obs(cut), None)
    assert a.primitive == "move" and a.details["shift_xy"][0] > 0.05  # away from the robot (world +x), > 5 cm
    # the same look again (the move was refused, nothing changed): no second move; a third time: the other kind
    assert pol.act(_obs(cut), None).primitive == "pick_and_place"
    assert pol.act(_obs(cut), None).primitive == "fling"


def test_a_refused_action_is_not_proposed_forever():
    pol = _policy("towel")
    blob = np.zeros((192, 256), np.uint8)
    cv2.ellipse(blob, (130, 95), (66, 40), 0.0, 0.0, 360.0, 1, -1)  # 0.53 of the towel, no corners: pick-and-place
    blob = blob.astype(bool)
    first = pol.act(_obs(blob), None)
    assert first.primitive == "pick_and_place"
    assert pol.act(_obs(blob), None).primitive == "pick_and_place"  # nothing changed once: a repeat may work
    assert pol.act(_obs(blob), None).primitive == "fling"  # twice: try the other kind
    assert pol.act(_obs(blob), None).primitive == "pick_and_place"  # and back, not the same refused fling
    moved = np.roll(blob, 25, axis=1)
    assert pol.act(_obs(moved), None).primitive == "pick_and_place"  # it changed: the policy decides again


def test_the_towel_is_not_recentred():
    blob = np.zeros((192, 256), bool)
    blob[128:192, 60:200] = True  # 0.57 of the towel, running along the image bottom
    a = _policy("towel").act(_obs(blob), None)
    assert a.primitive in ("pick_and_place", "fling")  # not a move (its two upper corners make a corner fling)


@pytest.mark.parametrize("garment", ["tshirt", "towel"])
def test_crumpled_flings(garment):
    blob = np.zeros((192, 256), bool)
    blob[70:120, 90:160] = True
    a = _policy(garment).act(_obs(blob), None)
    assert a.primitive == "fling" and a.alternatives


def _towel_half(centre, angle_deg=0.0):
    """A towel with 0.65 of its long side spread, its two short sides (full length) intact, and its 4 corners."""
    short, long_ = template_sides_px(load_instruction("towel").template_net())
    box = cv2.boxPoints(((float(centre[0]), float(centre[1])), (long_ * 0.65, short), float(angle_deg)))
    m = np.zeros((192, 256), np.uint8)
    cv2.fillPoly(m, [np.round(box).astype(np.int32)], 1)
    return m.astype(bool), box


def test_a_half_spread_towel_is_flung_by_its_corners():
    mask, box = _towel_half((128, 96), 12.0)
    a = _policy("towel", done_coverage=0.8).act(_obs(mask), None)
    assert a.primitive == "fling"
    for u, v, _ in a.pixel_poses:
        assert min(math.hypot(u - q[0], v - q[1]) for q in box) < 6  # at two corners of a short side
    assert a.details["source"].startswith("corners:")  # what proposed it, for logs and recordings
    plain = _policy("towel", done_coverage=0.8, corner_flings=False).act(_obs(mask), None)
    assert plain.primitive == "pick_and_place"  # what the plain heuristic does at this coverage


def test_a_towel_whose_corners_are_out_of_reach_is_moved_to_the_middle_first():
    mask, _ = _towel_half((200, 40))  # far right and far away
    pol = _policy("towel", done_coverage=0.8)
    pol.reach = np.ones((2, 20, 192, 256), bool)
    pol.reach[:, :, :, 140:] = False  # nothing right of u = 140 is reachable (the corners lie at u >= 148)
    a = pol.act(_obs(mask), None)
    assert a.primitive == "move" and "corner" in a.details["why"]
    dx, dy = a.details["shift_xy"]
    assert dx < -0.05 and dy > 0.05  # toward the robot (world -x) and to the image left (world +y)
    assert pol.act(_obs(mask), None).primitive != "move"  # not twice in a row
    pol = _policy("towel", done_coverage=0.8)  # everything reachable: no move, a corner fling
    assert pol.act(_obs(mask), None).primitive == "fling"


def test_a_spread_towel_cut_by_the_view_is_moved_into_it_before_it_is_declared_smoothed():
    short, long_ = template_sides_px(load_instruction("towel").template_net())
    full = np.zeros((192, 256), np.uint8)
    box = cv2.boxPoints(((128.0, 150.0), (short, long_), 0.0))  # spread, long side along the view, bottom cut off
    cv2.fillPoly(full, [np.round(box).astype(np.int32)], 1)
    full = full.astype(bool)
    pol = _policy("towel", done_coverage=0.6)
    assert full.sum() / pol.policy.params.flat_area_px >= 0.6
    a = pol.act(_obs(full), None)
    assert a.primitive == "move" and "before Sufficiently Smoothed" in a.details["why"]
    assert a.details["shift_xy"][0] > 0.03  # away from the robot: up in the view
    assert pol.act(_obs(full), None).primitive == "sufficiently_smoothed"  # one move, then it is smoothed
    inside = np.roll(full, -60, axis=0)  # the same towel fully in view: smoothed at once
    assert _policy("towel", done_coverage=0.6).act(_obs(inside), None).primitive == "sufficiently_smoothed"
