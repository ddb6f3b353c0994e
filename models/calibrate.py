"""Calibrate the "Sufficiently Smoothed" decision of a checkpoint on held-out data (issue #7).

The primitive head's argmax declares done on flat-looking but folded-over states (the post-fling states the
smoothing loop meets; its done examples are mostly flat scenes). The fix: done only when P(done) >= a threshold
chosen on held-out observations whose ground-truth smoothness is known, stored in the checkpoint's ``policy``
entry (``BiMaMaPolicy(done_threshold="checkpoint")``, the default, reads it). Below the threshold the policy
takes the best other primitive.

Held-out observations (never trained on):
- the sha256(episode) test split of the dataset (label: the annotator's, done = smoothness >= 0.9);
- optionally, smoothing-loop rollouts of this checkpoint (``benchmarks/policy_quality.py --never-done --jsonl``,
  on seeds disjoint from the benchmark's): every observed state with its P(done) and ground-truth smoothness.

Rule: the smallest threshold >= 0.5 at which at most ``max_false_done`` of the not-smoothed held-out states
would be declared done (midway to the next smoothed state's probability above it, when there is one).

    python -m models.calibrate CKPT --data DIR [--rollouts R.jsonl ...] [--max-false-done 0.02] [--write]
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import cv2
import numpy as np

SMOOTHED_AT = 0.9  # the annotator's done rule (models.collect.AnnotatorParams.done_above)
MIN_THRESHOLD = 0.5  # at or above 0.5 a threshold only ever removes argmax "done" decisions


def head_probabilities(net, images: list[np.ndarray], batch: int = 16) -> np.ndarray:
    """(N, 5) primitive probabilities for full-size (2, H, W) float inputs, resized to the network view as
    ``models.scaled`` does."""
    import torch

    from models.policy import NetRunner

    runner, cfg = NetRunner(net), net.cfg
    out = []
    for s in range(0, len(images), batch):
        xs = []
        for x in images[s:s + batch]:
            if x.shape[1:] != (cfg.image_height, cfg.image_width):
                x = cv2.resize(np.ascontiguousarray(x.transpose(1, 2, 0)), (cfg.image_width, cfg.image_height),
                               interpolation=cv2.INTER_AREA).transpose(2, 0, 1)
            xs.append(np.ascontiguousarray(x, dtype=np.float32))
        _, probs = runner.encode(torch.from_numpy(np.stack(xs)))
        out.append(probs)
    return np.concatenate(out) if out else np.zeros((0, 5))


def dataset_points(net, root: str | Path) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """(probabilities (N, 5), smoothed, kind) of the dataset's held-out split."""
    from models.action import Primitive
    from models.policy import normalise_depth
    from models.trainset import open_dataset, split_indices

    ds = open_dataset(root)
    _, test = split_indices(ds)
    recs = [ds[i] for i in test]
    imgs = [np.stack([r.before_gray.astype(np.float32) / 255.0, normalise_depth(r.before_depth_m)]) for r in recs]
    smoothed = np.array([r.primitive == Primitive.DONE for r in recs])
    kinds = [f"{r.extra.get('kind', '?')}{'+after' if r.extra.get('step', 0) else ''}" for r in recs]
    return head_probabilities(net, imgs), smoothed, kinds


def rollout_points(paths: list[str | Path], policy: str = "bimama") -> tuple[np.ndarray, np.ndarray]:
    """(probabilities (N, 5), smoothed) of every state of the rollouts' episodes (``probs``, ``smooth``)."""
    p, y = [], []
    for path in paths:
        for line in Path(path).read_text().splitlines():
            if not line.strip():
                continue
            e = json.loads(line)
            if e.get("policy") != policy or "probs" not in e:
                continue
            for pd, s in zip(e["probs"], e["smooth"]):
                if pd is not None:
                    p.append(pd)
                    y.append(s >= SMOOTHED_AT)
    return np.array(p, dtype=float).reshape(-1, 5), np.array(y, dtype=bool)


def choose_threshold(p: np.ndarray, smoothed: np.ndarray, max_false_done: float = 0.02) -> float:
    """The smallest threshold >= 0.5 whose false-done share among the not-smoothed states is <= max_false_done.
    ``p``: P(done) per state."""
    neg = np.sort(p[~smoothed])[::-1]
    k = int(np.floor(max_false_done * len(neg)))
    if k >= len(neg) or neg[k] < MIN_THRESHOLD:
        return MIN_THRESHOLD
    above = p[smoothed & (p > neg[k])]
    t = 0.5 * (neg[k] + above.min()) if len(above) else float(np.nextafter(neg[k], 2.0))
    return float(min(max(t, MIN_THRESHOLD), 1.0))


def rates(probs: np.ndarray, smoothed: np.ndarray, threshold: float | None) -> dict:
    """Declared-done shares: among smoothed states (recall) and not-smoothed ones (false done). None = argmax."""
    from models.action import Primitive
    from models.policy import choose_with_done_threshold

    done = np.array([choose_with_done_threshold(q, threshold) == Primitive.DONE for q in probs], dtype=bool)
    return {"n_smoothed": int(smoothed.sum()), "n_not": int((~smoothed).sum()),
            "recall": round(float(done[smoothed].mean()), 4) if smoothed.any() else None,
            "false_done": round(float(done[~smoothed].mean()), 4) if (~smoothed).any() else None}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m models.calibrate", description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("--data", required=True, help="dataset directory (its sha256(episode) test split is used)")
    ap.add_argument("--rollouts", nargs="*", default=[], help="policy_quality --never-done JSONL files")
    ap.add_argument("--max-false-done", type=float, default=0.02)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--write", action="store_true", help="store the threshold in the checkpoint's policy entry")
    a = ap.parse_args(argv)
    import torch

    from models.checkpoint import load_checkpoint, set_policy_config
    from models.errors import ModelsError

    torch.set_num_threads(a.threads)
    if not 0.0 <= a.max_false_done < 1.0:
        print(f"error: --max-false-done {a.max_false_done}: expected a share in [0, 1)", file=sys.stderr)
        return 2
    try:
        net, _ = load_checkpoint(a.checkpoint)
        p_d, y_d, kinds = dataset_points(net, a.data)
    except ModelsError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    for f in a.rollouts:
        if not Path(f).is_file():
            print(f"error: --rollouts {f}: no such file", file=sys.stderr)
            return 2
    p_r, y_r = rollout_points(a.rollouts)
    from models.policy import DONE_INDEX

    p, y = np.concatenate([p_d, p_r]), np.concatenate([y_d, y_r])
    t = choose_threshold(p[:, DONE_INDEX], y, a.max_false_done)
    rows = {}
    for name, (pp, yy) in {"dataset": (p_d, y_d), "rollouts": (p_r, y_r), "all": (p, y)}.items():
        if len(pp):
            rows[name] = {"argmax": rates(pp, yy, None), "calibrated": rates(pp, yy, t)}
    print(f"done calibration of {a.checkpoint}: threshold {t:.4f} (max false-done {a.max_false_done})")
    print(f"{'held-out set':10s} {'rule':10s} {'smoothed':>8s} {'not':>5s} {'recall':>7s} {'false done':>10s}")
    for name, r in rows.items():
        for rule, v in r.items():
            print(f"{name:10s} {rule:10s} {v['n_smoothed']:8d} {v['n_not']:5d} {str(v['recall']):>7s} "
                  f"{str(v['false_done']):>10s}")
    neg_kinds = {}
    for pd, yy, k in zip(p_d, y_d, kinds):
        if not yy:
            neg_kinds.setdefault(k, []).append(round(float(pd[DONE_INDEX]), 3))
    top = {k: max(v) for k, v in neg_kinds.items()}
    summary = {"checkpoint": a.checkpoint, "done_threshold": round(t, 4), "max_false_done": a.max_false_done,
               "max_p_done_not_smoothed_by_kind": top, **{f"{n}_{rule}": v for n, r in rows.items()
                                                         for rule, v in r.items()}}
    if a.write:
        set_policy_config(a.checkpoint, {"done_threshold": round(t, 4), "calibration": {
            "rule": f"smallest t >= 0.5 with false-done share <= {a.max_false_done} on held-out states",
            "data": str(a.data), "rollouts": [str(f) for f in a.rollouts],
            "dataset": rows.get("dataset"), "rollout_states": rows.get("rollouts")}})
        summary["written"] = True
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    sys.exit(main())
