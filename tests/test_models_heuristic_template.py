"""Template-guided heuristic smoothing: rigid template fit, missing parts, unfold pick-and-places (synthetic
frames, no simulator)."""

import math

import cv2
import numpy as np
import pytest

from models.action import Primitive
from models.heuristic import HeuristicParams
from models.heuristic_template import TemplateSmoothingPolicy, _affine, fit_template, missing_parts, plan_unfold
from perception.instructions import load_instruction
from perception.synthetic import observation_from_mask


@pytest.fixture(scope="module")
def template():
    return load_instruction("tshirt").template_net()


def _centroid(m):
    v, u = np.nonzero(m)
    return np.array([u.mean(), v.mean()])


def _place(mask, angle_deg, shift=(0.0, 0.0), about=None):
    c = _centroid(mask) if about is None else about
    A = _affine(c, math.radians(angle_deg), c + np.asarray(shift, float))
    return cv2.warpAffine(mask.astype(np.uint8), A, (256, 192), flags=cv2.INTER_NEAREST) > 0, A


def _obs(mask):
    return observation_from_mask(mask)


def _shirt_without_left_sleeve(template, angle_deg=15.0):
    m = template.copy()
    m[:85, :70] = False  # the left sleeve (image left, top) is folded away
    tip = np.array([30.0, 40.0])  # the left sleeve's end in the flat template
    placed, A = _place(m, angle_deg, (6, 4), about=_centroid(template))
    return placed, A @ np.r_[tip, 1.0]


@pytest.mark.parametrize("angle", [0.0, 25.0, -40.0, 180.0])
def test_fit_recovers_a_rotated_flat_shirt(template, angle):
    mask, _ = _place(template, angle, (5, -3))
    fit = fit_template(mask, template)
    assert fit.iou > 0.9
    assert abs(math.remainder(fit.angle_rad - math.radians(angle), 2 * math.pi)) < math.radians(8)
    assert missing_parts(mask, fit) == []  # nothing folded


def test_missing_sleeve_is_found_and_unfolded_from_the_right_place(template):
    mask, tip = _shirt_without_left_sleeve(template)
    fit = fit_template(mask, template)
    parts = missing_parts(mask, fit)
    assert parts and parts[0].sum() > 1000  # the sleeve, nothing else of that size
    u = plan_unfold(mask, parts[0])
    assert np.hypot(*(np.array(u.place) - tip)) < 12  # placed where the template's sleeve end is
    assert mask[int(round(u.pick[1])), int(round(u.pick[0]))]  # picked on the garment
    # the pick is the far end mirrored over the crease: across from the place, inside the body
    assert np.hypot(*(np.array(u.pick) - u.place)) > 40
    e = plan_unfold(mask, parts[0], kind="edge")
    assert np.hypot(*(np.array(e.place) - tip)) < 12 and np.hypot(*(np.array(e.pick) - e.place)) < 60
    # push-in directions: mirror pick pushes toward the place (under the flap's end), edge pick into the garment
    assert np.dot(u.push, np.subtract(u.place, u.pick)) > 0 and np.dot(e.push, np.subtract(e.place, e.pick)) < 0


def test_policy_pick_and_place_lays_the_sleeve_back(template):
    mask, tip = _shirt_without_left_sleeve(template)
    flat = float(template.sum())
    pol = TemplateSmoothingPolicy(HeuristicParams(flat_area_px=flat, done_coverage=0.95, fling_below=0.5),
                                  template)
    prop = pol.propose(_obs(mask))
    a = prop.best()
    assert a.primitive == Primitive.PICK_AND_PLACE and prop.info["unfolds"] >= 1
    assert np.hypot(a.pose2.u - tip[0], a.pose2.v - tip[1]) < 12
    assert all(c.primitive == Primitive.PICK_AND_PLACE for c in prop)


def test_policy_flat_shirt_is_done_and_crumpled_flings(template):
    flat = float(template.sum())
    pol = TemplateSmoothingPolicy(HeuristicParams(flat_area_px=flat, done_coverage=0.8, fling_below=0.5),
                                  template)
    mask, _ = _place(template, 10.0)
    assert pol.propose(_obs(mask)).primitive == Primitive.DONE
    blob = np.zeros((192, 256), bool)
    blob[60:130, 80:180] = True  # 0.31 of the flat area
    assert pol.propose(_obs(blob)).primitive == Primitive.FLING


def test_unreachable_unfolds_are_dropped(template):
    mask, _ = _shirt_without_left_sleeve(template)
    pol = TemplateSmoothingPolicy(HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.95,
                                                  fling_below=0.5), template)
    reach = np.ones((2, 20, 192, 256), bool)
    reach[:, :, :, :90] = False  # nothing on the image-left third is reachable: the sleeve's place is not
    prop = pol.propose(_obs(mask), reach)
    assert prop.info["unfolds"] == 0
