"""Head-only fine-tune of a checkpoint (``python -m models.collect finetune-head CKPT --data DIR``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def finetune_head(ckpt: Path, data: Path, epochs: int, seed: int = 0, out: Path | None = None) -> dict:
    """Retrain only the primitive head (frozen encoder, class-balanced CE, augmented) of a checkpoint in place.

    Why: with the reference's class weights (done x 16) and a few hundred steps, the joint loss (value maps ~1e5
    x the classification term) leaves a head that answers one class; the head alone is cheap to fit."""
    import torch
    from torch.nn import functional as F

    from models.action import PRIMITIVES
    from models.checkpoint import load_checkpoint, save_checkpoint
    from models.train import _batches
    from models.trainset import TrainingSet, open_dataset, split_indices

    torch.manual_seed(seed)
    net, info = load_checkpoint(ckpt)
    ds = open_dataset(data)
    tr, te = split_indices(ds)
    counts = np.bincount([PRIMITIVES.index(ds[i].primitive) for i in tr], minlength=len(PRIMITIVES))
    weight = torch.tensor(np.where(counts > 0, counts.sum() / np.maximum(counts, 1) / (counts > 0).sum(), 0.0),
                          dtype=torch.float32)
    head = net.classifier
    opt = torch.optim.Adam(head.parameters(), lr=3e-3)
    rng, hist = np.random.default_rng(seed), []

    def accuracy(idx):
        net.eval()
        with torch.no_grad():
            hits = [(net.classify(net.encode(b["image"])).argmax(1) == b["primitive"]).float()
                    for b in _batches(TrainingSet(ds, idx, net.cfg, False), 16, False, rng)]
        return float(torch.cat(hits).mean()) if hits else float("nan")

    before = {"train_accuracy": accuracy(tr), "test_accuracy": accuracy(te)}
    train_set = TrainingSet(ds, tr, net.cfg, True, seed)
    for epoch in range(epochs):
        net.eval()
        head.train()
        for b in _batches(train_set, 16, True, rng):
            with torch.no_grad():
                feats = net.encode(b["image"])
            loss = F.cross_entropy(head(feats[-1]), b["primitive"], weight=weight)
            opt.zero_grad()
            loss.backward()
            opt.step()
        hist.append(loss.item())
    after = {"train_accuracy": accuracy(tr), "test_accuracy": accuracy(te)}
    metrics = dict(info.get("metrics", {}))
    metrics["head_finetune"] = {"epochs": epochs, "seed": seed, "before": before, "after": after,
                                "class_counts": counts.tolist(), "last_loss": hist[-1] if hist else None}
    save_checkpoint(out or ckpt, net.eval(), manifest=info.get("manifest"), metrics=metrics, epoch=info.get("epoch", 0))
    return metrics["head_finetune"]
