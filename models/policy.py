"""The Policy interface, candidate selection, input preprocessing and the BiMaMa-Net inference policy.

A policy turns an observation (+ reachability masks) into a :class:`Proposal`: the chosen primitive and an
iterator of :class:`~models.action.Action` candidates, best first, so the caller can take the next one when IK or a
collision check rejects a candidate (facts §1.8).
"""

from __future__ import annotations

import abc
import contextlib
import random
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import torch

from models.action import PRIMITIVE_DECODERS, PRIMITIVES, Action, PixelPose, Primitive
from models.errors import ConfigError
from models.network import BiMaMaNet
from models.sampling import descriptors, sample_without_replacement, unravel
from world.types import Observation

DEPTH_FAR_M, DEPTH_NEAR_M = 1.25, 0.85  # depth normalisation range (facts §1.1)


def normalise_depth(depth_m: np.ndarray) -> np.ndarray:
    """Metres -> [0, 1], near = 1; invalid (0) counts as far."""
    d = np.where(depth_m > 0, depth_m, DEPTH_FAR_M).astype(np.float32)
    return np.clip((DEPTH_FAR_M - d) / (DEPTH_FAR_M - DEPTH_NEAR_M), 0.0, 1.0)


def preprocess(obs: Observation | np.ndarray) -> torch.Tensor:
    """Observation (or a prepared (2, H, W) float array) -> network input (1, 2, H, W) float32."""
    if isinstance(obs, Observation):
        img = np.stack([obs.gray.astype(np.float32) / 255.0, normalise_depth(obs.depth_m)])
    else:
        img = np.asarray(obs, dtype=np.float32)
    return torch.from_numpy(np.ascontiguousarray(img))[None]


def full_masks(num_rotations: int, height: int, width: int) -> np.ndarray:
    """All-reachable masks (2 arms, R, H, W) bool: the default for tests and for an uncalibrated robot."""
    return np.ones((2, num_rotations, height, width), dtype=bool)


@dataclass(frozen=True)
class Max:
    """Best first (the reference's demo mode)."""

    def order(self, scores: np.ndarray) -> Iterator[int]:
        yield from (int(i) for i in np.argsort(-scores, kind="stable"))


@dataclass(frozen=True)
class TopN:
    """Uniform choice among the ``n`` best remaining, repeatedly (the reference's data-collection mode, n = 20)."""

    n: int = 20
    seed: int | None = None

    def order(self, scores: np.ndarray) -> Iterator[int]:
        rng = random.Random(self.seed)
        remaining = [int(i) for i in np.argsort(-scores, kind="stable")]
        while remaining:
            yield remaining.pop(rng.randrange(min(self.n, len(remaining))))


@dataclass
class Proposal:
    """The chosen primitive, the head's probabilities (PRIMITIVES order) and candidates, best first."""

    primitive: Primitive
    primitive_probs: np.ndarray | None
    candidates: Iterator[Action]
    n_candidates: int
    info: dict = field(default_factory=dict)

    def __iter__(self) -> Iterator[Action]:
        return self.candidates

    def __next__(self) -> Action:
        return next(self.candidates)

    def best(self) -> Action:
        return next(self.candidates)


class Policy(abc.ABC):
    """Observation -> Proposal. ``reach``: (2 arms [left, right], R, H, W) bool masks; None = all reachable.
    ``primitive`` forces the primitive (e.g. the executive re-asks for a fling after a failed fling-to-fold)."""

    name: str = "policy"

    @abc.abstractmethod
    def propose(self, obs: Observation | np.ndarray, reach: np.ndarray | None = None, *,
                primitive: Primitive | None = None) -> Proposal: ...

    def act(self, obs, reach=None, *, primitive=None) -> Action:
        return self.propose(obs, reach, primitive=primitive).best()


def done_proposal(probs: np.ndarray | None) -> Proposal:
    score = float(probs[PRIMITIVES.index(Primitive.DONE)]) if probs is not None else 1.0
    return Proposal(Primitive.DONE, probs, iter([Action(Primitive.DONE, None, None, score)]), 1)


class NetRunner:
    """Runs BiMaMa-Net for inference: fp32 or bf16 autocast, optional torch.compile, decoders on demand."""

    PRECISIONS = ("fp32", "bf16")

    def __init__(self, net: BiMaMaNet, precision: str = "fp32", compile: bool = False):
        if precision not in self.PRECISIONS:
            raise ConfigError("precision", precision, f"valid choices: {', '.join(self.PRECISIONS)}")
        self.net, self.precision, self.cfg = net.eval(), precision, net.cfg
        self.channels_last = precision == "bf16" or compile
        if self.channels_last:
            self.net = self.net.to(memory_format=torch.channels_last)
        wrap = torch.compile if compile else (lambda m: m)
        self.encoder = wrap(self.net.encoder)
        self.decoders = {name: wrap(d) for name, d in self.net.decoders.items()}

    def _autocast(self):
        if self.precision == "bf16":
            return torch.autocast("cpu", dtype=torch.bfloat16)
        return contextlib.nullcontext()

    @torch.inference_mode()
    def encode(self, x: torch.Tensor) -> tuple[list[torch.Tensor], np.ndarray]:
        """Features and primitive probabilities (B, 5)."""
        if self.channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        with self._autocast():
            feats = self.encoder(x)
            logits = self.net.classify(feats)
        return feats, torch.softmax(logits.float(), dim=1).numpy()

    @torch.inference_mode()
    def decode(self, feats: list[torch.Tensor], name: str) -> torch.Tensor:  # (B, R + E, H, W) float32
        with self._autocast():
            out = self.decoders[name](feats)
        return out.float().contiguous()

    @torch.inference_mode()
    def pair_scores(self, d1: torch.Tensor, d2: torch.Tensor) -> torch.Tensor:  # (N,) in [0, 1], fp32
        return torch.sigmoid(self.net.pair_head(d1, d2))


class BiMaMaPolicy(Policy):
    """The learned policy (facts §1.8): primitive from the head, masked sampling, all cross pairs scored at once."""

    name = "bimama"

    def __init__(self, net: BiMaMaNet, *, samples_per_map: int = 150, selection=Max(), precision: str = "fp32",
                 compile: bool = False, seed: int | None = None):
        self.runner = NetRunner(net, precision, compile)
        self.cfg = net.cfg
        self.samples_per_map, self.selection = samples_per_map, selection
        self.generator = torch.Generator()
        self.generator.manual_seed(seed if seed is not None else random.SystemRandom().randrange(2**63))

    def choose_primitive(self, probs: np.ndarray) -> Primitive:
        return PRIMITIVES[int(np.argmax(probs))]

    def propose(self, obs, reach=None, *, primitive=None) -> Proposal:
        x = preprocess(obs)
        feats, probs = self.runner.encode(x)
        probs = probs[0]
        prim = primitive if primitive is not None else self.choose_primitive(probs)
        if prim == Primitive.DONE:
            return done_proposal(probs)
        names = PRIMITIVE_DECODERS[prim]
        outs = {n: self.runner.decode(feats, n)[0] for n in dict.fromkeys(names)}  # lazy: only what prim needs
        return self.pairs_proposal(prim, probs, outs[names[0]], outs[names[1]], reach)

    def pairs_proposal(self, prim: Primitive, probs, out1: torch.Tensor, out2: torch.Tensor, reach) -> Proposal:
        """Sample 4 masked maps, score every cross pair (1L x 2R, then 1R x 2L) in one batch."""
        R, (H, W) = self.cfg.num_rotations, out1.shape[1:]
        reach = full_masks(R, H, W) if reach is None else np.asarray(reach)
        if reach.shape[0] != 2 or reach.shape[-2:] != (H, W):
            raise ConfigError("reach", reach.shape, f"masks must be (2, {R}, {H}, {W}) or (2, {H}, {W}) bool")
        m_left, m_right = (torch.from_numpy(np.broadcast_to(reach[i], (R, H, W)).astype(np.float32)) for i in (0, 1))
        heat1, heat2 = torch.sigmoid(out1[:R]), torch.sigmoid(out2[:R])
        k, g = self.samples_per_map, self.generator
        i1l = sample_without_replacement((heat1 * m_left) ** 2, k, g)
        i2r = sample_without_replacement((heat2 * m_right) ** 2, k, g)
        i1r = sample_without_replacement((heat1 * m_right) ** 2, k, g)
        i2l = sample_without_replacement((heat2 * m_left) ** 2, k, g)
        first = torch.cat([i1l.repeat_interleave(len(i2r)), i1r.repeat_interleave(len(i2l))])
        second = torch.cat([i2r.repeat(len(i1l)), i2l.repeat(len(i1r))])
        n_a = len(i1l) * len(i2r)
        if len(first) == 0:
            return Proposal(prim, probs, iter(()), 0, {"reason": "no reachable non-zero value-map entry"})
        with torch.inference_mode():
            scores = self.runner.pair_scores(descriptors(out1, first, R), descriptors(out2, second, R)).numpy()
        return Proposal(prim, probs, self._candidates(prim, scores, first, second, n_a, (R, H, W)), len(scores))

    def _candidates(self, prim, scores, first, second, n_a, shape) -> Iterator[Action]:
        h1, v1, u1 = (t.numpy() for t in unravel(first, shape))
        h2, v2, u2 = (t.numpy() for t in unravel(second, shape))
        for rank, i in enumerate(self.selection.order(scores)):
            arms = ("left", "right") if i < n_a else ("right", "left")
            yield Action(prim, PixelPose(int(u1[i]), int(v1[i]), int(h1[i])),
                         PixelPose(int(u2[i]), int(v2[i]), int(h2[i])), float(scores[i]), arms, rank)
