"""The on-mask check of issue #7 (fling poses on the garment) and the collector's scene mix."""

import numpy as np
import pytest
import torch

from models.action import Action, PixelPose, Primitive
from models.mask_check import label_distance, on_mask, sample_share, small_grid

torch.set_num_threads(1)


def test_sample_share_counts_the_sampling_law_on_the_mask():
    vm = np.zeros((20, 4, 4), np.float32)
    vm[3, 1, 1] = 1.0  # on the mask
    vm[5, 3, 3] = 1.0  # off the mask
    mask = np.zeros((4, 4), bool)
    mask[:2, :2] = True
    reach = np.ones((4, 4), bool)
    assert sample_share(vm, reach, mask) == pytest.approx(0.5)
    reach[3, 3] = False  # the off-mask peak is unreachable: it can never be drawn
    assert sample_share(vm, reach, mask) == pytest.approx(1.0)
    assert sample_share(np.zeros_like(vm), reach, mask) == 0.0


def test_small_grid_samples_pixel_centres():
    full = np.zeros((2, 8, 8), bool)
    full[:, 4:, :] = True
    small = small_grid(full, 4, 4)
    assert small.shape == (2, 4, 4) and small[:, 2:].all() and not small[:, :2].any()


def test_label_distance_matches_either_way_round_and_on_mask():
    a = Action(Primitive.FLING, PixelPose(10, 20, 0), PixelPose(50, 20, 10), 1.0)
    assert label_distance(a, [(50, 20, 0), (10, 20, 0)]) == 0.0
    assert label_distance(a, [(13, 24, 0), (50, 20, 0)]) == pytest.approx(2.5)
    mask = np.zeros((30, 60), bool)
    mask[15:25, 5:15] = True
    assert on_mask(a.pose1, mask) and not on_mask(a.pose2, mask)


def test_parse_mix_builds_the_cycle_and_rejects_bad_entries():
    from models.collect import SCENE_MIX, main, parse_mix, scene_kind

    mix = parse_mix("crumpled=2,chain=1")
    assert mix == ("crumpled", "crumpled", "chain")
    assert [scene_kind(i, mix) for i in range(4)] == ["crumpled", "crumpled", "chain", "crumpled"]
    assert scene_kind(8) == SCENE_MIX[8] == "flat"  # the default cycle is unchanged
    for bad in ("crumpled=x", "sock=2", "crumpled=0"):
        with pytest.raises(ValueError, match="--mix"):
            parse_mix(bad)
    assert main(["--scenes", "2", "--out", "/tmp/x", "--mix", "sock=1"]) == 2
