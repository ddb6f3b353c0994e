"""BiMaMa-Net inference benchmark: ms per action (image -> first candidate), batch 1, CPU.

Per config (paper, cpu) and thread count (2 = the default figure, 1 = reported too):
- full fp32:     eager fp32, all five decoders run (what the reference does), pick-and-place pairs
- lazy fp32:     eager fp32, only the decoders the primitive needs (pick-and-place: 2; fling: 1)
- lazy bf16:     lazy + bf16 autocast (AMX) + channels_last
- compiled:      lazy bf16 under torch.compile (inductor); compile time reported separately
Each figure is the median (and min) of --repeats runs after warm-up, on random weights and a random image; the
sampling + 45,000-pair scoring is included. The paper reports 126 ms per action on an RTX 2080 Ti.

    python benchmarks/inference.py [--repeats 20] [--threads 2,1] [--configs paper,cpu] [--no-compile]

The LAST line is one JSON object with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time
from pathlib import Path

# benchmarks/ holds scripts named like packages (benchmarks/perception.py): keep it off the import path
_HERE = Path(__file__).resolve().parent
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _HERE] + [str(_HERE.parent)]

import numpy as np  # noqa: E402
import torch  # noqa: E402

from models.action import PRIMITIVE_DECODERS, Primitive  # noqa: E402
from models.config import get_config  # noqa: E402
from models.network import DECODERS, BiMaMaNet  # noqa: E402
from models.policy import BiMaMaPolicy  # noqa: E402

PAPER_GPU_MS = 126.0


class FullDecodePolicy(BiMaMaPolicy):
    """Non-lazy baseline: decodes all five maps every time, as the reference network does."""

    def propose(self, obs, reach=None, *, primitive=None):
        from models.policy import preprocess
        feats, probs = self.runner.encode(preprocess(obs))
        outs = {n: self.runner.decode(feats, n)[0] for n in DECODERS}
        names = PRIMITIVE_DECODERS[primitive]
        return self.pairs_proposal(primitive, probs[0], outs[names[0]], outs[names[1]], reach)


def time_policy(policy, image, primitive, repeats: int, warmup: int = 2) -> dict:
    for _ in range(warmup):
        policy.propose(image, primitive=primitive).best()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        policy.propose(image, primitive=primitive).best()
        wall.append((time.perf_counter() - t0) * 1e3)
        cpu.append((time.process_time() - c0) * 1e3)
    return {"median": statistics.median(wall), "min": min(wall), "cpu_median": statistics.median(cpu)}


def agreement(net, image) -> dict:
    """Max |sigmoid(value map)| difference to eager fp32 (random weights), pick map."""
    from models.policy import NetRunner
    x = torch.from_numpy(image)[None]
    ref = NetRunner(net, "fp32")
    f, _ = ref.encode(x)
    base = torch.sigmoid(ref.decode(f, "pick")[0, :20])
    bf = NetRunner(net, "bf16")
    f, _ = bf.encode(x)
    d = float((torch.sigmoid(bf.decode(f, "pick")[0, :20]) - base).abs().max())
    net.to(memory_format=torch.contiguous_format)
    return {"bf16_max_abs_diff": d}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=20)
    ap.add_argument("--threads", default="2,1")
    ap.add_argument("--configs", default="paper,cpu")
    ap.add_argument("--no-compile", action="store_true")
    a = ap.parse_args()
    threads = [int(t) for t in a.threads.split(",")]
    image = np.random.default_rng(0).random((2, 192, 256)).astype(np.float32)
    pnp, fling = Primitive.PICK_AND_PLACE, Primitive.FLING
    results, rows = {"reference_gpu_ms": PAPER_GPU_MS}, []
    load_before = os.getloadavg()[0]
    for name in a.configs.split(","):
        torch.manual_seed(0)
        net = BiMaMaNet(get_config(name)).eval()
        results[f"{name}_check"] = agreement(net, image)
        for nt in threads:
            torch.set_num_threads(nt)
            sfx = "" if nt == 2 else f"_{nt}t"
            variants = [("full fp32 (5 decoders)", "ms", FullDecodePolicy(net, seed=0), pnp),
                        ("lazy fp32 (pick-and-place)", "lazy_ms", BiMaMaPolicy(net, seed=0), pnp),
                        ("lazy fp32 (fling)", "lazy_fling_ms", BiMaMaPolicy(net, seed=0), fling),
                        ("lazy bf16 (pick-and-place)", "bf16_ms", BiMaMaPolicy(net, precision="bf16", seed=0), pnp),
                        ("lazy bf16 (fling)", "bf16_fling_ms", BiMaMaPolicy(net, precision="bf16", seed=0), fling)]
            for label, key, pol, prim in variants:
                r = time_policy(pol, image, prim, a.repeats)
                results[f"{name}_{key}{sfx}"] = round(r["median"], 1)
                rows.append((name, nt, label, r))
                net.to(memory_format=torch.contiguous_format)
            if not a.no_compile:
                torch._dynamo.reset()
                pol = BiMaMaPolicy(net, precision="bf16", compile=True, seed=0)
                t0 = time.perf_counter()
                for prim in (pnp, fling):
                    pol.propose(image, primitive=prim).best()
                results[f"{name}_compile_s{sfx}"] = round(time.perf_counter() - t0, 1)
                for label, key, prim in (("compiled bf16 (pick-and-place)", "compiled_ms", pnp),
                                         ("compiled bf16 (fling)", "compiled_fling_ms", fling)):
                    r = time_policy(pol, image, prim, a.repeats)
                    results[f"{name}_{key}{sfx}"] = round(r["median"], 1)
                    rows.append((name, nt, label, r))
                net.to(memory_format=torch.contiguous_format)
    results["load_avg_before"], results["load_avg_after"] = round(load_before, 2), round(os.getloadavg()[0], 2)
    print(f"{'config':6} {'thr':>3}  {'variant':32} {'median ms':>10} {'min ms':>8} {'cpu ms':>8}   (paper: "
          f"{PAPER_GPU_MS} ms on an RTX 2080 Ti)")
    for name, nt, label, r in rows:
        print(f"{name:6} {nt:>3}  {label:32} {r['median']:>10.1f} {r['min']:>8.1f} {r['cpu_median']:>8.1f}")
    print(f"load average before/after: {load_before:.2f} / {os.getloadavg()[0]:.2f} (2 cores shared by other agents)")
    print(json.dumps(results))


if __name__ == "__main__":
    main()
