"""CLI: ``python -m models train --data DIR --config cpu --epochs N --out ckpt.pt`` and
``python -m models info ckpt.pt``. Bad input gives one message on stderr and exit code 2."""

from __future__ import annotations

import argparse
import json
import logging
import sys
from pathlib import Path

from models.config import CONFIGS, get_config
from models.errors import ModelsError


def _cmd_train(a) -> int:
    import torch

    from models.train import TrainParams, train
    from models.trainset import open_dataset

    if a.threads:
        torch.set_num_threads(a.threads)
    overrides = {}
    if a.image_size:
        h, w = (int(x) for x in a.image_size.lower().split("x"))
        overrides = {"image_height": h, "image_width": w}
    cfg = get_config(a.config, **overrides)
    net = None
    if a.init:  # continue from a checkpoint's weights (fresh optimiser; pass --lr to carry on its LR schedule)
        from models.checkpoint import load_checkpoint

        net, _ = load_checkpoint(a.init, expect_config=cfg)
    ds = open_dataset(a.data)
    params = TrainParams(epochs=a.epochs, batch_size=a.batch_size, lr=a.lr, augment=not a.no_augment, seed=a.seed)
    m = train(ds, cfg, params, a.out, manifest=ds.manifest(), net=net)
    print(json.dumps({"out": str(a.out), "best_loss": m["best"], "n_train": m["n_train"], "n_test": m["n_test"],
                      "epochs": len(m["history"])}))
    return 0


def _cmd_info(a) -> int:
    from models.checkpoint import load_checkpoint

    _, info = load_checkpoint(a.checkpoint)
    size_mb = Path(a.checkpoint).stat().st_size / 1e6
    best = info.get("metrics", {}).get("best", {})
    print(f"checkpoint  {a.checkpoint} ({size_mb:.1f} MB)")
    print(f"config      {info['config']['name']} ({info['n_parameters'] / 1e6:.2f} M parameters, "
          f"{info['config']['image_width']}x{info['config']['image_height']} input)")
    print(f"epoch       {info.get('epoch')}  created {info.get('created_utc')}  torch {info.get('torch')}")
    print(f"data        {json.dumps(info.get('manifest', {}))}")
    print(f"best        {json.dumps(best)}")
    if info.get("policy"):
        print(f"policy      {json.dumps(info['policy'])}")
    return 0


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m models", description="BiMaMa-Net training and checkpoints")
    sub = p.add_subparsers(dest="cmd", required=True)
    t = sub.add_parser("train", help="train BiMaMa-Net on a dataset directory (ours or the authors' layout)")
    t.add_argument("--data", required=True, type=Path)
    t.add_argument("--config", default="cpu", help=f"one of: {', '.join(CONFIGS)}")
    t.add_argument("--epochs", type=int, default=100)
    t.add_argument("--out", required=True, type=Path)
    t.add_argument("--batch-size", type=int, default=8)
    t.add_argument("--lr", type=float, default=4e-4)
    t.add_argument("--seed", type=int, default=0)
    t.add_argument("--image-size", help="HxW override of the network view, e.g. 96x128 (multiples of 32)")
    t.add_argument("--no-augment", action="store_true")
    t.add_argument("--threads", type=int, default=0, help="torch threads (0 = torch default)")
    t.add_argument("--init", type=Path, help="start from this checkpoint's weights (its config must match)")
    i = sub.add_parser("info", help="print a checkpoint's config, data manifest and metrics")
    i.add_argument("checkpoint", type=Path)
    a = p.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    try:
        return {"train": _cmd_train, "info": _cmd_info}[a.cmd](a)
    except ModelsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
