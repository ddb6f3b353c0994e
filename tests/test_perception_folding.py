"""Fold-line geometry: the authors' templates against the reference's measured outputs, and properties."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.camera import image_angle_to_direction, net_to_full_points
from perception.folding import FoldParams, apply_fold, line_contour_intersections, plan_fold, split_mask
from perception.instructions import load_instruction
from perception.registration import transform_alternative
from perception.segmentation import segmentation_from_mask
from perception.types import FoldLine

SF = Path(__file__).parent / "data" / "speedfolding"


def template_case(name, alt=0):
    ins = load_instruction(SF / f"{name}.json")
    seg = segmentation_from_mask(ins.template_net())
    return seg, transform_alternative(ins.alternatives[alt], ins.T_net_template)


# Facts 5.3 item 9: the reference's picks and places on the unfolded shirt template (full-frame px), per line, with
# our tolerance (full px). The reference's (301, 598) pick lies OUTSIDE its own reachable quadrilateral (it mapped
# the clipped winner to the nearest sparse contour vertex); ours stays inside, 30 px up the same body edge.
SHIRT_REFERENCE = [
    ("x=629 down", [(835, 240), (729, 579)], [(425, 239), (529, 578)], [6, 6]),
    ("x=380 up", [(196, 263), (301, 598)], [(566, 264), (459, 598)], [6, 35]),
    ("y=394 right", [(766, 193), (249, 218)], [(765, 597), (248, 568)], [6, 12]),
]


@pytest.mark.parametrize("i", range(3), ids=[c[0] for c in SHIRT_REFERENCE])
def test_shirt_template_matches_reference_outputs(i):
    seg, alt = template_case("shirt", alt=1)  # alternative 1: x = 629 first, as in the facts' execution order
    plan = plan_fold(seg, alt.lines[i])
    assert plan.ok and not plan.single_arm
    _, picks_ref, places_ref, tol = SHIRT_REFERENCE[i]
    picks = net_to_full_points(np.array(plan.picks))
    places = net_to_full_points(np.array(plan.places))
    for ref_pick, ref_place, t in zip(picks_ref, places_ref, tol):
        k = int(np.argmin(np.linalg.norm(picks - ref_pick, axis=1)))
        assert np.linalg.norm(picks[k] - ref_pick) <= t
        assert np.linalg.norm(places[k] - ref_place) <= t + 4  # the reference's own line was rotated ~0.1 deg


def test_shirt_picks_are_sleeve_tip_and_body_corner():
    seg, alt = template_case("shirt", alt=1)
    plan = plan_fold(seg, alt.lines[0])  # folds the right side (x > 629) over
    picks = net_to_full_points(np.array(plan.picks))
    assert picks[:, 0].max() > 825  # the right sleeve tip (sleeves span x 196..835)
    assert any(abs(p[0] - 727) < 6 and p[1] > 570 for p in picks)  # the body's lower right corner
    # Push-in directions point into the garment from the right side (image-left-ish: angle 180..360 deg).
    assert all(np.pi < a < 2 * np.pi for a in plan.angles)


def test_towel_first_line_picks_left_corners():
    seg, alt = template_case("towel")
    plan = plan_fold(seg, alt.lines[0])  # (516,750) -> (516,50): the left half folds over
    picks = sorted(map(tuple, np.rint(net_to_full_points(np.array(plan.picks)))), key=lambda p: p[1])
    assert np.allclose(picks, [(295, 173), (295, 602)], atol=5)
    d = image_angle_to_direction(np.array(plan.angles))
    assert np.all(d[:, 0] > 0.5)  # from the left corners the grippers push right, into the towel


def test_line_missing_garment_and_degenerate_cases():
    seg, _ = template_case("towel")
    miss = plan_fold(seg, FoldLine((5.0, 0.0), (5.0, 191.0)))
    assert miss.reason == "line_misses_garment" and not miss.ok and miss.picks == ()
    rect = np.zeros((192, 256), bool)
    rect[50:150, 60:200] = True
    rseg = segmentation_from_mask(rect)
    up, down = FoldLine((60.5, 191.0), (60.5, 0.0)), FoldLine((60.5, 0.0), (60.5, 191.0))
    params = FoldParams(min_fold_area_px=200)
    assert plan_fold(rseg, up, params).reason == "nothing_to_fold"  # only one column lies left of the travel
    assert plan_fold(rseg, down, params).reason == "nothing_left_as_base"
    empty = segmentation_from_mask(np.zeros((192, 256), bool))
    assert plan_fold(empty, FoldLine((0.0, 0.0), (1.0, 1.0))).reason == "empty_mask"


def test_narrow_strip_becomes_single_arm():
    m = np.zeros((192, 256), bool)
    m[40:150, 120:126] = True  # 6 px wide: the two picks are closer than the 8.8 px merge distance
    plan = plan_fold(segmentation_from_mask(m), FoldLine((100.0, 95.0), (150.0, 95.0)))
    assert plan.ok and plan.single_arm and len(plan.picks) == len(plan.places) == len(plan.angles) == 1
    assert plan.picks[0][1] < 50  # the far end of the upper half (left of the rightward line = image up)


def test_apply_fold_halves_a_rectangle():
    m = np.zeros((192, 256), bool)
    m[50:150, 60:200] = True
    line = FoldLine((130.0, 0.0), (130.0, 191.0))  # travels down: the right half folds onto the left
    base, fold = split_mask(m, line)
    assert base[:, :130].sum() == base.sum() and fold[:, 130:].sum() == fold.sum()  # on the line = fold side
    after = apply_fold(m, line)
    assert np.all(after >= base) and not after[:, 131:].any()  # the right half now lies on the left half
    assert abs(int(after.sum()) - int(base.sum())) <= 100  # one column of pixel-centre rounding


@st.composite
def garment_and_line(draw):
    rng = np.random.default_rng(draw(st.integers(0, 100_000)))
    m = np.zeros((192, 256), np.uint8)
    n = int(rng.integers(5, 9))
    ang = np.sort(rng.uniform(0, 2 * np.pi, n))
    r = rng.uniform(40, 80, n)
    c = rng.uniform([90, 70], [166, 122])
    pts = np.c_[c[0] + r * np.cos(ang), c[1] + r * np.sin(ang)].astype(np.int32)
    cv2.fillPoly(m, [pts], 1)
    seg = segmentation_from_mask(m > 0)
    theta = draw(st.floats(0, 2 * np.pi))
    offset = draw(st.floats(-20, 20))
    d = np.array([np.cos(theta), np.sin(theta)])
    p0 = np.asarray(seg.centroid) + offset * np.array([-d[1], d[0]])
    return seg, FoldLine(tuple(p0 - 300 * d), tuple(p0 + 300 * d))


@settings(max_examples=40, deadline=None)
@given(garment_and_line())
def test_fold_properties(case):
    seg, line = case
    plan = plan_fold(seg, line, FoldParams(reachable_quad=()))
    if plan.reason == "line_misses_garment":
        assert len(line_contour_intersections(seg.contour, line)) < 2
        return
    if plan.reason == "nothing_to_fold":  # the line only grazes the garment (a polygon cut by the image border)
        assert split_mask(seg.mask, line)[1].sum() < FoldParams().min_fold_area_px
        return
    assert plan.ok, plan.reason
    picks, places = np.array(plan.picks), np.array(plan.places)
    # Mirror of a mirror is the identity; places are the mirrored picks, on the base side.
    assert np.allclose(line.mirror(line.mirror(picks)), picks)
    assert np.allclose(line.mirror(picks), places)
    assert np.all(line.side(picks) <= 1e-9) and np.all(line.side(places) >= -1e-9)
    # Picks lie on the fold-on-top contour (a merged single-arm pick within half the merge distance of it).
    _, fold = split_mask(seg.mask, line)
    part = segmentation_from_mask(fold)
    tol = 1e-6 if not plan.single_arm else FoldParams().merge_px / 2 + 1
    for p in picks:
        assert np.min(np.linalg.norm(part.contour - p, axis=1)) <= tol
    # Entry and exit lie on the line and on the garment's boundary.
    ts = line_contour_intersections(seg.contour, line)
    assert np.allclose(plan.extra["entry"], np.asarray(line.start) + ts[0] * line.direction)
    # The push-in direction points into the garment (most of the first 4 px along it are garment).
    for p, a in zip(picks, plan.angles):
        q = np.rint(p + np.arange(1, 5)[:, None] * image_angle_to_direction(a)).astype(int)
        assert seg.mask[q[:, 1], q[:, 0]].sum() >= 2


@settings(max_examples=50, deadline=None)
@given(st.floats(-500, 500), st.floats(-500, 500), st.floats(-500, 500), st.floats(-500, 500),
       st.floats(-1e3, 1e3), st.floats(-1e3, 1e3))
def test_mirror_of_mirror_is_identity(x0, y0, x1, y1, px, py):
    if np.hypot(x1 - x0, y1 - y0) < 1e-3:
        return
    line = FoldLine((x0, y0), (x1, y1))
    p = np.array([[px, py]])
    assert np.allclose(line.mirror(line.mirror(p)), p, atol=1e-6)
    assert np.allclose(line.side(line.mirror(p)), -line.side(p), atol=1e-6)


def test_single_arm_alternative_lies_on_the_fold_part_edge_between_the_picks():
    seg, alt = template_case("towel")
    line = alt.lines[0]
    plan = plan_fold(seg, line)
    s, q = np.array(plan.extra["single_pick"]), np.array(plan.extra["single_place"])
    a, b = np.array(plan.picks[0]), np.array(plan.picks[1])
    assert seg.mask[int(round(s[1])), int(round(s[0]))] or np.min(np.linalg.norm(seg.contour - s, axis=1)) < 1.5
    # on the edge between the two picks (a straight towel edge: nearly their middle), mirrored across the line
    assert np.linalg.norm(s - (a + b) / 2) < 0.1 * np.linalg.norm(a - b)
    assert np.allclose(line.mirror(s[None])[0], q)
    assert line.side(s[None])[0] * line.side(q[None])[0] < 0


def test_edge_picks_hold_the_far_edge_square_to_the_line_inside_the_reach():
    # a 60 px wide strip from row 20 to 170 with a wing sticking out left near its top (a shoulder the side folds
    # left out) and the top 15 rows beyond the reach quad; line across the strip at row 95, the top part folds down
    mask = np.zeros((192, 256), np.uint8)
    mask[20:170, 100:160] = 1
    mask[30:60, 80:100] = 1  # the wing
    seg = segmentation_from_mask(mask.astype(bool))
    line = FoldLine((0.0, 95.0), (256.0, 95.0))  # travels right: the part above (image top) folds down
    quad = ((0.0, 35.0), (256.0, 35.0), (256.0, 190.0), (0.0, 190.0))
    ref = plan_fold(seg, line, FoldParams(reachable_quad=quad))
    even = plan_fold(seg, line, FoldParams(reachable_quad=quad, edge_picks=(0.1, 0.9), snap_px=0.0))
    assert ref.ok and even.ok and even.extra.get("edge_picks") and not ref.extra.get("edge_picks")
    P, Q = np.array(even.picks), np.array(even.places)
    assert np.allclose(P[:, 0], [100 + 0.1 * 59, 100 + 0.9 * 59], atol=3.5)  # fractions of the width on the line
    assert np.allclose(P[:, 1], 35.0, atol=1.0)  # the far edge (row 20) is beyond reach: held just inside it
    assert np.allclose(Q[:, 1], 2 * 95 - P[:, 1], atol=1e-6) and np.allclose(Q[:, 0], P[:, 0])
    assert np.all(P[:, 0] >= 99)  # never the wing
    # an edge farther beyond reach than edge_pick_max_inset_px falls back to the largest quadrilateral
    far = plan_fold(seg, line, FoldParams(reachable_quad=quad, edge_picks=(0.1, 0.9), edge_pick_max_inset_px=5.0))
    assert far.ok and not far.extra.get("edge_picks")
