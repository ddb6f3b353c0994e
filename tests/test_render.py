"""The numpy rasteriser: coverage, perspective-correct depth, occlusion, layers, capsules, boxes, noise."""

import numpy as np
import pytest

import world.render_raster as render_raster
from perception.camera import pixel_to_world_with_depth, pixel_rays_world, world_to_pixel
from world.render import (ID_CLOTH, ID_MATTRESS, ID_NONE, ID_ROBOT, Box, Capsule, Noise, Renderer, TriMesh,
                          render_overhead)
from world.types import MATTRESS_TOP_Z_M, PHOXI_T_WORLD_CAMERA, network_intrinsics

K = network_intrinsics()
T = PHOXI_T_WORLD_CAMERA


def grid_mesh(x0, x1, y0, y1, z, n=11, albedo=0.85, obj_id=ID_CLOTH):
    """A flat n x n grid of nodes on [x0, x1] x [y0, y1] at height z (a function of x, y or a number)."""
    xs, ys = np.meshgrid(np.linspace(x0, x1, n), np.linspace(y0, y1, n))
    zs = z(xs, ys) if callable(z) else np.full_like(xs, z)
    nodes = np.c_[xs.ravel(), ys.ravel(), zs.ravel()]
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1))
    a = (j * n + i).ravel()
    tris = np.vstack([np.c_[a, a + 1, a + n], np.c_[a + 1, a + n + 1, a + n]])
    return TriMesh(nodes, tris, albedo, obj_id)


def shoelace(poly):
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))


def test_flat_square_pixel_area_matches_projection():
    x0, x1, y0, y1, z = 0.30, 0.50, -0.10, 0.10, 0.10
    frame = render_overhead([grid_mesh(x0, x1, y0, y1, z)])
    corners = np.array([[x0, y0, z], [x1, y0, z], [x1, y1, z], [x0, y1, z]])
    uv = world_to_pixel(corners, K, T)
    area, perimeter = shoelace(uv), np.linalg.norm(uv - np.roll(uv, 1, axis=0), axis=1).sum()
    count = int((frame.ids == ID_CLOTH).sum())
    assert abs(count - area) < 0.5 * perimeter, (count, area)
    assert count > 3000  # about 62 x 62 pixels: not a degenerate test


def test_flat_square_depth_deprojects_onto_its_plane():
    z = 0.10
    frame = render_overhead([grid_mesh(0.30, 0.50, -0.10, 0.10, z)])
    v, u = np.nonzero(frame.ids == ID_CLOTH)
    p = pixel_to_world_with_depth(np.c_[u, v], frame.depth_m[v, u], K, T)
    assert np.abs(p[:, 2] - z).max() < 1e-5  # float32 depth
    centre_uv = np.rint(world_to_pixel(np.array([[0.40, 0.0, z]]), K, T)[0]).astype(int)
    assert frame.ids[centre_uv[1], centre_uv[0]] == ID_CLOTH


def test_tilted_mesh_depth_is_perspective_correct():
    # A plane z = 0.08 + 0.5 (x - 0.3) made of big triangles: screen-space-linear depth would be off by millimetres.
    mesh = grid_mesh(0.25, 0.55, -0.15, 0.15, lambda x, y: 0.08 + 0.5 * (x - 0.3), n=2)
    frame = render_overhead([mesh])
    v, u = np.nonzero(frame.ids == ID_CLOTH)
    o, d = pixel_rays_world(np.c_[u, v], K, T)
    # ray-plane intersection, then optical-axis depth
    nrm = np.array([-0.5, 0.0, 1.0])
    s = (0.08 - 0.5 * 0.3 - o @ nrm) / (d @ nrm)
    depth_true = s * (d @ T[:3, 2])
    assert np.abs(frame.depth_m[v, u] - depth_true).max() < 2e-6


def test_empty_scene_is_the_dark_mattress_plane():
    frame = render_overhead()
    assert (frame.ids == ID_MATTRESS).all()
    vv, uu = np.mgrid[0:K.height, 0:K.width]
    p = pixel_to_world_with_depth(np.c_[uu.ravel(), vv.ravel()], frame.depth_m.ravel(), K, T)
    assert np.abs(p[:, 2] - MATTRESS_TOP_Z_M).max() < 1e-5
    assert frame.gray.max() < 90 and frame.gray.dtype == np.uint8 and frame.depth_m.dtype == np.float32


def test_bright_cloth_and_dark_mattress_separate_at_90():
    frame = render_overhead([grid_mesh(0.30, 0.50, -0.10, 0.10, MATTRESS_TOP_Z_M + 0.005)])
    cloth = frame.ids == ID_CLOTH
    assert frame.gray[cloth].min() >= 200
    assert np.array_equal(frame.gray > 90, cloth)


@pytest.mark.parametrize("order", [0, 1])
def test_nearer_surface_wins_regardless_of_order(order):
    low = grid_mesh(0.30, 0.50, -0.10, 0.10, 0.10, albedo=0.3, obj_id=5)
    high = grid_mesh(0.35, 0.45, -0.05, 0.05, 0.20, albedo=0.9, obj_id=6)
    frame = render_overhead([low, high] if order == 0 else [high, low])
    centre = np.rint(world_to_pixel(np.array([[0.40, 0.0, 0.20]]), K, T)[0]).astype(int)
    assert frame.ids[centre[1], centre[0]] == 6
    v, u = np.nonzero(frame.ids == 6)
    p = pixel_to_world_with_depth(np.c_[u, v], frame.depth_m[v, u], K, T)
    assert np.abs(p[:, 2] - 0.20).max() < 1e-5
    assert (frame.ids == 5).sum() > 1000  # the low square still shows around the high one


def test_two_overlapping_layers_are_counted_once():
    # A towel folded in half: the top half lies 3 mm above the bottom half, with the same footprint.
    flat = grid_mesh(0.30, 0.50, -0.10, 0.10, MATTRESS_TOP_Z_M + 0.002)
    bottom = grid_mesh(0.30, 0.40, -0.10, 0.10, MATTRESS_TOP_Z_M + 0.002)
    top = grid_mesh(0.30, 0.40, -0.10, 0.10, MATTRESS_TOP_Z_M + 0.005)
    both = TriMesh(np.vstack([bottom.nodes, top.nodes]),
                   np.vstack([bottom.triangles, top.triangles + len(bottom.nodes)]))
    n_flat = (render_overhead([flat]).ids == ID_CLOTH).sum()
    union = (render_overhead([bottom]).ids == ID_CLOTH) | (render_overhead([top]).ids == ID_CLOTH)
    fold = render_overhead([both])
    n_fold = (fold.ids == ID_CLOTH).sum()
    assert np.array_equal(fold.ids == ID_CLOTH, union)
    p = pixel_to_world_with_depth(np.c_[np.nonzero(fold.ids == ID_CLOTH)[::-1]],
                                  fold.depth_m[fold.ids == ID_CLOTH], K, T)
    assert np.median(p[:, 2]) == pytest.approx(MATTRESS_TOP_Z_M + 0.005, abs=1e-5)  # the top layer is seen
    assert abs(n_fold / n_flat - 0.5) < 0.03


def test_capsule_appears_where_projected():
    p0, p1, r = np.array([0.35, -0.10, 0.25]), np.array([0.45, 0.10, 0.30]), 0.03
    frame = render_overhead(capsules=[Capsule(p0, p1, r)])
    mid = np.rint(world_to_pixel(((p0 + p1) / 2)[None], K, T)[0]).astype(int)
    assert frame.ids[mid[1], mid[0]] == ID_ROBOT
    far = np.rint(world_to_pixel(np.array([[0.40, 0.30, MATTRESS_TOP_Z_M]]), K, T)[0]).astype(int)
    assert frame.ids[far[1], far[0]] == ID_MATTRESS
    # every robot pixel deprojects onto the capsule surface (distance r from the axis segment)
    v, u = np.nonzero(frame.ids == ID_ROBOT)
    p = pixel_to_world_with_depth(np.c_[u, v], frame.depth_m[v, u], K, T)
    t = np.clip((p - p0) @ (p1 - p0) / np.dot(p1 - p0, p1 - p0), 0, 1)
    dist = np.linalg.norm(p - (p0 + t[:, None] * (p1 - p0)), axis=1)
    assert np.abs(dist - r).max() < 1e-4
    assert (t == 0).any() or (t == 1).any() or len(t) > 500  # caps and body both drawn


def test_capsule_occludes_cloth_below_it():
    cloth = grid_mesh(0.30, 0.50, -0.10, 0.10, 0.05)
    cap = Capsule(np.array([0.40, -0.2, 0.30]), np.array([0.40, 0.2, 0.30]), 0.02)
    frame = render_overhead([cloth], capsules=[cap])
    centre = np.rint(world_to_pixel(np.array([[0.40, 0.0, 0.30]]), K, T)[0]).astype(int)
    assert frame.ids[centre[1], centre[0]] == ID_ROBOT
    assert (frame.ids == ID_CLOTH).sum() > 2000


def test_box_top_face_depth():
    Tb = np.eye(4)
    Tb[:3, 3] = [0.40, 0.0, 0.15]
    frame = render_overhead(boxes=[Box(Tb, np.array([0.05, 0.05, 0.05]))])
    v, u = np.nonzero(frame.ids == ID_ROBOT)
    p = pixel_to_world_with_depth(np.c_[u, v], frame.depth_m[v, u], K, T)
    assert np.median(p[:, 2]) == pytest.approx(0.20, abs=1e-4)  # mostly the top face, some side pixels


def test_side_view_sees_nothing_above_the_horizon():
    # camera at 0.3 m height looking along +x (optical z = world x, image x = world -y, image y = world -z)
    Tc = np.eye(4)
    Tc[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], float)
    Tc[:3, 3] = [-0.5, 0.0, 0.3]
    frame = Renderer(K, Tc).render(capsules=[Capsule(np.array([0.4, 0, 0.3]), np.array([0.4, 0, 0.5]), 0.05)])
    assert (frame.ids[0] == ID_NONE).all() and (frame.depth_m[0] == 0).all()
    assert (frame.ids[-1] == ID_MATTRESS).all()
    assert (frame.ids == ID_ROBOT).sum() > 100


def test_huge_triangles_are_chunked(monkeypatch):
    monkeypatch.setattr(render_raster, "_MAX_CANDIDATES", 5000)
    big = TriMesh(np.array([[-5, -5, 0.1], [5, -5, 0.1], [0, 5, 0.1]]), np.array([[0, 1, 2]]))
    small = grid_mesh(0.30, 0.50, -0.10, 0.10, 0.2, obj_id=7)
    frame = render_overhead([big, small])
    assert ((frame.ids == ID_CLOTH) | (frame.ids == 7)).all()
    assert (frame.ids == 7).sum() > 3000


def test_noise_is_off_by_default_and_seeded():
    mesh = grid_mesh(0.30, 0.50, -0.10, 0.10, 0.06)
    a, b = render_overhead([mesh]), render_overhead([mesh])
    assert np.array_equal(a.gray, b.gray) and np.array_equal(a.depth_m, b.depth_m)
    noise = Noise(depth_sigma_m=0.002, gray_sigma=3.0, dropout_prob=0.05, seed=3)
    n1, n2 = render_overhead([mesh], noise=noise), render_overhead([mesh], noise=noise)
    assert np.array_equal(n1.depth_m, n2.depth_m) and np.array_equal(n1.gray, n2.gray)
    assert 0.03 < (n1.depth_m == 0).mean() < 0.07
    valid = n1.depth_m > 0
    assert 0.001 < np.std(n1.depth_m[valid] - a.depth_m[valid]) < 0.003


def test_wrinkles_change_the_shading():
    wavy = grid_mesh(0.30, 0.50, -0.10, 0.10, lambda x, y: 0.06 + 0.01 * np.sin(60 * x), n=41)
    frame = render_overhead([wavy])
    g = frame.gray[frame.ids == ID_CLOTH].astype(float)
    assert g.max() - g.min() > 20


def test_to_observation_carries_calibration():
    frame = render_overhead()
    obs = frame.to_observation(1.5)
    assert obs.stamp_s == 1.5 and obs.gray.shape == (K.height, K.width)
    assert np.array_equal(obs.T_world_camera, T) and obs.intrinsics == K


def test_capsule_row_spans_miss_no_pixel(monkeypatch):
    # The renderer tests only pixels inside a conservative silhouette bound; a much wider bound must give the same.
    rng = np.random.default_rng(1)
    p0 = np.c_[rng.uniform(0.1, 0.7, 12), rng.uniform(-0.4, 0.4, 12), rng.uniform(0.05, 0.8, 12)]
    p1 = p0 + rng.normal(0, 0.2, (12, 3))
    p1[:3] = p0[:3] + [0.1, 0, 0]  # along image v, along image u, towards the camera
    p1[3:6] = p0[3:6] + [0, 0.1, 0]
    p1[6:8] = p0[6:8] + [0, 0, 0.2]
    p1[:, 2] = np.clip(p1[:, 2], 0.05, 0.85)
    caps = [Capsule(a, b, r) for a, b, r in zip(p0, p1, rng.uniform(0.01, 0.08, 12))]
    seen = 0
    for c in caps:
        tight = render_overhead(capsules=[c])
        monkeypatch.setattr(render_raster, "_RHO_MARGIN_PX", 40.0)
        wide = render_overhead(capsules=[c])
        monkeypatch.setattr(render_raster, "_RHO_MARGIN_PX", 0.5)
        assert np.array_equal(tight.ids, wide.ids)
        seen += (tight.ids == ID_ROBOT).any()
    assert seen >= 8  # not a vacuous test: most of them are in view
