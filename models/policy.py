"""The Policy interface, candidate selection, input preprocessing and the BiMaMa-Net inference policy.

A policy turns an observation (+ reachability masks) into a :class:`Proposal`: the chosen primitive and an
iterator of :class:`~models.action.Action` candidates, best first, so the caller can take the next one when IK or a
collision check rejects a candidate (facts §1.8).
"""

from __future__ import annotations

import abc
import contextlib
import copy
import random
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F
from torch.nn.utils.fusion import fuse_conv_bn_eval

from models.action import PRIMITIVE_DECODERS, PRIMITIVES, Action, PixelPose, Primitive
from models.errors import ConfigError
from models.network import BiMaMaNet, Bottleneck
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

    head: int = 64  # sort only the best few first; the full sort runs only if the caller needs more

    def order(self, scores: np.ndarray) -> Iterator[int]:
        if len(scores) > self.head:
            top = np.argpartition(-scores, self.head)[:self.head]
            top = top[np.argsort(-scores[top])]
            yield from (int(i) for i in top)
            seen = set(top.tolist())
            yield from (int(i) for i in np.argsort(-scores, kind="stable") if int(i) not in seen)
        else:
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


FROM_CHECKPOINT = "checkpoint"
DONE_INDEX = PRIMITIVES.index(Primitive.DONE)


def resolve_done_threshold(net: BiMaMaNet, done_threshold) -> float | None:
    """``"checkpoint"``: the calibrated threshold stored with the weights (``net.policy_config["done_threshold"]``,
    set by ``load_checkpoint``; ``models.calibrate`` writes it), else None; None: the plain argmax rule."""
    if isinstance(done_threshold, str):
        if done_threshold != FROM_CHECKPOINT:
            raise ConfigError("done_threshold", done_threshold, f"a float in (0, 1], None or {FROM_CHECKPOINT!r}")
        t = (getattr(net, "policy_config", None) or {}).get("done_threshold")
        return None if t is None else float(t)
    if done_threshold is not None and not 0.0 < float(done_threshold) <= 1.0:
        raise ConfigError("done_threshold", done_threshold, "a float in (0, 1]")
    return None if done_threshold is None else float(done_threshold)


def choose_with_done_threshold(probs: np.ndarray, threshold: float | None) -> Primitive:
    """Argmax, except that Sufficiently Smoothed needs P(done) >= ``threshold`` (when set): below it the best
    other primitive; at or above it done, whatever the others say."""
    if threshold is None:
        return PRIMITIVES[int(np.argmax(probs))]
    if probs[DONE_INDEX] >= threshold:
        return Primitive.DONE
    others = np.array(probs, dtype=np.float64)
    others[DONE_INDEX] = -np.inf
    return PRIMITIVES[int(np.argmax(others))]


def done_proposal(probs: np.ndarray | None) -> Proposal:
    score = float(probs[PRIMITIVES.index(Primitive.DONE)]) if probs is not None else 1.0
    return Proposal(Primitive.DONE, probs, iter([Action(Primitive.DONE, None, None, score)]), 1)


def fold_batchnorm(net: BiMaMaNet) -> BiMaMaNet:
    """An eval-mode copy of ``net`` with every Conv2d -> BatchNorm2d pair fused into one biased Conv2d."""
    net = copy.deepcopy(net).eval()
    for module in net.modules():
        if isinstance(module, Bottleneck):
            for i in (1, 2, 3):
                conv, bn = getattr(module, f"conv{i}"), getattr(module, f"bn{i}")
                setattr(module, f"conv{i}", fuse_conv_bn_eval(conv, bn))
                setattr(module, f"bn{i}", nn.Identity())
        elif isinstance(module, nn.Sequential):
            for i in range(len(module) - 1):
                if isinstance(module[i], nn.Conv2d) and isinstance(module[i + 1], nn.BatchNorm2d):
                    module[i] = fuse_conv_bn_eval(module[i], module[i + 1])
                    module[i + 1] = nn.Identity()
    return net


class NetRunner:
    """Runs BiMaMa-Net for inference: fp32 or bf16 autocast, optional torch.compile, decoders on demand."""

    PRECISIONS = ("fp32", "bf16")

    def __init__(self, net: BiMaMaNet, precision: str = "fp32", compile: bool = False, fold_bn: bool = True):
        if precision not in self.PRECISIONS:
            raise ConfigError("precision", precision, f"valid choices: {', '.join(self.PRECISIONS)}")
        self.precision, self.cfg = precision, net.cfg
        # A private inference copy: BatchNorm folded into the convolutions (exact in eval mode), so later
        # changes to ``net`` (training) are not seen -- build a new runner/policy after loading new weights.
        self.net = fold_batchnorm(net) if fold_bn else net.eval()
        self.channels_last = precision == "bf16" or compile
        if self.channels_last:
            self.net = self.net.to(memory_format=torch.channels_last)
        # inductor "freezing": constant-fold the weights and pre-pack them for oneDNN (inference only)
        wrap = (lambda m: torch.compile(m, options={"freezing": True})) if compile else (lambda m: m)
        self.encoder = wrap(self.net.encoder)
        self.decoders = {name: wrap(d) for name, d in self.net.decoders.items()}
        self._pair = self._fold_pair_head()  # the private copy's weights are fixed: fold once

    @torch.no_grad()
    def _fold_pair_head(self) -> tuple[torch.Tensor, ...]:
        """The pair head with each eval-mode BatchNorm folded into the following linear layer:
        (W1, b1, W2, b2, w3, b3), W2 / b2 / w3 in bf16 under bf16."""
        l1, _, bn1, l2, _, bn2, l3 = self.net.pair_head.mlp
        s1 = bn1.weight / torch.sqrt(bn1.running_var + bn1.eps)
        s2 = bn2.weight / torch.sqrt(bn2.running_var + bn2.eps)
        w2, b2 = l2.weight * s1[None], l2.bias + l2.weight @ (bn1.bias - bn1.running_mean * s1)
        w3, b3 = l3.weight * s2[None], l3.bias + l3.weight @ (bn2.bias - bn2.running_mean * s2)
        if self.precision == "bf16":
            w2, b2, w3 = (t.to(torch.bfloat16) for t in (w2, b2, w3))
        return l1.weight.detach(), l1.bias.detach(), w2.T.contiguous(), b2, w3[0].contiguous(), b3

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
    def pair_grid(self, da: torch.Tensor, db: torch.Tensor) -> torch.Tensor:
        """Pair-head values (sigmoid) of every (a, b) pair, a-major: (Na, D), (Nb, D) -> (Na * Nb,).

        Same function as ``net.pair_head`` in eval mode, evaluated cheaply: the first layer is split into
        W_a d_a + W_b d_b (computed once per descriptor, then broadcast), and each eval-mode BatchNorm is folded
        into the following linear layer. With bf16 the two big matmuls run in bfloat16.
        """
        w1, b1, w2t, b2, w3, b3 = self._pair
        D = da.shape[1]
        a = da @ w1[:, :D].T + b1
        b = db @ w1[:, D:].T
        if self.precision == "bf16":  # the (Na * Nb, hidden) activations stay bf16: half the memory traffic
            a, b = a.to(torch.bfloat16), b.to(torch.bfloat16)
        h = F.leaky_relu_((a[:, None, :] + b[None, :, :]).reshape(-1, a.shape[1]))  # (Na * Nb, hidden)
        z = F.leaky_relu_(torch.addmm(b2, h, w2t))
        return torch.sigmoid((z @ w3).float() + b3)


class BiMaMaPolicy(Policy):
    """The learned policy (facts §1.8): primitive from the head, masked sampling, all cross pairs scored at once."""

    name = "bimama"

    def __init__(self, net: BiMaMaNet, *, samples_per_map: int = 150, selection=Max(), precision: str = "fp32",
                 compile: bool = False, seed: int | None = None, keep_maps: bool = False,
                 done_threshold: float | str | None = FROM_CHECKPOINT):
        self.done_threshold = resolve_done_threshold(net, done_threshold)
        self.runner = NetRunner(net, precision, compile)
        self.cfg = net.cfg
        self.samples_per_map, self.selection = samples_per_map, selection
        self.keep_maps = keep_maps  # put the two sigmoid value maps (R, H, W) into Proposal.info["value_maps"]
        self.rng = np.random.default_rng(seed)

    def choose_primitive(self, probs: np.ndarray) -> Primitive:
        return choose_with_done_threshold(probs, self.done_threshold)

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
        m_left, m_right = (np.broadcast_to(reach[i], (R, H, W)) for i in (0, 1))
        w1 = torch.sigmoid(out1[:R]).square_().numpy()  # (sigmoid x mask)^2 = sigmoid^2 x mask (binary mask)
        w2 = w1 if out2 is out1 else torch.sigmoid(out2[:R]).square_().numpy()
        k, g = self.samples_per_map, self.rng
        i1l, i2r, i1r, i2l = (torch.from_numpy(sample_without_replacement(w * m, k, g, copy=False))
                              for w, m in ((w1, m_left), (w2, m_right), (w1, m_right), (w2, m_left)))
        first = torch.cat([i1l.repeat_interleave(len(i2r)), i1r.repeat_interleave(len(i2l))])
        second = torch.cat([i2r.repeat(len(i1l)), i2l.repeat(len(i1r))])
        n_a = len(i1l) * len(i2r)
        if len(first) == 0:
            return Proposal(prim, probs, iter(()), 0, {"reason": "no reachable non-zero value-map entry"})
        with torch.inference_mode():
            scores = torch.cat([self.runner.pair_grid(descriptors(out1, i1l, R), descriptors(out2, i2r, R)),
                                self.runner.pair_grid(descriptors(out1, i1r, R), descriptors(out2, i2l, R))])
        info = {}
        if self.keep_maps:
            v1 = np.sqrt(w1)
            info["value_maps"] = (v1, v1 if w2 is w1 else np.sqrt(w2))
        return Proposal(prim, probs, self._candidates(prim, scores.numpy(), first, second, n_a, (R, H, W)),
                        len(scores), info)

    def _candidates(self, prim, scores, first, second, n_a, shape) -> Iterator[Action]:
        h1, v1, u1 = (t.numpy() for t in unravel(first, shape))
        h2, v2, u2 = (t.numpy() for t in unravel(second, shape))
        for rank, i in enumerate(self.selection.order(scores)):
            arms = ("left", "right") if i < n_a else ("right", "left")
            yield Action(prim, PixelPose(int(u1[i]), int(v1[i]), int(h1[i])),
                         PixelPose(int(u2[i]), int(v2[i]), int(h2[i])), float(scores[i]), arms, rank)
