"""Template registration (PSO over a 2D affine): recovery of known warps, IoU on real frames, alternative choice."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from perception.frames import load_frame
from perception.instructions import load_instruction
from perception.registration import RegisterParams, choose_alternative, register, warp_template, warped_iou
from perception.segmentation import SegmentParams, segment_observation, segmentation_from_mask
from perception.synthetic import warp_params

SF = Path(__file__).parent / "data" / "speedfolding"
SHIRT = load_instruction(SF / "shirt.json")
TOWEL = load_instruction(SF / "towel.json")


def max_error_px(A_true, reg, instruction=SHIRT):
    """Largest displacement (network px) between true and recovered positions of the template's pixels that are
    in view (what is cut off by the image edge cannot be registered)."""
    ys, xs = np.nonzero(instruction.template[::6, ::6])
    p = np.c_[xs * 6, ys * 6].astype(float)
    true = p @ A_true[:2, :2].T + A_true[:2, 2]
    seen = (true[:, 0] >= 0) & (true[:, 0] < 256) & (true[:, 1] >= 0) & (true[:, 1] < 192)
    return float(np.abs(true[seen] - reg.apply(p[seen])).max())


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(rot=st.floats(-np.pi, np.pi), sx=st.floats(0.8, 1.15), sy=st.floats(0.8, 1.15), shear=st.floats(-0.15, 0.15),
       cu=st.floats(105, 150), cv=st.floats(85, 105), seed=st.integers(0, 1000))
def test_recovers_known_affine_within_2px(rot, sx, sy, shear, cu, cv, seed):
    A = warp_params(SHIRT, [0, 0, rot, np.log(sx), np.log(sy), shear], (cu, cv))
    seg = segmentation_from_mask(warp_template(SHIRT, A, (192, 256)))
    reg = register(seg, SHIRT, RegisterParams(seed=seed))
    assert reg.iou > 0.97
    assert max_error_px(A, reg) <= 2.0


def test_garment_partly_out_of_view():
    A = warp_params(SHIRT, [0, 0, 0.3, 0.0, 0.0, 0.0], (128, 40))  # the collar is cut off by the top edge
    seg = segmentation_from_mask(warp_template(SHIRT, A, (192, 256)))
    reg = register(seg, SHIRT)
    assert reg.iou > 0.97 and max_error_px(A, reg) <= 2.0


def test_symmetric_towel_matches_mask():
    A = warp_params(TOWEL, [0, 0, 0.7, np.log(0.9), np.log(1.05), 0.0], (120, 100))
    mask = warp_template(TOWEL, A, (192, 256))
    reg = register(segmentation_from_mask(mask), TOWEL)
    assert reg.iou > 0.97  # 180-degree symmetric: compare masks, not parameters
    assert np.isclose(reg.iou, warped_iou(mask, TOWEL, reg.transform))


def test_seeded_and_similarity_mode():
    A = warp_params(SHIRT, [0, 0, -1.0, np.log(0.9), np.log(0.9), 0.0], (128, 96))
    seg = segmentation_from_mask(warp_template(SHIRT, A, (192, 256)))
    a, b = register(seg, SHIRT, RegisterParams(seed=3)), register(seg, SHIRT, RegisterParams(seed=3))
    assert np.array_equal(a.transform, b.transform) and a.iou == b.iou
    sim = register(seg, SHIRT, RegisterParams(seed=3, affine=False))
    tx, ty, rot, lsx, lsy, shear = sim.params
    assert lsx == lsy and shear == 0.0
    assert sim.iou > 0.97 and max_error_px(A, sim) <= 2.0


def test_empty_mask():
    reg = register(segmentation_from_mask(np.zeros((192, 256), bool)), SHIRT)
    assert reg.iou == 0.0 and np.allclose(reg.transform, SHIRT.T_net_template)


@pytest.mark.parametrize("episode, min_iou", [("2022-02-04-15-00-19-830", 0.95), ("2022-02-11-15-25-22-509", 0.9),
                                              ("2022-02-04-16-05-11-145", 0.9), ("2021-12-28-11-44-54-592", 0.8)])
def test_real_smoothed_frames(episode, min_iou):
    seg = segment_observation(load_frame(SF / f"{episode}-before-color.jpeg"), SegmentParams(exclude_bottom_rows=8))
    reg = register(seg, SHIRT)
    assert reg.iou > min_iou


@pytest.mark.parametrize("rot, expected", [(0.0, 0), (np.pi / 2, 1), (-np.pi / 2, 0)])
def test_alternative_whose_first_line_is_closest_to_the_robot(rot, expected):
    # Nominal pose: both first lines are vertical and tie -> file order. Rotated clockwise by 90 deg, the x = 629
    # line (alternative 1) comes to lie below the centre, i.e. nearer the robot.
    A = warp_params(SHIRT, [0, 0, rot, np.log(0.8), np.log(0.8), 0.0], (128, 96))
    seg = segmentation_from_mask(warp_template(SHIRT, A, (192, 256)))
    idx, alt = choose_alternative(SHIRT, register(seg, SHIRT))
    assert idx == expected
    assert alt.lines == tuple(ln.transformed(register(seg, SHIRT).transform)
                              for ln in SHIRT.alternatives[expected].lines)
