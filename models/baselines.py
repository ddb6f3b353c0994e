"""Baseline policies with the same interface as :class:`~models.policy.BiMaMaPolicy`.

- :class:`MaxValueMapPolicy`: the paper's "Max Value Map" ablation (facts §1.8 item 12): no pair head and no
  reachability masks; pose 1 is the argmax of map 1, pose 2 the argmax of map 2 after blanking a disc (32 px for
  fling-like primitives, 4 px otherwise) around pose 1 in every rotation channel. Next-best candidates blank pose 1's
  pixel (all rotations) and repeat.
- :class:`OnlyFlingsPolicy`: the BiMaMa policy restricted to flings; it still stops when the head says
  "sufficiently smoothed".
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch

from models.action import PRIMITIVE_DECODERS, WIDE_PRIMITIVES, Action, PixelPose, Primitive
from models.network import BiMaMaNet
from models.policy import (FROM_CHECKPOINT, BiMaMaPolicy, NetRunner, Policy, Proposal, choose_with_done_threshold,
                           done_proposal, preprocess, resolve_done_threshold)

WIDE_RADIUS_PX, NARROW_RADIUS_PX = 32, 4


def _disc(H: int, W: int, u: int, v: int, r: float) -> np.ndarray:  # (H, W) bool
    rows, cols = np.ogrid[:H, :W]
    return (cols - u) ** 2 + (rows - v) ** 2 <= r * r


def arms_by_side(p1: PixelPose, p2: PixelPose) -> tuple[str, str]:
    """The left arm works on the image-left side."""
    return ("left", "right") if p1.u <= p2.u else ("right", "left")


class MaxValueMapPolicy(Policy):
    name = "max_value_map"

    def __init__(self, net: BiMaMaNet, *, precision: str = "fp32", max_candidates: int = 50,
                 done_threshold: float | str | None = FROM_CHECKPOINT):
        self.done_threshold = resolve_done_threshold(net, done_threshold)
        self.runner, self.cfg, self.max_candidates = NetRunner(net, precision), net.cfg, max_candidates

    def propose(self, obs, reach=None, *, primitive=None) -> Proposal:
        feats, probs = self.runner.encode(preprocess(obs))
        probs = probs[0]
        prim = primitive if primitive is not None else choose_with_done_threshold(probs, self.done_threshold)
        if prim == Primitive.DONE:
            return done_proposal(probs)
        names = PRIMITIVE_DECODERS[prim]
        outs = {n: self.runner.decode(feats, n)[0] for n in dict.fromkeys(names)}
        R = self.cfg.num_rotations
        heat1 = torch.sigmoid(outs[names[0]][:R]).numpy()
        heat2 = torch.sigmoid(outs[names[1]][:R]).numpy()
        radius = WIDE_RADIUS_PX if prim in WIDE_PRIMITIVES else NARROW_RADIUS_PX
        return Proposal(prim, probs, self._candidates(prim, heat1, heat2, radius), self.max_candidates)

    def _candidates(self, prim, heat1: np.ndarray, heat2: np.ndarray, radius: float) -> Iterator[Action]:
        R, H, W = heat1.shape
        heat1 = heat1.copy()
        for rank in range(self.max_candidates):
            h, v, u = np.unravel_index(int(np.argmax(heat1)), heat1.shape)
            if heat1[h, v, u] < 0:
                return
            p1 = PixelPose(int(u), int(v), int(h))
            other = np.where(_disc(H, W, u, v, radius)[None], -1.0, heat2)
            h2, v2, u2 = np.unravel_index(int(np.argmax(other)), other.shape)
            p2 = PixelPose(int(u2), int(v2), int(h2))
            yield Action(prim, p1, p2, float(np.sqrt(heat1[h, v, u] * other[h2, v2, u2])), arms_by_side(p1, p2), rank)
            heat1[:, v, u] = -1.0


class OnlyFlingsPolicy(BiMaMaPolicy):
    name = "only_flings"

    def choose_primitive(self, probs: np.ndarray) -> Primitive:
        done = choose_with_done_threshold(probs, self.done_threshold) == Primitive.DONE
        return Primitive.DONE if done else Primitive.FLING
