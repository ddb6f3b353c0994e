"""Garment models: registry, meshes, keypoints, template masks."""

import numpy as np
import pytest

from perception.camera import pixel_to_table, world_to_pixel
from world.errors import InvalidParameterError, UnknownNameError
from world.garments import FlatPose, garment_names, get_garment
from world.types import MATTRESS_TOP_Z_M, PHOXI_T_WORLD_CAMERA, network_intrinsics

K = network_intrinsics()


def test_registry_has_the_required_variants():
    assert {"tshirt", "tshirt_unseen", "towel"} <= set(garment_names())


def test_unknown_garment_lists_valid_choices():
    with pytest.raises(UnknownNameError, match="unknown garment 'sock'; valid choices: tshirt, tshirt_unseen, towel"):
        get_garment("sock")


@pytest.mark.parametrize("override", [{"mass_kg": -1.0}, {"elastic_stiffness": 400.0}, {"grid": (2, 2)},
                                      {"max_triangle_area_m2": float("nan")}])
def test_invalid_parameters_raise(override):
    with pytest.raises(InvalidParameterError, match="invalid garment"):
        get_garment("towel" if "grid" in override else "tshirt", **override)


def test_unknown_override_key_names_valid_keys():
    with pytest.raises(InvalidParameterError, match="valid keys: .*albedo"):
        get_garment("tshirt", colour=0.3)


def test_tshirt_size_and_keypoints():
    g = get_garment("tshirt")
    xy = g.vertices_xy
    body = np.abs(xy[g.keypoints["bottom_right"]] - xy[g.keypoints["bottom_left"]])[0]
    assert body == pytest.approx(0.39, abs=1e-6)  # the reference shirt body is ~39 cm wide
    span = xy[:, 0].max() - xy[:, 0].min()
    assert 0.55 < span < 0.75
    assert set(g.keypoints) == {"shoulder_left", "shoulder_right", "sleeve_left", "sleeve_right", "bottom_left",
                                "bottom_right", "collar"}
    # keypoints are mirror images across the shirt's centre line
    for side in ("shoulder", "sleeve", "bottom"):
        l, r = xy[g.keypoints[f"{side}_left"]], xy[g.keypoints[f"{side}_right"]]
        np.testing.assert_allclose(l, r * [-1, 1], atol=1e-9)
    assert xy[g.keypoints["collar"]][0] == pytest.approx(0.0)
    assert 150 <= g.n_nodes <= 450


def test_unseen_differs_in_size_colour_and_stiffness():
    a, b = get_garment("tshirt"), get_garment("tshirt_unseen")
    assert b.area_m2 > 1.1 * a.area_m2
    assert b.spec.albedo != a.spec.albedo and b.spec.bending_stiffness != a.spec.bending_stiffness


def test_towel_corners_and_mesh():
    g = get_garment("towel")
    c = np.array([g.vertices_xy[i] for i in g.keypoints.values()])
    np.testing.assert_allclose(np.sort(np.abs(c), axis=0), [[0.25, 0.15]] * 4)
    assert g.area_m2 == pytest.approx(0.5 * 0.3)
    assert len(g.edges) == len({tuple(e) for e in g.edges})


@pytest.mark.parametrize("name", ["tshirt", "tshirt_unseen", "towel"])
def test_mesh_is_a_valid_triangulation(name):
    g = get_garment(name)
    a, b, c = (g.vertices_xy[g.triangles[:, i]] for i in range(3))
    area = 0.5 * np.cross(b - a, c - a)
    assert (np.abs(area) > 1e-6).all()
    assert len(np.unique(g.triangles)) == g.n_nodes  # no unused nodes


@pytest.mark.parametrize("name", ["tshirt", "towel"])
def test_template_mask_matches_the_projected_area(name):
    g = get_garment(name)
    pose = FlatPose()
    mask = g.template_mask(K, PHOXI_T_WORLD_CAMERA, pose)
    # pixel footprint: the area of one pixel on the table at the garment centre
    c = world_to_pixel(np.array([[pose.x_m, pose.y_m, MATTRESS_TOP_Z_M]]), K, PHOXI_T_WORLD_CAMERA)
    q = pixel_to_table(np.r_[c, c + [1, 0], c + [0, 1]], K, PHOXI_T_WORLD_CAMERA)
    px_area = abs(np.cross(q[1, :2] - q[0, :2], q[2, :2] - q[0, :2]))
    assert mask.sum() * px_area == pytest.approx(g.area_m2, rel=0.05)
    # the keypoints project inside (or on the border of) the mask
    uv = np.rint(world_to_pixel(g.flat_world(pose)[list(g.keypoints.values())], K, PHOXI_T_WORLD_CAMERA)).astype(int)
    near = [mask[max(v - 1, 0):v + 2, max(u - 1, 0):u + 2].any() for u, v in uv]
    assert all(near)


def test_world_projection_agrees_with_perception_camera():
    from world.garments import project

    P = np.random.default_rng(0).uniform([0.15, -0.35, 0.0], [0.75, 0.45, 0.3], (50, 3))
    np.testing.assert_allclose(project(P, K, PHOXI_T_WORLD_CAMERA), world_to_pixel(P, K, PHOXI_T_WORLD_CAMERA))
