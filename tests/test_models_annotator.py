"""The ground-truth oracle annotator and the heuristic smoothing policy."""

import math

import numpy as np
import pytest

from models.action import Primitive
from models.annotator import GroundTruthOracle, annotation_record, smoothness
from models.heuristic import HeuristicParams, HeuristicSmoothingPolicy
from perception.camera import world_to_pixel
from grid_truth import GridTruth
from world.types import PHOXI_T_WORLD_CAMERA, Observation, network_intrinsics

K = network_intrinsics()


def _obs(gray=None):
    gray = np.zeros((192, 256), np.uint8) if gray is None else gray
    return Observation(gray, np.zeros((192, 256), np.float32), K, PHOXI_T_WORLD_CAMERA, 0.0)


def _push(p):  # on-screen push-in direction of a pose
    return np.array([math.sin(p.theta), -math.cos(p.theta)])


def test_oracle_flat_is_done_crumpled_is_fling_towards_the_centre():
    assert GroundTruthOracle().annotate(_obs(), GridTruth()).primitive == Primitive.DONE
    centre = np.array([0.40, 0.05, 0.04])
    crumpled = GridTruth(lambda p: centre + 0.4 * (p - centre))
    assert smoothness(crumpled) == pytest.approx(0.16, abs=1e-6)
    a = GroundTruthOracle().annotate(_obs(), crumpled)
    assert a.primitive == Primitive.FLING
    c_px = world_to_pixel(centre[None], K, PHOXI_T_WORLD_CAMERA)[0]
    for p in (a.pose1, a.pose2):
        to_centre = c_px - np.array([p.u, p.v])
        assert _push(p) @ to_centre / np.linalg.norm(to_centre) > 0.9
    assert a.arms == (("left", "right") if a.pose1.u <= a.pose2.u else ("right", "left"))


def test_oracle_small_fold_is_pick_and_place_back_to_the_flat_position():
    def fold_corner(p):  # fold the x > 0.45, y > 0.05 corner back over x = 0.45: a folded-over corner
        sel = (p[:, 0] > 0.45) & (p[:, 1] > 0.05)
        p[sel, 0] = 0.9 - p[sel, 0]
        p[sel, 2] += 0.005
        return p
    truth = GridTruth(fold_corner)
    assert 0.6 < smoothness(truth) < 0.9
    a = GroundTruthOracle().annotate(_obs(), truth)
    assert a.primitive == Primitive.PICK_AND_PLACE
    cur_px = world_to_pixel(truth.node_positions(), K, PHOXI_T_WORLD_CAMERA)
    k = int(np.argmin(np.hypot(cur_px[:, 0] - a.pose1.u, cur_px[:, 1] - a.pose1.v)))  # the picked node
    assert truth.flat[k, 0] > 0.5 and truth.flat[k, 1] > 0.05  # on the far edge of the folded flap
    flat_px = world_to_pixel(truth.flat[k][None], K, PHOXI_T_WORLD_CAMERA)[0]
    # placed where that node belongs, up to the shift of the rigid best fit of the flat layout (~3 cm)
    assert np.hypot(a.pose2.u - flat_px[0], a.pose2.v - flat_px[1]) < 12
    rec = annotation_record(_obs(), a, "ep-1")
    assert rec.provenance == "annotated" and len(rec.poses) == 2


def _blob(w, h, cu=128, cv=96):
    g = np.full((192, 256), 20, np.uint8)
    g[cv - h // 2:cv + h // 2, cu - w // 2:cu + w // 2] = 200
    return g


def test_heuristic_done_fling_and_pick_and_place():
    params = HeuristicParams(flat_area_px=100 * 60)
    pol = HeuristicSmoothingPolicy(params)
    assert pol.act(_obs(_blob(100, 60))).primitive == Primitive.DONE
    prop = pol.propose(_obs(_blob(80, 20)))  # coverage 0.27: fling at the two ends, pushing inwards
    a = prop.best()
    assert a.primitive == Primitive.FLING and prop.info["coverage"] == pytest.approx(0.27, abs=0.02)
    left, right = sorted((a.pose1, a.pose2), key=lambda p: p.u)
    assert left.u < 95 and right.u > 160 and left.h == 5 and right.h == 15  # theta = pi/2 / 3pi/2
    b = pol.act(_obs(_blob(90, 50)))  # coverage 0.75
    assert b.primitive == Primitive.PICK_AND_PLACE
    assert abs(b.pose2.v - 96) > abs(b.pose1.v - 96)  # placed further out than picked


def test_heuristic_skips_unreachable_candidates():
    pol = HeuristicSmoothingPolicy(HeuristicParams(flat_area_px=100 * 60))
    reach = np.zeros((2, 20, 192, 256), bool)
    assert pol.propose(_obs(_blob(80, 20)), reach).n_candidates == 0
    reach[0, :, :, :128] = reach[1, :, :, 128:] = True
    assert pol.propose(_obs(_blob(80, 20)), reach).n_candidates == 1
