"""Corner flings for the towel: straight mask sides as long as a template side (synthetic frames, no simulator)."""

import math

import cv2
import numpy as np
import pytest

from models.action import Primitive
from models.corner_geometry import corner_pairs, template_sides_px
from models.heuristic import HeuristicParams
from models.heuristic_corners import CornerFlingPolicy
from perception.instructions import load_instruction
from perception.synthetic import observation_from_mask


@pytest.fixture(scope="module")
def template():
    return load_instruction("towel").template_net()


def _rect(centre, w, h, angle_deg, shape=(192, 256)):
    """A filled rotated rectangle and its 4 corners (u, v)."""
    box = cv2.boxPoints(((float(centre[0]), float(centre[1])), (float(w), float(h)), float(angle_deg)))
    m = np.zeros(shape, np.uint8)
    cv2.fillPoly(m, [np.round(box).astype(np.int32)], 1)
    return m.astype(bool), box


def _obs(mask):
    return observation_from_mask(mask)


def _seg(mask):
    from perception.segmentation import segment_observation

    return segment_observation(_obs(mask))


def _near_any(p, pts, tol):
    return min(math.hypot(p[0] - q[0], p[1] - q[1]) for q in pts) <= tol


def test_template_sides_are_the_towel_size(template):
    short, long_ = template_sides_px(template)
    area = float(template.sum())
    assert short < long_
    assert long_ / short == pytest.approx(0.50 / 0.30, rel=0.05)  # world.garments: towel 0.50 x 0.30 m
    assert short * long_ == pytest.approx(area, rel=0.05)


@pytest.mark.parametrize("angle", [0.0, 17.0, -35.0, 60.0])
def test_every_side_of_a_flat_rotated_towel_is_a_corner_pair(angle):
    mask, box = _rect((128, 96), 150, 90, angle)
    pairs = corner_pairs(mask, (90.0, 150.0))
    assert len(pairs) == 4
    for p in pairs:
        assert _near_any(p.a, box, 3.5) and _near_any(p.b, box, 3.5)  # the ends are the towel's corners
        assert p.match < 0.06


def test_a_folded_towel_keeps_its_full_sides_only():
    # the right 20 % folded under along a vertical crease: the mask is 120 x 90; its top and bottom sides match no
    # template side, the left side and the crease are as long as the short side
    mask, _ = _rect((100, 96), 150, 90, 0.0)
    mask[:, 25 + 120:] = False
    pairs = corner_pairs(mask, (90.0, 150.0), length_tol=0.15)
    lengths = sorted(round(p.length_px) for p in pairs)
    assert len(pairs) == 2 and all(abs(L - 90) <= 3 for L in lengths)
    assert all(abs(p.a[0] - p.b[0]) <= 2 for p in pairs)  # both are vertical sides: the left edge and the crease


def test_a_side_along_the_image_border_is_no_garment_edge():
    mask, _ = _rect((128, 170), 150, 90, 0.0)  # the near side is cut by the view's bottom edge
    pairs = corner_pairs(mask, (90.0, 150.0), length_tol=0.2)
    assert all(min(p.a[1], p.b[1]) < 190 for p in pairs)
    assert any(abs(p.a[1] - p.b[1]) <= 2 and p.a[1] < 140 for p in pairs)  # the far side (full length) is kept


def test_a_crumpled_blob_has_no_corner_pairs():
    mask = np.zeros((192, 256), np.uint8)
    cv2.ellipse(mask, (128, 96), (40, 30), 0, 0, 360, 1, -1)
    assert corner_pairs(mask.astype(bool), (90.0, 150.0)) == []


def _policy(template, **kw):
    flat = float(template.sum())
    return CornerFlingPolicy(HeuristicParams(flat_area_px=flat, done_coverage=0.8, fling_below=0.5), template, **kw)


def test_half_spread_towel_is_flung_by_its_corners(template):
    short, long_ = template_sides_px(template)
    mask, box = _rect((128, 96), long_ * 0.6, short, 10.0)  # 0.6 of the flat area, its short sides intact
    pol = _policy(template)
    prop = pol.propose(_obs(mask))
    assert prop.primitive == Primitive.FLING and prop.info["corner_pairs"] >= 2
    a = prop.best()
    assert _near_any((a.pose1.u, a.pose1.v), box, 6) and _near_any((a.pose2.u, a.pose2.v), box, 6)
    # the plain heuristic would pick-and-place at this coverage (0.5 <= 0.6 < 0.8); without corner flings it does
    plain = _policy(template, corner_fling_below=0.0).propose(_obs(mask))
    assert plain.primitive == Primitive.PICK_AND_PLACE


def test_spread_enough_or_unreachable_corners_fall_back_to_the_plain_rule(template):
    short, long_ = template_sides_px(template)
    mask, _ = _rect((128, 96), long_ * 0.85, short, 0.0)  # 0.85 >= done 0.8
    assert _policy(template).propose(_obs(mask)).primitive == Primitive.DONE
    mask, _ = _rect((128, 96), long_ * 0.7, short, 0.0)
    reach = np.zeros((2, 20, 192, 256), bool)  # nothing reachable: no corner fling is offered, they are counted
    prop = _policy(template).propose(_obs(mask), reach)
    assert prop.info["corner_pairs"] == 0 and prop.info["corner_pairs_unreachable"] >= 2
    assert list(prop) == []
    forced = _policy(template).propose(_obs(mask), primitive=Primitive.PICK_AND_PLACE)
    assert forced.primitive == Primitive.PICK_AND_PLACE


# --- right-angle corners lying flat ---------------------------------------------------------------------------------

def _heights(obs):
    from perception.segmentation import height_above_mattress

    return height_above_mattress(obs.depth_m, obs.intrinsics, obs.T_world_camera)


@pytest.mark.parametrize("angle", [0.0, 23.0, -40.0])
def test_a_flat_rectangle_has_four_right_angle_corners_pointing_inwards(angle):
    from models.corner_geometry import right_angle_corners

    mask, box = _rect((128, 96), 110, 70, angle)
    obs = _obs(mask)
    corners = right_angle_corners(mask, _heights(obs))
    assert len(corners) == 4
    centre = box.mean(axis=0)
    for c in corners:
        assert _near_any(c.uv, box, 2.5)
        assert abs(c.angle_deg - 90.0) <= 10.0 and c.height_m < 0.01
        to_centre = (centre - np.asarray(c.uv)) / np.linalg.norm(centre - np.asarray(c.uv))
        assert float(np.dot(to_centre, c.inward)) > 0.9  # the bisector of a rectangle's corner aims at its centre


def test_raised_sharp_or_reflex_vertices_are_not_corners():
    from models.corner_geometry import right_angle_corners

    mask, _ = _rect((128, 96), 110, 70, 10.0)
    assert right_angle_corners(mask, _heights(observation_from_mask(mask, height_m=0.05))) == []  # a heap's top
    tri = np.zeros((192, 256), np.uint8)
    cv2.fillPoly(tri, [np.array([[60, 150], [200, 150], [130, 40]], np.int32)], 1)  # 51-65 degree corners
    assert right_angle_corners(tri.astype(bool), _heights(_obs(tri.astype(bool)))) == []
    ell = np.zeros((192, 256), np.uint8)
    cv2.ellipse(ell, (128, 96), (60, 35), 0.0, 0.0, 360.0, 1, -1)
    assert right_angle_corners(ell.astype(bool), _heights(_obs(ell.astype(bool)))) == []
    # an L: five convex right angles and one reflex (270 degree) vertex, which is not a corner
    ell_shape = np.zeros((192, 256), bool)
    ell_shape[40:150, 60:110] = ell_shape[110:150, 60:200] = True
    got = right_angle_corners(ell_shape, _heights(_obs(ell_shape)))
    assert len(got) == 5 and not _near_any((110, 110), [c.uv for c in got], 3.0)


def test_corner_pairs_need_room_for_two_grippers():
    from models.corner_geometry import Corner, right_angle_pairs

    a, b, c = (Corner((u, 50.0), ang, 0.0, (0.0, 1.0)) for u, ang in ((50.0, 90.0), (70.0, 91.0), (150.0, 95.0)))
    pairs = right_angle_pairs([a, b, c], min_dist_px=30.0)
    assert [(p[0].uv, p[1].uv) for p in pairs] == [(a.uv, c.uv), (b.uv, c.uv)]  # a-b only 20 px apart


@pytest.mark.parametrize("angle", [0.0, 23.0, -40.0])
def test_edge_pairs_leave_out_the_diagonals(angle):
    from models.corner_geometry import right_angle_corners, right_angle_pairs

    mask, box = _rect((128, 96), 150, 90, angle)  # the towel's 5:3
    corners = right_angle_corners(mask, _heights(_obs(mask)))
    assert len(right_angle_pairs(corners)) == 6  # every two of four, the two diagonals among them
    edges = right_angle_pairs(corners, edge_deg=20.0)
    assert len(edges) == 4
    for a, b in edges:  # each pair spans one side: 150 or 90 px, never the 175 px diagonal
        assert min(abs(math.dist(a.uv, b.uv) - side) for side in (150.0, 90.0)) <= 4.0
    assert len(right_angle_pairs(corners, edge_deg=35.0)) == 6  # the diagonal leaves each corner 31 / 59 deg off


@pytest.mark.parametrize("angle", [0.0, 23.0, -40.0])
def test_short_edge_pairs_come_first_then_long_edges_then_diagonals(angle):
    from models.corner_geometry import pair_kind, right_angle_corners, right_angle_pairs

    mask, box = _rect((128, 96), 150, 90, angle)  # the towel's 5:3, short side 90 px
    corners = right_angle_corners(mask, _heights(_obs(mask)))
    ranked = right_angle_pairs(corners, short_px=90.0)
    kinds = [pair_kind(a, b, 90.0) for a, b in ranked]
    assert kinds == ["short", "short", "long", "long", "other", "other"]
    spans = [math.dist(a.uv, b.uv) for a, b in ranked]
    assert all(abs(s - 90.0) <= 4.0 for s in spans[:2]) and all(abs(s - 150.0) <= 4.0 for s in spans[2:4])
    assert all(abs(s - math.hypot(150.0, 90.0)) <= 5.0 for s in spans[4:])
    # the flat short side decides: taken as 150 px, both edges count as short and only the diagonals are last
    assert [pair_kind(a, b, 150.0) for a, b in right_angle_pairs(corners, short_px=150.0)][-2:] == ["other"] * 2
    # without the short side: the same pairs, the straightest corners first, whatever they span
    assert sorted((a.uv, b.uv) for a, b in right_angle_pairs(corners)) == sorted((a.uv, b.uv) for a, b in ranked)


def test_the_policy_flings_a_towel_by_its_short_edge_first(template):
    short, long_ = template_sides_px(template)
    mask, box = _rect((128, 100), long_ * 0.9, short * 0.9, 90.0 + 12.0)  # nearly flat, long side across the view
    params = HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.95)
    first = next(iter(CornerFlingPolicy(params, template, corner_fling_below=0.9).propose(_obs(mask))))
    assert math.dist((first.pose1.u, first.pose1.v), (first.pose2.u, first.pose2.v)) == pytest.approx(short * 0.9, abs=6)
    old = next(iter(CornerFlingPolicy(params, template, corner_fling_below=0.9, short_edges_first=False)
                    .propose(_obs(mask))))
    assert math.dist((old.pose1.u, old.pose1.v), (old.pose2.u, old.pose2.v)) > short * 1.2  # it was not


def test_a_diagonal_corner_pair_is_flung_only_after_the_edges(template):
    from models.corner_geometry import right_angle_corners

    short, long_ = template_sides_px(template)
    mask, box = _rect((128, 100), long_ * 0.9, short * 0.9, 0.0)
    # cut two opposite corners off: right angles are left only at the two ends of one diagonal
    (u0, v0), (u1, v1) = box.min(axis=0), box.max(axis=0)
    cut = 0.3 * short
    for (cu, cv), (du, dv) in (((u0, v0), (1, 1)), ((u1, v1), (-1, -1))):
        tri = np.array([[cu, cv], [cu + du * cut, cv], [cu, cv + dv * cut]], np.int32)
        m = mask.astype(np.uint8)
        cv2.fillPoly(m, [tri], 0)
        mask = m.astype(bool)
    corners = right_angle_corners(mask, _heights(_obs(mask)))
    assert len(corners) == 2 and math.dist(*(c.uv for c in corners)) > long_ * 0.9  # the diagonal's two ends
    params = HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.95)
    flings = CornerFlingPolicy(params, template, corner_fling_below=0.9).corner_flings(
        _seg(mask), score=0.5, obs=_obs(mask))[0]
    spans = [math.dist((a.pose1.u, a.pose1.v), (a.pose2.u, a.pose2.v)) for a in flings]
    diagonal = [i for i, d in enumerate(spans) if d > long_ * 0.95]
    assert diagonal and min(diagonal) > 0 and max(spans[:min(diagonal)]) < long_ * 0.95  # edges first
    old = CornerFlingPolicy(params, template, corner_fling_below=0.9, short_edges_first=False).corner_flings(
        _seg(mask), score=0.5, obs=_obs(mask))[0]
    assert math.dist((old[0].pose1.u, old[0].pose1.v), (old[0].pose2.u, old[0].pose2.v)) > long_ * 0.95


@pytest.mark.parametrize("angle", [0.0, 17.0, -35.0])
def test_a_corner_is_paired_with_the_far_corner_of_its_short_edge(angle):
    from models.corner_geometry import edge_partner, right_angle_corners

    mask, box = _rect((128, 96), 150, 90, angle)  # short side 90 px
    for corner in right_angle_corners(mask, _heights(_obs(mask))):
        e = edge_partner(mask, corner, 90.0)
        # the short edge's other corner, not the point 90 px along the long edge that the walk also reaches
        assert e.whole and _near_any(e.uv, box, 4.0)
        assert min(abs(math.dist(e.uv, corner.uv) - 90.0), 99.0) <= 5.0


def test_an_edge_that_runs_into_the_crumple_gives_its_longer_walk():
    from models.corner_geometry import Corner, edge_partner

    mask = np.zeros((192, 256), bool)
    mask[50:110, 40:200] = True  # a 160 x 60 px strip: from its corner, 60 px down is short of a 90 px edge
    e = edge_partner(mask, Corner((40.0, 50.0), 90.0, 0.0, (0.7, 0.7)), 90.0)
    assert not e.whole and abs(e.uv[1] - 50.0) <= 1.0 and e.uv[0] == pytest.approx(130.0, abs=3.0)  # along the top


def test_a_diagonal_pair_across_a_crumple_is_not_an_edge():
    from models.corner_geometry import Corner, edge_aligned

    # two corners whose sides run along x and y: a -> b along a's x side and b's -x side is an edge; a -> c (45 deg)
    # is not; a side pointing away from the other corner does not count
    a = Corner((50.0, 50.0), 90.0, 0.0, (0.7, 0.7), ((1.0, 0.0), (0.0, 1.0)))
    b = Corner((150.0, 54.0), 90.0, 0.0, (-0.7, 0.7), ((-1.0, 0.0), (0.0, 1.0)))
    c = Corner((150.0, 150.0), 90.0, 0.0, (-0.7, -0.7), ((-1.0, 0.0), (0.0, -1.0)))
    d = Corner((150.0, 50.0), 90.0, 0.0, (0.7, 0.7), ((1.0, 0.0), (0.0, 1.0)))
    assert edge_aligned(a, b, 20.0) and edge_aligned(b, a, 20.0)
    assert not edge_aligned(a, c, 20.0)
    assert not edge_aligned(a, d, 20.0)  # d's sides point away from a


def test_a_folded_towel_is_flung_by_two_right_angle_corners_first(template):
    # a towel half folded over onto itself: a rectangle with right-angle corners lying flat (its short sides also
    # match the template's; the right-angle pairs come first)
    short, long_ = template_sides_px(template)
    mask, box = _rect((128, 96), long_ * 0.55, short, 8.0)
    pol = CornerFlingPolicy(HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.8), template)
    prop = pol.propose(_obs(mask))
    assert prop.primitive == Primitive.FLING and prop.info["right_angle_pairs"] >= 1
    first = next(iter(prop))
    assert _near_any((first.pose1.u, first.pose1.v), box, 6.0) and _near_any((first.pose2.u, first.pose2.v), box, 6.0)
    plain = CornerFlingPolicy(HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.8), template,
                              right_angles=False).propose(_obs(mask))
    assert plain.info["right_angle_pairs"] == 0


def test_corners_are_grasped_at_the_vertex_unless_an_inset_is_asked_for(template):
    # the cloth a gripper holds lies around its grasp point: a corner grasped inside leaves its tip free to fold over
    short, long_ = template_sides_px(template)
    mask, box = _rect((128, 96), long_ * 0.55, short, 8.0)
    params = HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.8)

    def gaps(**kw):
        a = next(iter(CornerFlingPolicy(params, template, **kw).propose(_obs(mask))))
        return [min(np.hypot(p.u - q[0], p.v - q[1]) for q in box) for p in (a.pose1, a.pose2)]

    assert max(gaps()) <= 2.0  # at the vertices (pixel rounding, the outline's 3 px simplification)
    inside = gaps(corner_inset_px=8.0)
    assert min(inside) >= 6.0 and max(inside) <= 10.0  # 8 px in along the bisector


def _corner_folded_over(template, legs=24.0):
    """The flat towel with its top-left corner (on screen) folded over onto itself along a 45 deg crease (legs of
    ``legs`` px, 24 ~ 7 cm): the mask, the template's corner pixel, the flap's triangle (it lies on top there) and
    the template's box centre."""
    t = template.astype(np.uint8)
    box = cv2.boxPoints(cv2.minAreaRect(np.argwhere(t)[:, ::-1].astype(np.float32)))
    k = int(np.argmin(box[:, 0] + box[:, 1]))  # the top-left corner on screen
    tv, tu = np.nonzero(t)
    j = int(np.argmin((tu - box[k][0]) ** 2 + (tv - box[k][1]) ** 2))
    corner = np.array([tu[j], tv[j]], float)  # the template's own corner pixel (its outline is rounded by a px or two)
    a = corner + legs * (box[(k + 1) % 4] - corner) / np.linalg.norm(box[(k + 1) % 4] - corner)
    b = corner + legs * (box[(k - 1) % 4] - corner) / np.linalg.norm(box[(k - 1) % 4] - corner)
    mask = t.copy()
    cv2.fillPoly(mask, [np.round([corner, a, b]).astype(np.int32)], 0)
    flap = np.round([a, b, a + b - corner]).astype(np.float32)
    return mask.astype(bool), corner, flap, box.mean(axis=0)


def test_a_corner_folded_over_is_laid_back_by_an_unfold_when_asked_for(template):
    # coverage ~0.97, spread beyond the corner flings; the unfold lays the flap's tip back on the corner, the plain
    # pull does not. The frame is flat (every garment pixel 5 mm up): no raised flap, so the edge pick comes first.
    mask, corner, flap, c = _corner_folded_over(template)
    params = HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.995)

    unfold = next(iter(CornerFlingPolicy(params, template, unfolds=True).propose(_obs(mask))))
    assert unfold.primitive == Primitive.PICK_AND_PLACE
    assert math.dist((unfold.pose2.u, unfold.pose2.v), corner) <= 6.0  # placed back on the corner
    assert cv2.pointPolygonTest(flap, (float(unfold.pose1.u), float(unfold.pose1.v)), True) >= -1.0  # on the flap
    plain = next(iter(CornerFlingPolicy(params, template).propose(_obs(mask))))
    assert plain.primitive == Primitive.PICK_AND_PLACE and math.dist((plain.pose2.u, plain.pose2.v), corner) > 15.0
    assert math.dist(c, corner) > 40  # (the test's geometry: a corner, not the middle)


def test_the_unfold_picks_the_raised_flap_first(template):
    # the same fold, the flap one layer up and curled: 1 cm above the rest, rising to 2 cm at its tip, which stands
    # halfway between the crease and where a flat flap's tip would lie (the mirrored corner). The raised pick is that
    # tip, placed back on the corner; asked for the mirror first, the pick is the mirrored corner, beyond the tip
    mask, corner, flap, _ = _corner_folded_over(template)
    tip = 0.5 * (0.5 * (flap[0] + flap[1]) + flap[2])
    flap_px = np.zeros(mask.shape, np.uint8)
    cv2.fillPoly(flap_px, [np.round(flap).astype(np.int32)], 1)
    vv, uu = np.mgrid[:mask.shape[0], :mask.shape[1]]
    rise = np.clip(1.0 - np.hypot(uu - tip[0], vv - tip[1]) / 40.0, 0.0, 1.0)
    height = np.where(flap_px.astype(bool) & mask, 0.015 + 0.01 * rise, 0.005)
    obs = observation_from_mask(mask, height_m=height)
    params = HeuristicParams(flat_area_px=float(template.sum()), done_coverage=0.995)

    first = next(iter(CornerFlingPolicy(params, template, unfolds=True).propose(obs)))
    assert first.primitive == Primitive.PICK_AND_PLACE
    assert math.dist((first.pose1.u, first.pose1.v), tip) <= 4.5  # the flap's highest pixel, 3 px pushed in
    assert math.dist((first.pose2.u, first.pose2.v), corner) <= 6.0
    mirror = next(iter(CornerFlingPolicy(params, template, unfolds=True, unfold_kinds=("mirror", "edge")).propose(obs)))
    assert math.dist((mirror.pose1.u, mirror.pose1.v), tip) > 6.0
    # flat heights: no raised pick at all, the next kind comes first
    flat = next(iter(CornerFlingPolicy(params, template, unfolds=True).propose(_obs(mask))))
    assert math.dist((flat.pose1.u, flat.pose1.v), (first.pose1.u, first.pose1.v)) > 0.5
