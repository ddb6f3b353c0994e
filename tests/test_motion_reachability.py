"""Reachability masks: shape, non-empty for every angle, mirror-symmetric between the arms, builder = cache, PNG CLI."""

from __future__ import annotations

import numpy as np
import pytest

from perception.camera import (N_ROTATIONS, angle_to_rotation_index, image_angle_to_world_yaw, pixel_to_table,
                               rotation_index_to_angle, world_to_pixel, world_yaw_to_image_angle)
from skills.motion import planner_for
from skills.motion import reachability as R
from world.types import MATTRESS_TOP_Z_M, NET_H, NET_W, PHOXI_T_WORLD_CAMERA, network_intrinsics


@pytest.fixture(scope="module")
def mp():
    return planner_for()


@pytest.fixture(scope="module")
def masks(mp):
    return R.load_or_build(mp)


def test_committed_masks_match_the_current_description(mp):
    key = R.cache_key(mp, R.MaskParams())
    assert (R.DATA_DIR / f"reachability_{key}.npz").exists(), \
        "stale committed masks: run python -m skills.motion.reachability --rebuild --save-default"


def test_shape_and_every_angle_non_empty(masks):
    assert masks.shape == (2, N_ROTATIONS, NET_H, NET_W) and masks.dtype == bool
    counts = masks.reshape(2, N_ROTATIONS, -1).sum(axis=2)
    assert counts.min() >= 150, counts  # BiMaMa samples 150 poses per masked map
    assert masks.mean() < 0.9  # and not everything: the far side of the table is out of reach


def _mirror_disagreement(masks, h):
    K, T = network_intrinsics(), PHOXI_T_WORLD_CAMERA
    v, u = np.mgrid[0:NET_H, 0:NET_W]
    uv = np.c_[u.ravel(), v.ravel()].astype(float)
    p = pixel_to_table(uv, K, T)
    yaw = image_angle_to_world_yaw(uv, rotation_index_to_angle(h), K, T)
    pm = p * [1.0, -1.0, 1.0]
    uv_m = np.rint(world_to_pixel(pm, K, T)).astype(int)
    h_m = angle_to_rotation_index(world_yaw_to_image_angle(pm[:, :2], -yaw, K, T, MATTRESS_TOP_Z_M))
    inside = (uv_m[:, 0] >= 0) & (uv_m[:, 0] < NET_W) & (uv_m[:, 1] >= 0) & (uv_m[:, 1] < NET_H)
    right = masks[1, h].ravel()[inside]
    left_m = masks[0, h_m[inside], uv_m[inside, 1], uv_m[inside, 0]]
    return np.count_nonzero(right != left_m) / max(np.count_nonzero(right), 1)


@pytest.mark.parametrize("h", range(0, N_ROTATIONS, 3))
def test_masks_are_mirror_symmetric(masks, h):
    assert _mirror_disagreement(masks, h) < 0.05


def test_the_builder_reproduces_the_cached_mask(mp, masks):
    fresh = R.build_masks(mp, rotations=(7,), arms=("right",))
    assert np.count_nonzero(fresh[1, 7] != masks[1, 7]) <= 0.01 * np.count_nonzero(masks[1, 7])
    assert not fresh[0].any()


def test_cache_key_depends_on_urdf_and_calibration(mp, tmp_path):
    class Fake:
        urdf, collisions_path = mp.urdf, mp.collisions_path

    base = R.cache_key(Fake, R.MaskParams())
    changed = tmp_path / "yumi.urdf"
    changed.write_bytes(mp.urdf.read_bytes() + b"\n")
    Fake.urdf = changed
    assert R.cache_key(Fake, R.MaskParams()) != base
    Fake.urdf = mp.urdf
    T = PHOXI_T_WORLD_CAMERA.copy()
    T[0, 3] += 0.01
    assert R.cache_key(Fake, R.MaskParams(), T_world_camera=T) != base
    assert R.cache_key(Fake, R.MaskParams(z_m=0.05)) != base


def test_cli_renders_png(tmp_path, capsys):
    import cv2

    out = tmp_path / "masks.png"
    assert R.main(["--out", str(out)]) == 0
    img = cv2.imread(str(out))
    assert img is not None and img.shape[0] > NET_H and img.shape[1] > NET_W
    assert "reachable fraction" in capsys.readouterr().out


def test_cli_bad_output_path_exits_nonzero(tmp_path, capsys):
    assert R.main(["--out", str(tmp_path / "missing" / "dir" / "masks.png")]) != 0
    assert "error" in capsys.readouterr().err
