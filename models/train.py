"""Training loop: Adam 4e-4 (weight decay 1e-6), exponential LR decay 0.97 per epoch, batch 8, best-on-test
checkpoint (facts §2.6). Prints a simple progress bar to stderr (no tqdm dependency)."""

from __future__ import annotations

import json
import logging
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from models.checkpoint import save_checkpoint
from models.config import NetConfig
from models.dataset import ActionRecord
from models.errors import DatasetError
from models.losses import bimama_loss
from models.network import BiMaMaNet
from models.trainset import TrainingSet, split_indices

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class TrainParams:
    epochs: int = 100
    batch_size: int = 8
    lr: float = 4e-4
    weight_decay: float = 1e-6
    lr_gamma: float = 0.97  # per epoch
    augment: bool = True
    anneal_offset: bool = False  # predicted-point offset max(2 - 0.2 * epoch, 0) (reference "-t embedding")
    channels_last: bool = True  # NHWC: ~9x faster grouped-conv backward on CPU (measured 15.2 s -> 1.8 s a batch)
    seed: int = 0


class Progress:
    """``epoch 2/10 [#######.......] 14/28 loss 1234.5`` on one line of stderr."""

    def __init__(self, total: int, label: str, stream=sys.stderr, width: int = 24):
        self.total, self.label, self.stream, self.width, self.t0 = total, label, stream, width, time.time()

    def update(self, n: int, **values) -> None:
        filled = int(self.width * n / max(self.total, 1))
        vals = " ".join(f"{k} {v:.4g}" for k, v in values.items())
        self.stream.write(f"\r{self.label} [{'#' * filled}{'.' * (self.width - filled)}] {n}/{self.total} "
                          f"{vals} ({time.time() - self.t0:.0f} s)")
        self.stream.flush()

    def close(self) -> None:
        self.stream.write("\n")


def _batches(ds: TrainingSet, batch_size: int, shuffle: bool, rng: np.random.Generator,
             channels_last: bool = False):
    order = rng.permutation(len(ds)) if shuffle else np.arange(len(ds))
    for s in range(0, len(order), batch_size):
        items = [ds[int(i)] for i in order[s:s + batch_size]]
        batch = {k: torch.stack([it[k] for it in items]) for k in items[0]}
        if channels_last:
            batch["image"] = batch["image"].contiguous(memory_format=torch.channels_last)
        yield batch


def train(records: Sequence[ActionRecord], cfg: NetConfig, params: TrainParams, out: str | Path,
          manifest: dict | None = None, net: BiMaMaNet | None = None, progress: bool = True) -> dict:
    """Train on ``records`` and write the best checkpoint to ``out``; returns the metrics."""
    if len(records) == 0:
        raise DatasetError(getattr(records, "root", "<records>"), "no training actions")
    torch.manual_seed(params.seed)
    rng = np.random.default_rng(params.seed)
    train_idx, test_idx = split_indices(records)
    if not train_idx:
        train_idx, test_idx = test_idx, []
    train_set = TrainingSet(records, train_idx, cfg, params.augment, params.seed)
    test_set = TrainingSet(records, test_idx, cfg, False)
    net = net or BiMaMaNet(cfg)
    cl = params.channels_last
    if cl:
        net = net.to(memory_format=torch.channels_last)
    opt = torch.optim.Adam(net.parameters(), lr=params.lr, weight_decay=params.weight_decay)
    sched = torch.optim.lr_scheduler.ExponentialLR(opt, gamma=params.lr_gamma)
    gen = torch.Generator().manual_seed(params.seed)
    best, history = math.inf, []
    n_batches = math.ceil(len(train_set) / params.batch_size)
    for epoch in range(params.epochs):
        offset = max(2.0 - 0.2 * epoch, 0.0) if params.anneal_offset else 0.0
        net.train()
        bar = Progress(n_batches, f"epoch {epoch + 1}/{params.epochs}") if progress else None
        losses = []
        for i, batch in enumerate(_batches(train_set, params.batch_size, True, rng, cl)):
            if len(batch["primitive"]) < 2:  # BatchNorm needs two samples
                continue
            loss, m = bimama_loss(net, batch, offset, gen)
            opt.zero_grad()
            loss.backward()
            opt.step()
            losses.append(m["loss"])
            if bar:
                bar.update(i + 1, loss=m["loss"])
        if bar:
            bar.close()
        sched.step()
        row = {"epoch": epoch + 1, "train_loss": float(np.mean(losses)) if losses else math.nan,
               "lr": opt.param_groups[0]["lr"]}
        if len(test_set):
            row.update(evaluate(net, test_set, params.batch_size, gen, cl))
        history.append(row)
        score = row.get("test_loss", row["train_loss"])
        log.info("epoch %d: %s", epoch + 1, row)
        if progress:  # one line per epoch, so a run stopped early still has its history in the log
            print("epoch_row " + json.dumps(row), file=sys.stderr, flush=True)
        if score < best:
            best = score
            save_checkpoint(out, net, manifest=manifest,
                            metrics={"best": row, "history": history, "params": asdict(params),
                                     "n_train": len(train_set), "n_test": len(test_set)}, epoch=epoch + 1)
    return {"best": best, "history": history, "n_train": len(train_set), "n_test": len(test_set)}


@torch.no_grad()
def evaluate(net: BiMaMaNet, ds: TrainingSet, batch_size: int, gen, channels_last: bool = False) -> dict:
    net.eval()
    rows = [bimama_loss(net, b, 0.0, gen)[1]
            for b in _batches(ds, batch_size, False, np.random.default_rng(0), channels_last)]
    return {"test_loss": float(np.mean([r["loss"] for r in rows])),
            "test_accuracy": float(np.mean([r["accuracy"] for r in rows]))}
