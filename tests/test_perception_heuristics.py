"""Move, drag, hold-point heuristics, too-far checks, 2-second grasps and grasp-failure detection."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.camera import full_to_net_points, image_angle_to_direction
from perception.checks import (FOLD_THRESHOLDS, TWO_SECOND_THRESHOLDS, detect_grasp_failure, grasp_failure_reference,
                               grasp_failure_shape, too_far_for_action, too_far_for_folding)
from perception.frames import load_frame
from perception.heuristics import DRAG_DISTANCE_PX, MoveParams, drag_places, hold_point, plan_move
from perception.instructions import load_instruction
from perception.registration import register, transform_alternative, warp_template
from perception.segmentation import SegmentParams, segment_observation, segmentation_from_mask
from perception.synthetic import warp_params
from perception.two_second import two_second_grasps

SF = Path(__file__).parent / "data" / "speedfolding"
SHIRT = load_instruction(SF / "shirt.json")


def shirt_seg(params=(0, 0, 0, 0, 0, 0), centre=(128, 96)):
    return segmentation_from_mask(warp_template(SHIRT, warp_params(SHIRT, params, centre), (192, 256)))


def test_move_toward_target():
    seg = shirt_seg([0, 0, 0, np.log(0.7), np.log(0.7), 0], centre=(120, 60))  # far from the robot
    plan = plan_move(seg)
    assert plan.ok and not plan.single_arm
    shift = np.subtract(MoveParams().target, seg.centroid)
    assert np.allclose(np.subtract(plan.places, plan.picks), shift)
    toward = shift / np.linalg.norm(shift)
    assert all((np.subtract(p, seg.centroid) @ toward) > 0 for p in plan.picks)  # on the half facing the target
    for p, a in zip(plan.picks, plan.angles):
        q = np.rint(np.asarray(p) + 3 * image_angle_to_direction(a)).astype(int)
        assert seg.mask[q[1], q[0]]  # inward (push-in) angles
    xo = plan_move(seg, MoveParams(x_only=True))
    assert np.isclose(xo.extra["shift"][0], 0.0) and xo.extra["shift"][1] > 0  # toward the robot only
    at = plan_move(seg, MoveParams(target=seg.centroid))
    assert at.reason == "already_at_target"
    assert plan_move(segmentation_from_mask(np.zeros((192, 256), bool))).reason == "empty_mask"


@settings(max_examples=60)
@given(st.floats(0, 255), st.floats(0, 191), st.floats(0, 255), st.floats(0, 191), st.floats(0, 255),
       st.floats(0, 191))
def test_drag_places_perpendicular_and_away_from_centroid(u1, v1, u2, v2, cu, cv):
    p1, p2, c = np.array([u1, v1]), np.array([u2, v2]), np.array([cu, cv])
    q1, q2 = map(np.asarray, drag_places(tuple(p1), tuple(p2), tuple(c)))
    assert np.all(np.isfinite([q1, q2])) and np.all((q1 >= 0) & (q1 <= [255, 191]))
    d1, d2 = q1 - p1, q2 - p2
    assert np.linalg.norm(d1) <= DRAG_DISTANCE_PX + 1e-9
    if np.linalg.norm(p2 - p1) > 1e-6:
        inside = lambda q: np.all((q > 1e-6) & (q < np.array([255, 191]) - 1e-6))  # noqa: E731
        if inside(q1) and inside(q2):  # not clipped
            assert np.allclose(d1, d2)  # both picks move the same way ...
            assert abs(d1 @ (p2 - p1)) < 1e-6 * max(1, np.linalg.norm(p2 - p1))  # ... perpendicular to the line
            assert d1 @ ((p1 + p2) / 2 - c) >= -1e-9  # ... away from the centroid


def test_drag_horizontal_line_no_division_by_zero():
    q1, q2 = drag_places((100.0, 80.0), (150.0, 80.0), (125.0, 120.0))  # centroid below: push up
    assert np.allclose(q1, (100.0, 80.0 - DRAG_DISTANCE_PX)) and np.allclose(q2, (150.0, 80.0 - DRAG_DISTANCE_PX))
    q1, _ = drag_places((100.0, 80.0), (100.0, 120.0), (60.0, 100.0))  # vertical line, centroid left: push right
    assert np.allclose(q1, (100.0 + DRAG_DISTANCE_PX, 80.0))
    q1, q2 = drag_places((100.0, 80.0), (100.0, 80.0), (100.0, 100.0))  # one point: straight away from it
    assert np.allclose(q1, (100.0, 80.0 - DRAG_DISTANCE_PX))


def test_hold_point_behind_pick():
    seg = shirt_seg()
    pick, place = (128.0, 60.0), (128.0, 20.0)  # pull a top corner up; hold further down the same line
    hold = hold_point(seg, pick, place)
    assert hold.point is not None and hold.reason == ""
    assert np.isclose(hold.point[0], 128.0) and hold.point[1] > pick[1] + 30  # >= 110 full px behind the pick
    assert seg.mask[int(hold.point[1]), int(hold.point[0])]
    assert np.isclose(hold.angle, np.pi / 2)  # perpendicular to the (upward, angle 0) pull
    edge = hold_point(seg, (128.0, seg.bbox[1] + 5.0), (128.0, 150.0))  # pick at the collar, pull down over it
    assert edge.point is None and edge.reason == "too_little_garment_behind_pick"
    assert hold_point(seg, pick, pick).reason == "pick_equals_place"


def test_too_far_checks_on_net_thresholds():
    far = shirt_seg([0, 0, 0, np.log(0.7), np.log(0.7), 0], centre=(128, 50))
    near = shirt_seg([0, 0, 0, np.log(0.7), np.log(0.7), 0], centre=(128, 120))
    assert too_far_for_action(far) and not too_far_for_action(near)
    top = shirt_seg(centre=(128, 70))  # bbox top above row 23 (full 80), centroid above row 146 (full 0.65 H)
    assert too_far_for_folding(top, FOLD_THRESHOLDS) and not too_far_for_folding(near, TWO_SECOND_THRESHOLDS)
    assert np.isclose(FOLD_THRESHOLDS.top_v, full_to_net_points(np.array([0.0, 80.0]))[1])


def test_two_second_grasps_from_registered_template():
    ins = load_instruction(SF / "2s.json")
    seg = shirt_seg([0, 0, 0, np.log(0.8), np.log(0.8), 0], centre=(128, 100))
    reg = register(seg, ins)
    line = transform_alternative(ins.alternatives[0], reg.transform).lines[0]
    g = two_second_grasps(seg, line)
    assert g.ok and g.pick_left[1] < g.regrasp_left[1]  # shoulder (far from the robot) then hem
    assert np.allclose(g.pick_right, np.add(g.pick_left, g.regrasp_left) / 2)
    assert abs(np.angle(np.exp(1j * g.angle))) < 0.05 and g.sgn_right == -1  # along the line, toward the collar
    assert two_second_grasps(seg, line.transformed(np.array([[1, 0, 200.0], [0, 1, 0], [0, 0, 1]]))).reason == \
        "line_misses_garment"


def strip(length, width, angle, centre):
    m = np.zeros((192, 256), np.uint8)
    box = cv2.boxPoints(((float(centre[0]), float(centre[1])), (float(width), float(length)), float(angle)))
    cv2.fillPoly(m, [box.astype(np.int32)], 1)
    return segmentation_from_mask(m > 0)


def grasp_failure_cases(n=60, seed=0):
    """Synthetic after-images: one-arm failures (the garment dragged or hung from one gripper lands as a long
    strip, anywhere) and successes (flat or partly folded shirts anywhere, crumpled blobs)."""
    rng = np.random.default_rng(seed)
    cases = []
    for _ in range(n):
        c = rng.uniform([60, 60], [196, 132])
        cases.append((strip(rng.uniform(110, 175), rng.uniform(18, 40), rng.uniform(-30, 30), c), True))
        s = np.log(rng.uniform(0.75, 1.0))
        cases.append((shirt_seg([0, 0, rng.uniform(-0.4, 0.4), s, s, 0], c), False))
        m = np.zeros((192, 256), np.uint8)
        cv2.ellipse(m, (int(c[0]), int(c[1])), (int(rng.uniform(25, 50)), int(rng.uniform(25, 45))),
                    float(rng.uniform(0, 180)), 0, 360, 1, -1)
        cases.append((segmentation_from_mask(m > 0), False))
    return cases


def test_shape_rule_beats_reference_rule_on_synthetic_after_images():
    cases = grasp_failure_cases()
    acc = {rule: np.mean([detect_grasp_failure(seg, rule).failed == truth for seg, truth in cases])
           for rule in ("reference", "shape")}
    assert acc["shape"] >= 0.97 and acc["shape"] > acc["reference"] + 0.1, acc
    # The reference rule only fires when the strip avoids the centre line and spans 66 % of the height.
    side = strip(160, 25, 0, (200, 96))
    assert grasp_failure_reference(side).failed and grasp_failure_shape(side).failed
    middle = strip(160, 25, 0, (110, 96))
    assert not grasp_failure_reference(middle).failed and grasp_failure_shape(middle).failed
    with pytest.raises(ValueError, match="valid: shape, reference"):
        detect_grasp_failure(side, "magic")


@pytest.mark.parametrize("path", sorted(SF.glob("*-after-color.jpeg")), ids=lambda p: p.name[:23])
def test_no_grasp_failure_on_real_after_frames(path):
    seg = segment_observation(load_frame(path), SegmentParams(exclude_bottom_rows=8))
    assert not grasp_failure_reference(seg).failed and not grasp_failure_shape(seg).failed
