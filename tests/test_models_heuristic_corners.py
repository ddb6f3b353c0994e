"""Corner flings for the towel: straight mask sides as long as a template side (synthetic frames, no simulator)."""

import math

import cv2
import numpy as np
import pytest

from models.action import Primitive
from models.heuristic import HeuristicParams
from models.heuristic_corners import CornerFlingPolicy, corner_pairs, template_sides_px
from perception.instructions import load_instruction
from perception.synthetic import observation_from_mask


@pytest.fixture(scope="module")
def template():
    return load_instruction("towel").template_net()


def _rect(centre, w, h, angle_deg, shape=(192, 256)):
    """A filled rotated rectangle and its 4 corners (u, v)."""
    box = cv2.boxPoints(((float(centre[0]), float(centre[1])), (float(w), float(h)), float(angle_deg)))
    m = np.zeros(shape, np.uint8)
    cv2.fillPoly(m, [np.round(box).astype(np.int32)], 1)
    return m.astype(bool), box


def _obs(mask):
    return observation_from_mask(mask)


def _near_any(p, pts, tol):
    return min(math.hypot(p[0] - q[0], p[1] - q[1]) for q in pts) <= tol


def test_template_sides_are_the_towel_size(template):
    short, long_ = template_sides_px(template)
    area = float(template.sum())
    assert short < long_
    assert long_ / short == pytest.approx(0.50 / 0.30, rel=0.05)  # world.garments: towel 0.50 x 0.30 m
    assert short * long_ == pytest.approx(area, rel=0.05)


@pytest.mark.parametrize("angle", [0.0, 17.0, -35.0, 60.0])
def test_every_side_of_a_flat_rotated_towel_is_a_corner_pair(angle):
    mask, box = _rect((128, 96), 150, 90, angle)
    pairs = corner_pairs(mask, (90.0, 150.0))
    assert len(pairs) == 4
    for p in pairs:
        assert _near_any(p.a, box, 3.5) and _near_any(p.b, box, 3.5)  # the ends are the towel's corners
        assert p.match < 0.06


def test_a_folded_towel_keeps_its_full_sides_only():
    # the right 20 % folded under along a vertical crease: the mask is 120 x 90; its top and bottom sides match no
    # template side, the left side and the crease are as long as the short side
    mask, _ = _rect((100, 96), 150, 90, 0.0)
    mask[:, 25 + 120:] = False
    pairs = corner_pairs(mask, (90.0, 150.0), length_tol=0.15)
    lengths = sorted(round(p.length_px) for p in pairs)
    assert len(pairs) == 2 and all(abs(L - 90) <= 3 for L in lengths)
    assert all(abs(p.a[0] - p.b[0]) <= 2 for p in pairs)  # both are vertical sides: the left edge and the crease


def test_a_side_along_the_image_border_is_no_garment_edge():
    mask, _ = _rect((128, 170), 150, 90, 0.0)  # the near side is cut by the view's bottom edge
    pairs = corner_pairs(mask, (90.0, 150.0), length_tol=0.2)
    assert all(min(p.a[1], p.b[1]) < 190 for p in pairs)
    assert any(abs(p.a[1] - p.b[1]) <= 2 and p.a[1] < 140 for p in pairs)  # the far side (full length) is kept


def test_a_crumpled_blob_has_no_corner_pairs():
    mask = np.zeros((192, 256), np.uint8)
    cv2.ellipse(mask, (128, 96), (40, 30), 0, 0, 360, 1, -1)
    assert corner_pairs(mask.astype(bool), (90.0, 150.0)) == []


def _policy(template, **kw):
    flat = float(template.sum())
    return CornerFlingPolicy(HeuristicParams(flat_area_px=flat, done_coverage=0.8, fling_below=0.5), template, **kw)


def test_half_spread_towel_is_flung_by_its_corners(template):
    short, long_ = template_sides_px(template)
    mask, box = _rect((128, 96), long_ * 0.6, short, 10.0)  # 0.6 of the flat area, its short sides intact
    pol = _policy(template)
    prop = pol.propose(_obs(mask))
    assert prop.primitive == Primitive.FLING and prop.info["corner_pairs"] >= 2
    a = prop.best()
    assert _near_any((a.pose1.u, a.pose1.v), box, 6) and _near_any((a.pose2.u, a.pose2.v), box, 6)
    # the plain heuristic would pick-and-place at this coverage (0.5 <= 0.6 < 0.8); without corner flings it does
    plain = _policy(template, corner_fling_below=0.0).propose(_obs(mask))
    assert plain.primitive == Primitive.PICK_AND_PLACE


def test_spread_enough_or_unreachable_corners_fall_back_to_the_plain_rule(template):
    short, long_ = template_sides_px(template)
    mask, _ = _rect((128, 96), long_ * 0.85, short, 0.0)  # 0.85 >= done 0.8
    assert _policy(template).propose(_obs(mask)).primitive == Primitive.DONE
    mask, _ = _rect((128, 96), long_ * 0.7, short, 0.0)
    reach = np.zeros((2, 20, 192, 256), bool)  # nothing reachable: no corner fling is offered, they are counted
    prop = _policy(template).propose(_obs(mask), reach)
    assert prop.info["corner_pairs"] == 0 and prop.info["corner_pairs_unreachable"] >= 2
    assert list(prop) == []
    forced = _policy(template).propose(_obs(mask), primitive=Primitive.PICK_AND_PLACE)
    assert forced.primitive == Primitive.PICK_AND_PLACE
