"""Baseline policies with the same interface as :class:`~models.policy.BiMaMaPolicy`.

- :class:`MaxValueMapPolicy`: the paper's "Max Value Map" ablation (facts §1.8 item 12): no pair head; pose 1 is
  the argmax of map 1, pose 2 the argmax of map 2 after blanking a disc (32 px for fling-like primitives, 4 px
  otherwise) around pose 1 in every rotation channel. Next-best candidates blank pose 1's pixel (all rotations) and
  repeat. The reference's ablation ignores the reachability masks (``use_reach=False`` does too); by default each
  map is masked by its arm's reach, for both arm assignments (map 1 left x map 2 right, map 1 right x map 2 left),
  as the learned policy's maps are: unmasked, the CPU checkpoint's place map peaks outside the arms' reach and
  every one of a step's candidates is refused (docs/models.md).
- :class:`OnlyFlingsPolicy`: the BiMaMa policy restricted to flings; it still stops when the head says
  "sufficiently smoothed".
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import torch

from models.action import PRIMITIVE_DECODERS, WIDE_PRIMITIVES, Action, PixelPose, Primitive
from models.errors import ConfigError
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
                 done_threshold: float | str | None = FROM_CHECKPOINT, use_reach: bool = True):
        self.done_threshold = resolve_done_threshold(net, done_threshold)
        self.runner, self.cfg, self.max_candidates = NetRunner(net, precision), net.cfg, max_candidates
        self.use_reach = use_reach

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
        if not self.use_reach or reach is None:
            return Proposal(prim, probs, self._candidates(prim, heat1, heat2, radius), self.max_candidates)
        reach = np.asarray(reach, bool)
        if reach.shape[0] != 2 or reach.shape[-2:] != heat1.shape[1:]:
            raise ConfigError("reach", reach.shape, f"masks must be (2, {R}, H, W) or (2, H, W) bool")
        m_left, m_right = (np.broadcast_to(reach[i], heat1.shape) for i in (0, 1))
        return Proposal(prim, probs, self._masked_candidates(prim, heat1, heat2, m_left, m_right, radius),
                        self.max_candidates)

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

    def _masked_candidates(self, prim, heat1, heat2, m_left, m_right, radius: float) -> Iterator[Action]:
        """The same rule inside the arms' reach: for each assignment (pose 1 by the left arm and pose 2 by the right,
        then the other way round) map 1 masked by pose 1's arm and map 2 by pose 2's; each candidate is the better
        of the two assignments' next, and only that one's pose 1 is blanked."""
        R, H, W = heat1.shape
        sides = [(("left", "right"), np.where(m_left, heat1, -1.0), np.where(m_right, heat2, -1.0)),
                 (("right", "left"), np.where(m_right, heat1, -1.0), np.where(m_left, heat2, -1.0))]

        def best(h1, h2):
            h, v, u = np.unravel_index(int(np.argmax(h1)), h1.shape)
            if h1[h, v, u] <= 0:
                return None
            other = np.where(_disc(H, W, u, v, radius)[None], -1.0, h2)
            g, w, z = np.unravel_index(int(np.argmax(other)), other.shape)
            if other[g, w, z] <= 0:
                return None
            return float(np.sqrt(h1[h, v, u] * other[g, w, z])), (h, v, u), (g, w, z)

        nxt = [best(h1, h2) for _, h1, h2 in sides]
        for rank in range(self.max_candidates):
            k = max((i for i in (0, 1) if nxt[i] is not None), key=lambda i: nxt[i][0], default=None)
            if k is None:
                return
            score, (h, v, u), (g, w, z) = nxt[k]
            arms, h1, h2 = sides[k]
            yield Action(prim, PixelPose(int(u), int(v), int(h)), PixelPose(int(z), int(w), int(g)), score, arms,
                         rank)
            h1[:, v, u] = -1.0
            nxt[k] = best(h1, h2)


class OnlyFlingsPolicy(BiMaMaPolicy):
    name = "only_flings"

    def choose_primitive(self, probs: np.ndarray) -> Primitive:
        done = choose_with_done_threshold(probs, self.done_threshold) == Primitive.DONE
        return Primitive.DONE if done else Primitive.FLING
