"""Gaussian targets, the weight table, the training reward and pose-consistent augmentation."""

import math

import cv2
import numpy as np
import pytest
import torch

from models.action import PRIMITIVES, Primitive
from models.augment import AugmentParams, augment
from models.config import get_config
from models.dataset import ActionRecord
from models.targets import gaussian_maps, gt_heatmaps, map_targets, training_reward
from models.trainset import record_sample

torch.set_num_threads(1)
H, W, R = 96, 128, 20


def _peak(maps: torch.Tensor) -> tuple[int, int, int]:  # (R, H, W) -> (h, v, u)
    return tuple(int(i) for i in np.unravel_index(int(maps.argmax()), maps.shape))


def test_gaussian_peaks_under_the_pose_with_reference_widths():
    g = gaussian_maps(torch.tensor([[40.0, 30.0, 2 * math.pi * 7 / 20]]), R, H, W)[0]
    assert _peak(g) == (7, 30, 40) and float(g.max()) == pytest.approx(1.0)
    assert float(g[8, 30, 40]) == pytest.approx(math.exp(-(math.pi / 10) ** 2 / (2 * 0.3 ** 2)), rel=1e-4)  # 0.58
    assert float(g[7, 30, 43]) == pytest.approx(math.exp(-0.5), rel=1e-4)  # one sigma = 3 px
    wrapped = gaussian_maps(torch.tensor([[40.0, 30.0, 2 * math.pi - 0.01]]), R, H, W)[0]
    assert _peak(wrapped)[0] == 0  # angular distance is circular


def test_map_targets_follow_the_weight_table():
    prim = torch.tensor([PRIMITIVES.index(Primitive.FLING), PRIMITIVES.index(Primitive.PICK_AND_PLACE)])
    b = 2 * math.pi / 20
    poses = torch.tensor([[[20.0, 20.0, 0.0], [100.0, 60.0, 3 * b]], [[30.0, 40.0, 6 * b], [90.0, 50.0, 9 * b]]])
    g1, g2 = gt_heatmaps(prim, poses, R, H, W)
    t = map_targets(prim, torch.tensor([False, True]), torch.tensor([0.6, 0.8]), g1, g2)
    fling_t, fling_w = t["fling"]
    assert float(fling_t[0].max()) == pytest.approx(0.3, rel=1e-3)  # mean of two Gaussians x reward
    assert float(fling_t[1].max()) == 0.0  # a pick-and-place sample teaches the fling map "zero"
    w = fling_w * 1  # normalised by the batch mean; ratios are what the table fixes
    assert float(w[0].max() / w[0].min()) == pytest.approx(0.52 / 0.04, rel=1e-2)  # peak 0.5 of (0.04, 1)
    assert float(w[1].max() / w[1].min()) == pytest.approx(1.0)  # human pnp: fling map constant 0.5
    pick_t, _ = t["pick"]
    assert _peak(pick_t[1]) == (6, 40, 30) and float(pick_t[1].max()) == pytest.approx(0.8, rel=1e-3)
    assert float(t["place"][0][1].max()) == pytest.approx(0.8, rel=1e-3)
    assert float(t["f2f_sleeve"][0].abs().max()) == 0.0


def test_training_reward():
    assert training_reward(Primitive.FLING, True, None, True) == 0.8
    assert training_reward(Primitive.DONE, True, None, True) == 0.0
    assert training_reward(Primitive.FLING, False, -0.4, True) == 0.0
    assert training_reward(Primitive.FLING, False, 0.6, True) == 0.6
    assert training_reward(Primitive.PICK_AND_PLACE, True, None, False) == 0.0  # a pose left the image


def _marked_image(poses):
    """Depth channel marks each pose: a bright dot (value 255 / 200) and a 14 px line (100) in its push direction."""
    depth = np.zeros((H, W), np.uint8)
    for (u, v, th), val in zip(poses, (255, 200)):
        end = (int(round(u + 14 * math.sin(th))), int(round(v - 14 * math.cos(th))))
        cv2.line(depth, (int(u), int(v)), end, 100, 2)
        cv2.circle(depth, (int(u), int(v)), 2, val, -1)
    return np.dstack([np.full((H, W), 60, np.uint8), depth])


def _find_marker(depth, val, pose_uv):
    ys, xs = np.nonzero(np.abs(depth.astype(int) - val) < 20)
    near = (xs - pose_uv[0]) ** 2 + (ys - pose_uv[1]) ** 2 < 36
    return xs[near].mean(), ys[near].mean()


@pytest.mark.parametrize("seed", range(12))
def test_augmentation_keeps_poses_on_their_image_features(seed):
    poses = np.array([[40.0, 30.0, 0.5], [90.0, 60.0, 4.0]])
    img = _marked_image(poses)
    out, new = augment(img, poses, Primitive.PICK_AND_PLACE, np.random.default_rng(seed))
    for (u, v, th), val in zip(new, (255, 200)):
        cu, cv = _find_marker(out[..., 1], val, (u, v))
        assert abs(cu - u) < 1.5 and abs(cv - v) < 1.5
        # the line starts at the dot and points along theta (on screen: (sin th, -cos th))
        ys, xs = np.nonzero(np.abs(out[..., 1].astype(int) - 100) < 25)
        sel = ((xs - u) ** 2 + (ys - v) ** 2 > 16) & ((xs - u) ** 2 + (ys - v) ** 2 < 15 ** 2 * 1.2 ** 2)
        ang = math.atan2(xs[sel].mean() - u, -(ys[sel].mean() - v))
        assert abs((ang - th + math.pi) % (2 * math.pi) - math.pi) < 0.25


def test_augmentation_colour_only_on_grey_and_fling_swap():
    img = _marked_image(np.array([[40.0, 30.0, 0.5], [90.0, 60.0, 4.0]]))
    no_geom = AugmentParams(p_flip_ud=0, p_flip_lr=0, translate_frac=0, rotate_rad=0, scale=(1, 1), p_fling_swap=1)
    out, new = augment(img, np.array([[40.0, 30.0, 0.5], [90.0, 60.0, 4.0]]), Primitive.FLING,
                       np.random.default_rng(0), no_geom)
    assert np.array_equal(out[..., 1], img[..., 1]) and not np.array_equal(out[..., 0], img[..., 0])
    assert new[0].tolist() == pytest.approx([90.0, 60.0, 4.0]) and new[1].tolist() == pytest.approx([40, 30, 0.5])


@pytest.mark.parametrize("seed", range(6))
def test_target_peak_sits_under_the_augmented_marker(seed):
    """Whole pipeline: record -> augmented sample -> Gaussian target; the peak is on the moved image feature."""
    poses = ((40.0, 30.0, 0.5), (90.0, 60.0, 4.0))
    img = _marked_image(np.array(poses))
    depth_m = np.where(img[..., 1] > 0, 1.25 - 0.4 * img[..., 1] / 255.0, 0).astype(np.float32)
    rec = ActionRecord(Primitive.PICK_AND_PLACE, poses, None, "annotated", img[..., 0], depth_m)
    s = record_sample(rec, get_config("cpu", image_height=H, image_width=W), np.random.default_rng(seed))
    t = map_targets(s["primitive"][None], s["annotated"][None], s["reward"][None],
                    *gt_heatmaps(s["primitive"][None], s["poses"][None], R, H, W))
    depth = np.rint(s["image"][1].numpy() * 255).astype(int)
    for name, val, pose in (("pick", 255, s["poses"][0]), ("place", 200, s["poses"][1])):
        if float(s["reward"]) == 0:
            continue  # pose left the image: no target
        h, v, u = _peak(t[name][0][0])
        cu, cv = _find_marker(depth, val, (float(pose[0]), float(pose[1])))
        assert abs(u - cu) <= 1.5 and abs(v - cv) <= 1.5
        assert h == int(round(float(pose[2]) / (2 * math.pi / 20))) % 20


def test_reference_collection_reward():
    from models.targets import coverage_reward
    assert coverage_reward(0.20, 0.25) == pytest.approx(math.tanh(0.64))  # ~0.565 (facts: 0.20 -> 0.25 gives 0.568)
    assert coverage_reward(0.25, 0.20) < 0 and coverage_reward(0.2, 0.2) == 0.0
