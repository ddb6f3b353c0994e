"""Do a checkpoint's fling poses land on the garment? (issue #7: the failure that made every grasp miss.)

``python -m models.mask_check --data DIR --checkpoint A.pt [--checkpoint B.pt ...]`` evaluates each checkpoint on the
held-out records of DIR (the sha256(episode) test split, never trained on; Sufficiently Smoothed records skipped),
with the primitive forced to fling and the motion layer's reachability masks, as the policy runs in the loop:

- ``argmax_on``: share of observations whose best pair has BOTH poses on the garment mask;
- ``top5_on``: share of the poses of the 5 best pairs on the mask;
- ``sample_on``: share of the sampling law (sigmoid^2 x reachability, summed over rotations) on the mask, i.e. the
  chance that one of the 150 drawn points per map lies on the garment;
- ``labels_on`` (reference): share of the annotator's own pick/fling poses on the mask;
- ``label_px``: on fling-labelled records, the mean distance (256x192 px) from the best pair to the annotator's
  pair (matched either way round).

The mask is the perception segmentation of the grey image, dilated by ``--tol`` px (default 4: the annotator puts
the grasp pixel 3 px outside the edge point, so the gripper's push ends on it). Prints one line per checkpoint and,
last, one JSON object.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np


def garment_mask(gray: np.ndarray, tol_px: int) -> np.ndarray:
    from perception.segmentation import segment

    m = segment(gray).mask.astype(np.uint8)
    if tol_px > 0:
        m = cv2.dilate(m, cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * tol_px + 1, 2 * tol_px + 1)))
    return m.astype(bool)


def small_grid(mask: np.ndarray, h: int, w: int) -> np.ndarray:
    """Sample a full-size (..., H, W) array at the centres of an h x w grid (as ``ResizedPolicy`` does)."""
    H, W = mask.shape[-2:]
    rows = np.clip(np.floor((np.arange(h) + 0.5) * H / h).astype(int), 0, H - 1)
    cols = np.clip(np.floor((np.arange(w) + 0.5) * W / w).astype(int), 0, W - 1)
    return mask[..., rows, :][..., cols]


def on_mask(pose, mask: np.ndarray) -> bool:
    return bool(mask[int(pose.v), int(pose.u)])


def sample_share(value_map: np.ndarray, reach_arm: np.ndarray, mask_small: np.ndarray) -> float:
    """Share of sigmoid^2 x reach mass (R, h, w) that lies on the mask (h, w)."""
    w = np.square(value_map) * np.broadcast_to(reach_arm, value_map.shape)
    total = float(w.sum())
    return float((w * mask_small[None]).sum() / total) if total > 0 else 0.0


def label_distance(action, poses) -> float:
    a = np.array([[action.pose1.u, action.pose1.v], [action.pose2.u, action.pose2.v]], float)
    b = np.asarray(poses, float)[:, :2]
    return float(min(np.linalg.norm(a - b, axis=1).mean(), np.linalg.norm(a - b[::-1], axis=1).mean()))


def evaluate(ckpt: Path, records: list, reach: np.ndarray, tol_px: int, seed: int = 0) -> dict:
    from models.action import Primitive
    from models.checkpoint import load_checkpoint
    from models.policy import BiMaMaPolicy
    from models.scaled import at_network_size

    net, _ = load_checkpoint(ckpt)
    policy = at_network_size(BiMaMaPolicy(net, seed=seed, keep_maps=True), net)
    h, w = net.cfg.image_height, net.cfg.image_width
    reach_small = small_grid(reach, h, w)
    rows = {"argmax_on": [], "top5_on": [], "sample_on": [], "label_px": []}
    for rec in records:
        mask = garment_mask(rec.before_gray, tol_px)
        x = rec.image().transpose(2, 0, 1).astype(np.float32) / 255.0
        prop = policy.propose(x, reach, primitive=Primitive.FLING)
        cands = [a for _, a in zip(range(5), prop)]
        if not cands:
            rows["argmax_on"].append(0.0)
            continue
        best = cands[0]
        rows["argmax_on"].append(float(on_mask(best.pose1, mask) and on_mask(best.pose2, mask)))
        rows["top5_on"].append(float(np.mean([on_mask(p, mask) for a in cands for p in (a.pose1, a.pose2)])))
        vm = prop.info.get("value_maps")
        if vm is not None:
            ms = small_grid(mask, h, w)
            rows["sample_on"].append(0.5 * (sample_share(vm[0], reach_small[0], ms)
                                            + sample_share(vm[0], reach_small[1], ms)))
        if rec.primitive == Primitive.FLING and len(rec.poses) == 2:
            rows["label_px"].append(label_distance(best, rec.poses))
    out = {k: round(float(np.mean(v)), 4) if v else None for k, v in rows.items()}
    out["n"] = len(records)
    return out


def label_share(records: list, tol_px: int) -> float:
    """Reference: share of the annotator's own posed labels that lie on the (dilated) mask."""
    hits = [bool(garment_mask(r.before_gray, tol_px)[int(round(p[1])), int(round(p[0]))])
            for r in records for p in r.poses]
    return round(float(np.mean(hits)), 4) if hits else float("nan")


def heldout_records(data: Path) -> list:
    from models.action import Primitive
    from models.trainset import open_dataset, split_indices

    ds = open_dataset(data)
    _, test = split_indices(ds)
    return [r for r in (ds[i] for i in test) if r.primitive != Primitive.DONE]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m models.mask_check", description=__doc__.splitlines()[0])
    ap.add_argument("--data", required=True, type=Path)
    ap.add_argument("--checkpoint", action="append", required=True, type=Path)
    ap.add_argument("--tol", type=int, default=4, help="mask dilation in 256x192 px")
    ap.add_argument("--threads", type=int, default=1, help="torch threads (2 is 5-10x slower on the shared machine)")
    a = ap.parse_args(argv)
    import logging

    import torch

    from models.errors import ModelsError
    from skills.motion.reachability import load_or_build

    logging.basicConfig(level=logging.ERROR)
    torch.set_num_threads(a.threads)
    try:
        records = heldout_records(a.data)
        reach = load_or_build()
        res = {"labels_on": label_share(records, a.tol)}
        print(f"annotator labels on the mask: {res['labels_on']} ({len(records)} held-out records)")
        for ck in a.checkpoint:
            res[str(ck)] = r = evaluate(ck, records, reach, a.tol)
            print(f"{str(ck):50s} n {r['n']:3d}  argmax_on {r['argmax_on']}  top5_on {r['top5_on']}  "
                  f"sample_on {r['sample_on']}  label_px {r['label_px']}", flush=True)
    except ModelsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    print(json.dumps({"data": str(a.data), "tol_px": a.tol, **res}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
