"""The long fold's reach (skills.fold_reach, robot-free): which lines are long folds, which reach box their fold
plans in (the side folds' box where the fold fits it, the long band where it does not), and the x move before a long
fold that fits neither where it lies.
"""

import numpy as np
import pytest

from skills.instruction_fold import InstructionFolder


def _blank_obs():
    from world.types import PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

    K = network_intrinsics()
    return Observation(np.zeros((192, 256), np.uint8), np.zeros((192, 256), np.float32), K, PHOXI_T_WORLD_CAMERA, 0.0)


def _line_across(obs, x_m: float):
    """A fold line through world x = ``x_m`` running along world y (network px)."""
    from perception.camera import world_to_pixel
    from perception.types import FoldLine

    a, b = world_to_pixel(np.array([[x_m, 0.3, 0.04], [x_m, -0.3, 0.04]]), obs.intrinsics, obs.T_world_camera)
    return FoldLine(tuple(map(float, a)), tuple(map(float, b)))


def test_a_line_across_the_robot_is_a_long_fold_and_plans_in_the_long_band():
    from perception.camera import pixel_to_table
    from perception.types import FoldLine
    from skills.fold_reach import is_long_fold, line_x_at
    from skills.fold_actions import fold_plan_params
    from skills.instruction_fold import InstructionFoldParams
    from skills.pixels import FOLD_REACH_BOX_M, LONG_FOLD_REACH_BOX_M

    obs = _blank_obs()
    across, along = _line_across(obs, 0.40), FoldLine((128.0, 10.0), (126.0, 180.0))
    assert is_long_fold(across, obs) and not is_long_fold(along, obs)
    assert abs(line_x_at(across, obs, 0.05) - 0.40) < 2e-3
    for line, box, snap in ((across, LONG_FOLD_REACH_BOX_M, 0.0), (along, FOLD_REACH_BOX_M, 10.0), (None,
                                                                                                   FOLD_REACH_BOX_M,
                                                                                                   10.0)):
        pp = fold_plan_params(obs, line)
        xy = pixel_to_table(np.array(pp.reachable_quad), obs.intrinsics, obs.T_world_camera)[:, :2]
        assert np.allclose(sorted(set(np.round(xy[:, 0], 3))), box[0], atol=2e-3)
        assert pp.snap_px == snap
    off = fold_plan_params(obs, across, InstructionFoldParams(long_fold_reach=False))
    xy = pixel_to_table(np.array(off.reachable_quad), obs.intrinsics, obs.T_world_camera)[:, :2]
    assert np.allclose(sorted(set(np.round(xy[:, 0], 3))), FOLD_REACH_BOX_M[0], atol=2e-3)


def _rect_seg(obs, x0: float, x1: float, y: float = 0.1):
    """The segmentation of a garment covering world x0..x1, -y..y on the mattress."""
    import cv2

    from perception.camera import world_to_pixel
    from perception.segmentation import segmentation_from_mask

    P = world_to_pixel(np.array([[x0, y, 0.04], [x1, y, 0.04], [x1, -y, 0.04], [x0, -y, 0.04]]), obs.intrinsics,
                       obs.T_world_camera)
    mask = np.zeros((192, 256), np.uint8)
    cv2.fillPoly(mask, [np.round(P).astype(np.int32)], 1)
    return segmentation_from_mask(mask.astype(bool))


def test_a_long_fold_moves_the_garment_to_the_band_middle_or_only_when_it_does_not_fit():
    from perception.types import FoldLine
    from skills.instruction_fold import InstructionFoldParams

    obs = _blank_obs()
    folder = InstructionFolder()
    towel = _rect_seg(obs, 0.28, 0.58)  # 0.30 m deep, half fold at 0.43 m: [0.28, 0.58] fits [0.15, 0.60]
    assert folder.long_fold_shift_m(_line_across(obs, 0.43), towel, obs) == 0.0
    near = _rect_seg(obs, 0.35, 0.65)  # half fold at 0.50 m: the far edge at 0.65 m is beyond 0.60 m
    assert folder.long_fold_shift_m(_line_across(obs, 0.50), near, obs) == pytest.approx(0.45 - 0.50, abs=6e-3)
    shirt = _rect_seg(obs, 0.16, 0.66)  # 0.50 m deep: fits nowhere, its line goes to the band's middle
    assert folder.long_fold_shift_m(_line_across(obs, 0.41), shirt, obs) == pytest.approx(0.375 - 0.41, abs=6e-3)
    assert folder.long_fold_shift_m(_line_across(obs, 0.39), _rect_seg(obs, 0.14, 0.64), obs) == 0.0  # within 2 cm
    far = _rect_seg(obs, 0.30, 0.80)
    assert folder.long_fold_shift_m(_line_across(obs, 0.55), far, obs) == pytest.approx(-0.10)  # at most 10 cm
    assert folder.long_fold_shift_m(FoldLine((128.0, 10.0), (126.0, 180.0)), shirt, obs) == 0.0  # a side fold
    off = InstructionFolder(InstructionFoldParams(long_fold_line_x_m=None))
    assert off.long_fold_shift_m(_line_across(obs, 0.41), shirt, obs) == 0.0
    # long_fold_move_only_unfit=false moves every long fold's line to the band's middle, fitting or not
    always = InstructionFolder(InstructionFoldParams(long_fold_move_only_unfit=False))
    assert always.long_fold_shift_m(_line_across(obs, 0.43), towel, obs) == pytest.approx(-0.055, abs=6e-3)
    assert InstructionFolder().long_fold_shift_m(_line_across(obs, 0.43), towel, obs) == 0.0  # the default


def test_a_long_fold_that_fits_the_side_folds_band_plans_there_as_before():
    from perception.camera import pixel_to_table
    from skills.fold_actions import fold_plan_params
    from skills.instruction_fold import InstructionFoldParams
    from skills.pixels import FOLD_REACH_BOX_M, LONG_FOLD_REACH_BOX_M

    obs = _blank_obs()
    x_band = lambda pp: sorted(set(np.round(pixel_to_table(np.array(pp.reachable_quad), obs.intrinsics,  # noqa: E731
                                                           obs.T_world_camera)[:, 0], 3)))
    towel, shirt = _rect_seg(obs, 0.25, 0.55), _rect_seg(obs, 0.15, 0.65)
    assert np.allclose(x_band(fold_plan_params(obs, _line_across(obs, 0.40), seg=towel)), FOLD_REACH_BOX_M[0],
                       atol=2e-3)  # [0.25, 0.55] fits 0.22-0.57
    far_towel = _rect_seg(obs, 0.32, 0.62)  # its far edge beyond 0.57 m
    for seg, line_x in ((shirt, 0.40), (far_towel, 0.47)):
        pp = fold_plan_params(obs, _line_across(obs, line_x), seg=seg)
        assert np.allclose(x_band(pp), LONG_FOLD_REACH_BOX_M[0], atol=2e-3) and pp.snap_px == 0.0
    everywhere = fold_plan_params(obs, _line_across(obs, 0.40), InstructionFoldParams(long_fold_reach_only_unfit=False),
                                  seg=towel)
    assert np.allclose(x_band(everywhere), LONG_FOLD_REACH_BOX_M[0], atol=2e-3)


def test_the_long_bands_x_extent_is_a_param_for_the_quad_and_the_move():
    from perception.camera import pixel_to_table
    from skills.fold_actions import fold_plan_params
    from skills.instruction_fold import InstructionFoldParams
    from skills.pixels import LONG_FOLD_REACH_BOX_M

    obs = _blank_obs()
    assert InstructionFoldParams().long_fold_band_x_m == LONG_FOLD_REACH_BOX_M[0]  # the default: the measured band
    wide = InstructionFoldParams(long_fold_band_x_m=(0.15, 0.64))
    pp = fold_plan_params(obs, _line_across(obs, 0.40), wide)
    xy = pixel_to_table(np.array(pp.reachable_quad), obs.intrinsics, obs.T_world_camera)[:, :2]
    assert np.allclose(sorted(set(np.round(xy[:, 0], 3))), (0.15, 0.64), atol=2e-3)
    assert np.allclose(sorted(set(np.round(xy[:, 1], 3))), LONG_FOLD_REACH_BOX_M[1], atol=2e-3)
    # a 0.46 m strip (line at its middle, x 0.45 m) fits [0.15, 0.64]: moved only until its far edge is at 0.64 m;
    # the default band (0.45 m) it fits nowhere, so its line goes to the band's middle, 0.375 m
    strip = _rect_seg(obs, 0.22, 0.68)
    assert InstructionFolder(wide).long_fold_shift_m(_line_across(obs, 0.45), strip, obs) == pytest.approx(
        -0.04, abs=6e-3)
    assert InstructionFolder().long_fold_shift_m(_line_across(obs, 0.45), strip, obs) == pytest.approx(
        0.375 - 0.45, abs=6e-3)
