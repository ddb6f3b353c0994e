"""When the corner policy declares a spread towel Sufficiently Smoothed: the shape check (the outline against the
placed template) and the depth check (nothing standing up), each fixing what it finds at most twice an episode
(synthetic frames, no simulator)."""

import math

import cv2
import numpy as np
import pytest

from models.action import Primitive
from models.heuristic import HeuristicParams
from models.heuristic_corners import CornerFlingPolicy
from perception.instructions import load_instruction
from perception.synthetic import observation_from_mask


@pytest.fixture(scope="module")
def template():
    return load_instruction("towel").template_net()


def _obs(mask):
    return observation_from_mask(mask)


def test_a_spread_towel_with_its_outline_off_the_template_is_not_done_until_fixed(template):
    # coverage 0.99 but a corner folded over: with a shape check the policy unfolds it (at most max_shape_fixes
    # times an episode) instead of declaring Sufficiently Smoothed; the flat towel is done either way
    t = template.astype(np.uint8)
    v, u = np.nonzero(t)
    k = int(np.argmin(u + v))
    bent = t.copy()
    cv2.fillPoly(bent, [np.array([[u[k], v[k]], [u[k] + 24, v[k]], [u[k], v[k] + 24]], np.int32)], 0)
    bent = bent.astype(bool)
    params = HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.95)
    assert CornerFlingPolicy(params, template).propose(_obs(bent)).primitive == Primitive.DONE  # coverage alone
    pol = CornerFlingPolicy(params, template, done_gap_px=8.0, max_shape_fixes=2)
    flat = pol.propose(_obs(template))
    assert flat.primitive == Primitive.DONE and flat.info["outline_gap_px"] <= 2.0
    for i in (1, 2):
        fix = pol.propose(_obs(bent))
        assert fix.primitive == Primitive.PICK_AND_PLACE and fix.info["shape_fix"] == i
        a = fix.best()
        assert math.dist((a.pose2.u, a.pose2.v), (u[k], v[k])) <= 8.0  # laid back onto the corner
    assert pol.propose(_obs(bent)).primitive == Primitive.DONE  # the fixes are used up: done, not the horizon


def test_a_spread_towel_with_a_ridge_standing_up_is_not_done_until_fixed(template):
    # coverage 1.0 and the outline on the template's, but 5 % of the mask stands 2 cm up (a crease loop, a flap on
    # the rest): with the depth check the policy acts on it (at most max_shape_fixes times an episode) instead of
    # declaring Sufficiently Smoothed; a towel lying flat is done either way
    from perception.segmentation import raised_fraction

    mask = template.astype(bool)
    rows = np.unique(np.nonzero(mask)[0])
    band = rows[len(rows) // 2: len(rows) // 2 + max(1, len(rows) // 20)]  # a band of rows across the middle
    ridge = mask & np.isin(np.arange(mask.shape[0])[:, None], band)
    ridged = observation_from_mask(mask, height_m=np.where(ridge, 0.025, 0.005))
    assert raised_fraction(mask, ridged) == pytest.approx(ridge.sum() / mask.sum(), abs=0.01)
    assert raised_fraction(mask, _obs(mask)) == 0.0 and raised_fraction(np.zeros_like(mask), ridged) == 0.0
    params = HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.95)
    assert CornerFlingPolicy(params, template).propose(ridged).primitive == Primitive.DONE  # coverage alone
    pol = CornerFlingPolicy(params, template, done_max_raised=0.01, max_shape_fixes=2)
    flat = pol.propose(_obs(mask))
    assert flat.primitive == Primitive.DONE and flat.info["raised_fraction"] == 0.0
    for i in (1, 2):
        fix = pol.propose(ridged)
        assert fix.primitive != Primitive.DONE and fix.info["raised_fix"] == i
    assert pol.propose(ridged).primitive == Primitive.DONE  # the fixes are used up: done, not the horizon
