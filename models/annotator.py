"""Annotators: label an observation with the action an expert would take, for the dataset (provenance
"annotated"). In simulation the expert is an oracle reading :class:`world.interfaces.GroundTruth`; on hardware it is
a person (a UI would implement the same interface). Never used by a policy at run time.

:class:`GroundTruthOracle` is a simple, clearly-named oracle:
- smoothness s = signed area of the cloth mesh projected on the table / its flat area (folds count negative,
  crumples shrink it; 1 = flat and unfolded);
- s >= ``done_above``: sufficiently smoothed;
- s < ``fling_below``: fling at two corners of the garment's flat layout (the ends of one side of its principal
  axis, or the named keypoints), push-in direction towards the garment centre;
- otherwise pick-and-place: pick the node furthest from where the best rigid alignment onto the flat layout wants
  it, and place it there.
Poses are projected into the network view with the observation's camera (perception.camera).
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np

from models.action import Action, PixelPose, Primitive
from models.dataset import ActionRecord
from perception.camera import angle_to_rotation_index, world_to_pixel
from world.interfaces import GroundTruth
from world.types import Observation


class Annotator(abc.ABC):
    """Observation (+ simulation truth) -> Action, or None when it cannot label this scene."""

    @abc.abstractmethod
    def annotate(self, obs: Observation, truth: GroundTruth | None) -> Action | None: ...


def annotation_record(obs: Observation, action: Action, episode_id: str, after: Observation | None = None,
                      reward: float | None = None, provenance: str = "annotated", **extra) -> ActionRecord:
    """The dataset record of one labelled (or executed) action."""
    return ActionRecord(action.primitive, ActionRecord.poses_of(action), reward, provenance, obs.gray,
                        obs.depth_m, None if after is None else after.gray, None if after is None else after.depth_m,
                        episode_id, extra=dict(extra))


def signed_area_xy(nodes: np.ndarray, triangles: np.ndarray) -> float:
    a, b, c = (nodes[triangles[:, i], :2] for i in range(3))
    return float(0.5 * np.sum((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])))


def smoothness(truth: GroundTruth) -> float:
    tri = truth.triangles()
    flat = signed_area_xy(truth.flat_node_positions(), tri)
    return signed_area_xy(truth.node_positions(), tri) / flat if flat else 0.0


def rigid_align_xy(src: np.ndarray, dst: np.ndarray) -> np.ndarray:
    """Rotation + translation (2D Kabsch) that maps src (N, 2) best onto dst; returns src aligned."""
    mu_s, mu_d = src.mean(0), dst.mean(0)
    U, _, Vt = np.linalg.svd((src - mu_s).T @ (dst - mu_d))
    d = np.sign(np.linalg.det(U @ Vt))
    R = (U @ np.diag([1.0, d]) @ Vt).T
    return (src - mu_s) @ R.T + mu_d


@dataclass(frozen=True)
class OracleParams:
    done_above: float = 0.9  # smoothness at which the garment counts as sufficiently smoothed
    fling_below: float = 0.6  # below this, fling; between the two, pick-and-place
    fling_keypoints: tuple[str, str] | None = None  # e.g. the shoulders; None = corners of the flat layout


class GroundTruthOracle(Annotator):
    def __init__(self, params: OracleParams = OracleParams()):
        self.params = params

    def annotate(self, obs: Observation, truth: GroundTruth | None) -> Action | None:
        if truth is None:
            return None
        s = smoothness(truth)
        if s >= self.params.done_above:
            return Action(Primitive.DONE, None, None, 1.0)
        nodes, flat = truth.node_positions(), truth.flat_node_positions()
        px = world_to_pixel(nodes, obs.intrinsics, obs.T_world_camera)  # (N, 2)
        centre = px.mean(axis=0)
        if s < self.params.fling_below:
            kp = truth.keypoints()
            names = self.params.fling_keypoints
            if names and all(n in kp for n in names):
                a, b = world_to_pixel(np.stack([kp[n] for n in names]), obs.intrinsics, obs.T_world_camera)
            else:
                i, j = flat_corners(flat[:, :2])
                a, b = px[i], px[j]
            p1, p2 = (self._pose(p, centre - p, obs) for p in (a, b))
            if p1 is None or p2 is None:
                return None
            return Action(Primitive.FLING, p1, p2, 1.0 - s, ("left", "right") if p1.u <= p2.u else ("right", "left"))
        target = rigid_align_xy(flat[:, :2], nodes[:, :2])  # where each node should lie
        k = int(np.argmax(np.linalg.norm(nodes[:, :2] - target, axis=1)))
        tgt_px = world_to_pixel(np.array([[*target[k], flat[k, 2]]]), obs.intrinsics, obs.T_world_camera)[0]
        pick = self._pose(px[k], tgt_px - px[k], obs)
        place = self._pose(tgt_px, tgt_px - px[k], obs)
        if pick is None or place is None:
            return None
        return Action(Primitive.PICK_AND_PLACE, pick, place, 1.0 - s)

    @staticmethod
    def _pose(p: np.ndarray, push: np.ndarray, obs: Observation) -> PixelPose | None:
        u, v = float(p[0]), float(p[1])
        if not (0 <= u <= obs.intrinsics.width - 1 and 0 <= v <= obs.intrinsics.height - 1):
            return None
        theta = math.atan2(push[0], -push[1])  # clockwise from image-up
        return PixelPose(int(round(u)), int(round(v)), int(angle_to_rotation_index(theta)))


def flat_corners(flat_xy: np.ndarray) -> tuple[int, int]:
    """Indices of the two corners at the +principal-axis end of a flat layout (e.g. a towel's short side)."""
    c = flat_xy - flat_xy.mean(0)
    _, vecs = np.linalg.eigh(c.T @ c)
    e1, e2 = vecs[:, 1], vecs[:, 0]  # major, minor axis
    a, b = c @ e1, c @ e2
    return int(np.argmax(a + b)), int(np.argmax(a - b))
