"""BiMaMa-Net training loss (facts §1.9): 5 weighted value-map BCE terms, the 8-pair descriptor loss and the
weighted primitive classification.
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

from models.action import PRIMITIVE_DECODERS, PRIMITIVES, Primitive
from models.network import DECODERS, BiMaMaNet
from models.sampling import descriptors, sample_with_replacement
from models.targets import gt_heatmaps, map_targets

CLASS_WEIGHTS = (1.0, 1.2, 2.0, 8.0, 16.0)  # fling, f2f, pick-and-place, drag, done
SELF_SUPERVISED_CLASS_WEIGHT = 0.01
CLASS_LOSS_SCALE = 80.0
PAIR_LOSS_SCALE = 2500.0
# (descriptor 1 source, descriptor 2 source, positive?) for the 8 pairs per sample.
PAIRS = (("h11", "h21", True), ("h12", "h22", True), ("h11", "p21", False), ("p11", "h21", False),
         ("p12", "h22", False), ("p11", "p21", False), ("p12", "p22", False), ("h12", "h11", False))


def bimama_loss(net: BiMaMaNet, batch: dict, offset: float = 0.0, generator: torch.Generator | None = None
                ) -> tuple[torch.Tensor, dict[str, float]]:
    """Total loss and its parts. batch: image (B, 2, H, W), primitive (B,), poses (B, 2, 3), reward (B,),
    annotated (B,) bool. ``offset`` flattens the predicted-point distribution sqrt(sigmoid + offset)."""
    logits, outs = net(batch["image"], DECODERS)
    B, _, H, W = batch["image"].shape
    R = net.cfg.num_rotations
    g1, g2 = gt_heatmaps(batch["primitive"], batch["poses"], R, H, W)
    parts = {}
    for name, (target, weight) in map_targets(batch["primitive"], batch["annotated"], batch["reward"], g1, g2).items():
        bce = F.binary_cross_entropy_with_logits(outs[name][:, :R], target, reduction="none")
        parts[f"map_{name}"] = (bce * weight).sum(dim=(1, 2, 3)).mean()
    parts["pair"] = PAIR_LOSS_SCALE * pair_loss(net.pair_head, outs, batch, g1, g2, R, offset, generator)
    ce = F.cross_entropy(logits, batch["primitive"], weight=torch.tensor(CLASS_WEIGHTS), reduction="none")
    ann_w = torch.where(batch["annotated"], 1.0, SELF_SUPERVISED_CLASS_WEIGHT)
    parts["class"] = CLASS_LOSS_SCALE * (ce * ann_w).mean()
    total = sum(parts.values())
    metrics = {k: float(v.detach()) for k, v in parts.items()}
    metrics["accuracy"] = float((logits.argmax(1) == batch["primitive"]).float().mean())
    metrics["loss"] = float(total.detach())
    return total, metrics


def pair_loss(pair_head, outs: dict[str, torch.Tensor], batch: dict, g1: torch.Tensor, g2: torch.Tensor, R: int,
              offset: float, generator) -> torch.Tensor:
    """Mean BCE over B x 8 descriptor pairs: 2 GT-GT positives (target = reward), 6 negatives."""
    d1s, d2s, targets = [], [], []
    for b, p_idx in enumerate(batch["primitive"].tolist()):
        prim = PRIMITIVES[p_idx]
        if prim in PRIMITIVE_DECODERS and prim != Primitive.DRAG:
            n1, n2 = PRIMITIVE_DECODERS[prim]
            pred1, pred2 = outs[n1][b], outs[n2][b]
        else:  # drag and done: all-zero predictions (no gradient), as the reference
            pred1 = pred2 = torch.zeros_like(outs["fling"][b]).detach()
        gt = torch.stack([g1[b], g2[b]]).reshape(2, -1) + 1e-18
        pr = torch.stack([pred1[:R], pred2[:R]]).detach()
        pr = torch.sqrt(torch.sigmoid(pr) + offset).reshape(2, -1)
        h = sample_with_replacement(gt, 2, generator)  # (2 maps, 2 points)
        p = sample_with_replacement(pr, 2, generator)
        idx = {"h11": (0, h[0, 0]), "h12": (0, h[0, 1]), "h21": (1, h[1, 0]), "h22": (1, h[1, 1]),
               "p11": (0, p[0, 0]), "p12": (0, p[0, 1]), "p21": (1, p[1, 0]), "p22": (1, p[1, 1])}
        maps = (pred1, pred2)

        def desc(key):
            m, i = idx[key]
            return descriptors(maps[m], i.reshape(1), R)

        for a, c, positive in PAIRS:  # the last pair ("h12", "h11") takes both points on map 1
            d1s.append(desc(a))
            d2s.append(desc(c))
            targets.append(float(batch["reward"][b]) if positive else 0.0)
    logits = pair_head(torch.cat(d1s), torch.cat(d2s))
    return F.binary_cross_entropy_with_logits(logits, torch.tensor(targets))
