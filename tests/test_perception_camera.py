"""Camera geometry: crop/resize mapping both ways, the angle convention, pixel <-> world with invalid depth."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from perception import camera as cam
from world.types import (MATTRESS_TOP_Z_M, NET_CROP_COLS, NET_CROP_ROWS, PHOXI_FULL, PHOXI_T_WORLD_CAMERA,
                         network_intrinsics)

K_NET = network_intrinsics()
T = PHOXI_T_WORLD_CAMERA
angles = st.floats(0, 2 * np.pi, exclude_max=True)


@given(st.floats(-50, 1100), st.floats(-50, 800))
def test_full_net_points_round_trip(u, v):
    p = np.array([[u, v]])
    assert np.allclose(cam.net_to_full_points(cam.full_to_net_points(p)), p, atol=1e-9)


def test_crop_corners_map_to_net_corners():
    # Pixel centres of the crop's first and last pixel map to the net view's first and last pixel centre.
    c0, c1 = NET_CROP_COLS
    r0, r1 = NET_CROP_ROWS
    edges = cam.full_to_net_points(np.array([[c0 - 0.5, r0 - 0.5], [c1 - 0.5, r1 - 0.5]]))
    assert np.allclose(edges, [[-0.5, -0.5], [255.5, 191.5]])
    A = cam.full_to_net_affine()
    p = np.array([[300.0, 200.0], [900.0, 600.0]])
    assert np.allclose(p @ A[:2, :2].T + A[:2, 2], cam.full_to_net_points(p))


def test_network_intrinsics_agree_with_crop_mapping():
    # Projecting with the full intrinsics and mapping through the crop equals projecting with the net intrinsics.
    pts = np.array([[0.3, 0.1, 0.05], [0.6, -0.2, 0.04], [0.2, 0.3, 0.1]])
    full = cam.world_to_pixel(pts, PHOXI_FULL, T)
    net = cam.world_to_pixel(pts, K_NET, T)
    assert np.allclose(cam.full_to_net_points(full), net, atol=1e-9)


def test_full_net_images_both_ways():
    full = np.zeros((772, 1032), np.uint8)
    full[200:400, 300:700] = 255
    net = cam.full_to_net_image(full)
    assert net.shape == (192, 256)
    ys, xs = np.nonzero(net > 127)
    lo = cam.full_to_net_points(np.array([300 - 0.5, 200 - 0.5]))
    hi = cam.full_to_net_points(np.array([700 - 0.5, 400 - 0.5]))
    assert abs(xs.min() - lo[0]) < 1.0 and abs(xs.max() + 1 - hi[0]) < 1.0
    assert abs(ys.min() - lo[1]) < 1.0 and abs(ys.max() + 1 - hi[1]) < 1.0
    back = cam.net_to_full_image(net > 127)
    assert back.shape == (772, 1032) and back.dtype == bool
    inter = np.count_nonzero(back & (full > 0))
    assert inter / np.count_nonzero(back | (full > 0)) > 0.97
    assert not back[:, :NET_CROP_COLS[0]].any() and not back[NET_CROP_ROWS[1]:].any()
    with pytest.raises(ValueError, match="valid: area, nearest, linear"):
        cam.full_to_net_image(full, "cubic")


@given(angles)
def test_angle_direction_round_trip(theta):
    d = cam.image_angle_to_direction(theta)
    assert np.isclose(np.linalg.norm(d), 1.0)
    back = cam.direction_to_image_angle(d)
    assert np.isclose(np.angle(np.exp(1j * (back - theta))), 0.0, atol=1e-9)
    assert np.isclose(np.angle(np.exp(1j * (cam.net_to_full_angle(cam.full_to_net_angle(theta)) - theta))), 0,
                      atol=1e-9)


def test_angle_convention_examples():
    # 0 = image up, pi/2 = image right (clockwise on screen).
    assert np.allclose(cam.image_angle_to_direction([0, np.pi / 2]), [[0, -1], [1, 0]], atol=1e-12)
    assert np.isclose(cam.direction_to_image_angle([0.0, 1.0]), np.pi)
    # With the reference camera image-up is ~ world +x (yaw 0) and image-right ~ world -y (yaw -pi/2).
    uv = np.array([[128.0, 96.0]])
    assert abs(cam.image_angle_to_world_yaw(uv, 0.0, K_NET, T)[0]) < 0.05
    assert abs(cam.image_angle_to_world_yaw(uv, np.pi / 2, K_NET, T)[0] + np.pi / 2) < 0.05


@settings(max_examples=30)
@given(angles, st.floats(20, 236), st.floats(20, 172))
def test_world_yaw_image_angle_round_trip(theta, u, v):
    uv = np.array([[u, v]])
    yaw = cam.image_angle_to_world_yaw(uv, theta, K_NET, T)
    xy = cam.pixel_to_table(uv, K_NET, T)[:, :2]
    back = cam.world_yaw_to_image_angle(xy, yaw, K_NET, T)
    assert np.isclose(np.angle(np.exp(1j * (back[0] - theta))), 0, atol=2e-3)


def test_pixel_to_world_uses_valid_depth_and_falls_back():
    uv = np.array([[100.0, 80.0], [150.0, 120.0], [10.0, 10.0]])
    table = cam.pixel_to_table(uv, K_NET, T, z_m=0.10)
    # Depth image of the plane z = 0.10 with speckle (zeros) and a NaN; the last pixel's window is all invalid.
    from perception.synthetic import plane_depth
    depth = plane_depth(0.10, K_NET, T).astype(np.float32)
    rng = np.random.default_rng(0)
    depth[rng.random(depth.shape) < 0.5] = 0.0
    depth[0:20, 0:20] = 0.0
    depth[80, 100] = np.nan
    pts, used = cam.pixel_to_world(uv, depth, K_NET, T)
    assert used.tolist() == [True, True, False]
    assert np.allclose(pts[:2], table[:2], atol=2e-3)
    assert np.isclose(pts[2, 2], MATTRESS_TOP_Z_M)  # fallback: the mattress plane
    pts, used = cam.pixel_to_world(uv, None, K_NET, T)
    assert not used.any() and np.allclose(pts[:, 2], MATTRESS_TOP_Z_M)
    assert np.isnan(cam.pixel_to_world_with_depth(uv[:1], [0.0], K_NET, T)).all()
