"""Segmentation and coverage on synthetic frames (with arms and speckle) and on the authors' real frames."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception.camera import full_to_net_image
from perception.errors import ImageError
from perception.frames import load_frame, overlay_mask, save_frame
from perception.instructions import load_instruction
from perception.registration import warp_template
from perception.segmentation import (SegmentParams, coverage, segment, segment_observation, segment_reference,
                                     segmentation_from_mask)
from perception.synthetic import synthetic_frame, warp_params

DATA = Path(__file__).parent / "data" / "speedfolding"
BEFORE = sorted(DATA.glob("*-before-color.jpeg"))
REAL = SegmentParams(exclude_bottom_rows=8)
# Mask areas (network px) of the before-frames, checked visually once (the masks cover the shirt, prints included,
# and none of the mattress, overlays or arms): a regression table, +-3 %.
AREAS = {
    "2021-12-21-17-52-37-900": 11016, "2021-12-28-11-44-54-592": 20869, "2021-12-29-14-36-38-653": 11778,
    "2021-12-29-14-37-48-278": 14750, "2022-01-05-10-14-10-154": 18748, "2022-01-31-15-23-42-223": 19279,
    "2022-02-04-15-00-19-830": 20462, "2022-02-04-16-05-11-145": 21291, "2022-02-06-13-20-32-986": 17373,
    "2022-02-11-15-25-22-509": 20496, "2022-02-11-15-38-43-497": 5791, "2022-02-14-09-39-29-655": 12540,
}
# Website rewards of the self-supervised examples (data README), reproduced with the reference rule.
REWARDS = {"2022-02-14-09-39-29-655": 0.857, "2022-02-11-15-38-43-497": 0.783, "2021-12-29-14-36-38-653": 0.198,
           "2021-12-29-14-37-48-278": -0.371, "2022-02-11-15-25-22-509": 0.220, "2022-01-31-15-23-42-223": 0.123}


@pytest.fixture(scope="module")
def shirt():
    return load_instruction(DATA / "shirt.json")


def iou(a, b):
    return np.count_nonzero(a & b) / max(np.count_nonzero(a | b), 1)


def test_synthetic_frame_with_arm_and_speckle(shirt):
    A = warp_params(shirt, [0, 0, 0.5, np.log(0.85), np.log(0.9), 0.05], (110, 92))
    obs = synthetic_frame(shirt, A, seed=1, arm_u=215, speckle=0.4)
    truth = warp_template(shirt, A, (192, 256))
    seg = segment_observation(obs)
    assert iou(seg.mask, truth) > 0.97
    # Without depth the bright arm is taken for cloth only if it touches the garment; here it must be gone.
    assert not seg.mask[150:, 208:222].any()
    # Grey only: the arm (bright, its own component) is smaller than the garment, so it is still dropped.
    assert iou(segment(obs.gray).mask, truth) > 0.97


def test_arm_touching_garment_needs_depth(shirt):
    A = warp_params(shirt, [0, 0, 0.0, np.log(0.9), np.log(0.9), 0.0], (128, 100))
    truth = warp_template(shirt, A, (192, 256))
    arm_u = 128.0
    obs = synthetic_frame(shirt, A, seed=2, arm_u=arm_u, speckle=0.3)
    u, v = np.meshgrid(np.arange(256), np.arange(192))
    visible = truth & ~((np.abs(u - arm_u) < 9) & (v > 192 - 60))  # the arm hides the garment under it
    grey_only = segment(obs.gray)
    with_depth = segment_observation(obs)
    assert grey_only.mask[185:, 125:131].all()  # grey alone merges the arm into the garment
    assert not with_depth.mask[185:, 125:131].any()
    assert iou(with_depth.mask, visible) > 0.97 > iou(grey_only.mask, visible)


def test_segmentation_fields_and_empty():
    m = np.zeros((192, 256), bool)
    m[50:100, 60:160] = True
    m[70:80, 100:110] = False  # a hole (dark print) is filled
    m[5:7, 5:7] = True  # a speck is dropped
    seg = segmentation_from_mask(m)
    assert seg.area_px == 5000 and seg.bbox == (60, 50, 100, 50)
    assert np.allclose(seg.centroid, (109.5, 74.5))
    assert seg.contour.shape[1] == 2 and len(seg.contour) > 100
    empty = segment(np.zeros((192, 256), np.uint8))
    assert empty.empty and empty.bbox == (0, 0, 0, 0) and len(empty.contour) == 0
    with pytest.raises(ImageError, match="gray"):
        segment(np.zeros(5))


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 10_000), st.floats(0.3, 1.6))
def test_coverage_in_unit_interval(seed, scale):
    rng = np.random.default_rng(seed)
    m = np.zeros((192, 256), np.uint8)
    cv2.ellipse(m, (int(rng.integers(40, 216)), int(rng.integers(40, 152))),
                (int(60 * scale), int(40 * scale)), float(rng.uniform(0, 180)), 0, 360, 1, -1)
    seg = segmentation_from_mask(m > 0)
    c = coverage(seg, 0.8 * np.pi * 60 * 40)
    assert 0.0 <= c <= 1.0
    assert coverage(seg, 1e9) <= coverage(seg, 1e3)
    with pytest.raises(ValueError, match="flat_area_px"):
        coverage(seg, 0)


@pytest.mark.parametrize("path", BEFORE, ids=lambda p: p.name[:23])
def test_real_before_frames_cover_garment_not_mattress(path):
    obs = load_frame(path)
    seg = segment_observation(obs, REAL)
    # Checked visually once (docs/perception.md); here: a garment-sized mask, bright inside, dark outside.
    assert abs(seg.area_px / AREAS[path.name[:23]] - 1) < 0.03
    assert obs.gray[seg.mask].mean() > 150
    outside = ~cv2.dilate(seg.mask.astype(np.uint8), np.ones((7, 7), np.uint8)).astype(bool)
    outside[-REAL.exclude_bottom_rows:] = False  # the robot arms live there
    assert np.mean(obs.gray[outside] > 90) < 0.01  # almost no bright pixel left outside the mask
    # Agreement with the reference's full-resolution rule (which keeps the overlays and robot bits it sees).
    ref = full_to_net_image(segment_reference(cv2.imread(str(path))), "nearest")
    ref[-REAL.exclude_bottom_rows:] = False
    assert iou(seg.mask, ref) > 0.93


def test_overlays_removed():
    path = DATA / "2022-02-11-15-38-43-497-before-color.jpeg"  # crumpled shirt: yellow lines far from the garment
    img = cv2.imread(str(path))
    assert overlay_mask(img).mean() > 0.002  # the overlays exist ...
    seg = segment_observation(load_frame(path), REAL)
    assert not seg.mask[:, :40].any() and not seg.mask[:30].any()  # ... and never reach the mask
    assert seg.area_px < 7000


def test_placeholder_after_frame_is_empty():
    assert segment_observation(load_frame(DATA / "placeholder-after-color.jpeg"), REAL).empty


@pytest.mark.parametrize("episode", sorted(REWARDS))
def test_reference_rule_reproduces_website_rewards(episode):
    a = [segment_reference(cv2.imread(str(DATA / f"{episode}-{s}-color.jpeg"))).mean() for s in ("before", "after")]
    assert abs(np.tanh(64 * a[0] * (a[1] - a[0])) - REWARDS[episode]) < 0.006


def test_real_depth_decoded_and_sim_npz_round_trip(tmp_path, shirt):
    obs = load_frame(DATA / "2022-02-04-15-00-19-830-before-color.jpeg")
    valid = obs.depth_m > 0
    assert 0.4 < valid.mean() < 0.95 and np.all((obs.depth_m[valid] > 0.84) & (obs.depth_m[valid] < 1.26))
    sim = synthetic_frame(shirt, warp_params(shirt, [0, 0, 0, 0, 0, 0]), seed=3)
    save_frame(tmp_path / "f.npz", sim)
    back = load_frame(tmp_path / "f.npz")
    assert np.array_equal(back.gray, sim.gray) and np.allclose(back.depth_m, sim.depth_m)
    assert back.intrinsics == sim.intrinsics
    np.savez(tmp_path / "bad.npz", image=sim.gray)
    with pytest.raises(ImageError, match="needs arrays 'gray' and 'depth_m'"):
        load_frame(tmp_path / "bad.npz")


def test_the_robots_base_is_never_garment_and_a_garment_against_it_reads_as_cut():
    """The YuMi's front feet (x <= 0.135 m, |y| <= 0.2 m) show at the bottom of the sim view as bright as cloth; a
    garment lying against them merged with them. Their footprint is cut out of the mask, and touching it counts as
    touching an image edge for the heuristic's 'cut by the view'."""
    from executive.adapters.heuristic import _cut_px
    from perception.camera import world_to_pixel
    from perception.segmentation import SegmentParams, _footprint, robot_footprint_edge, segment_observation
    from perception.synthetic import observation_from_mask
    from world.types import MATTRESS_TOP_Z_M, PHOXI_T_WORLD_CAMERA, network_intrinsics

    K = network_intrinsics()
    (u0, v0), (u1, v1) = world_to_pixel(np.array([[0.30, 0.15, MATTRESS_TOP_Z_M], [0.18, -0.10, MATTRESS_TOP_Z_M]]),
                                        K, PHOXI_T_WORLD_CAMERA)
    garment = np.zeros((192, 256), bool)
    garment[int(v0):int(v1), int(u0):int(u1)] = True  # x 0.18-0.30 m, in front of the feet
    feet = _footprint(K, PHOXI_T_WORLD_CAMERA.tobytes(), SegmentParams().robot_footprint_m)  # what the view sees of it
    assert feet.any() and not (feet & garment).any()
    touching = garment.copy()
    touching[int(v1):, int(u0):int(u1)] = True  # the garment reaches down over the feet
    touching &= ~feet
    obs = observation_from_mask(touching | feet)
    seg = segment_observation(obs)
    assert not (seg.mask & feet).any() and seg.mask[int(v0):int(v1), int(u0):int(u1)].mean() > 0.98
    off = segment_observation(obs, SegmentParams(robot_footprint_m=None))
    assert (off.mask & feet).any()  # without the footprint the feet join the garment
    assert _cut_px(seg.mask) <= 2 < _cut_px(seg.mask, obs)  # no image edge, but the robot's base
    assert not robot_footprint_edge(obs, SegmentParams(robot_footprint_m=None)).any()
    alone = observation_from_mask(garment)
    assert _cut_px(segment_observation(alone).mask, alone) == 0
