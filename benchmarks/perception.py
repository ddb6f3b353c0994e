"""Perception timings at 256x192: segmentation + coverage, template registration, fold-line geometry.

    python benchmarks/perception.py [--repeats 5]

Frames: synthetic sim-like frames (warped shirt template, depth, an arm, speckle) and the authors' real frames.
Prints a table of medians; the LAST line is one JSON object. Goals: segment <= 5 ms, register <= 50 ms,
fold geometry <= 10 ms per line.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

# This file is named like the package it measures: keep its own folder off the import path.
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import numpy as np  # noqa: E402

from perception.folding import plan_fold  # noqa: E402
from perception.frames import load_frame  # noqa: E402
from perception.instructions import load_instruction  # noqa: E402
from perception.registration import RegisterParams, choose_alternative, register  # noqa: E402
from perception.segmentation import SegmentParams, coverage, segment_observation  # noqa: E402
from perception.synthetic import synthetic_frame, warp_params  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / "tests" / "data" / "speedfolding"


CPU_MS: dict[str, list[float]] = {"segment": [], "register": [], "fold": []}


def timed(fn, repeats: int, key: str) -> tuple[float, object]:
    """Median wall ms over ``repeats``; the median CPU (process) ms goes to CPU_MS[key]. On a shared machine wall
    time includes waiting for a core; CPU time is what the call itself costs."""
    wall, cpu = [], []
    out = None
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    CPU_MS[key].append(float(np.median(cpu)) * 1e3)
    return float(np.median(wall)) * 1e3, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    shirt = load_instruction(DATA / "shirt.json")
    rng = np.random.default_rng(0)
    frames = []
    for i in range(8):
        s = np.log(rng.uniform(0.8, 1.0))
        A = warp_params(shirt, [0, 0, rng.uniform(-np.pi, np.pi), s, s + rng.uniform(-0.05, 0.05),
                                rng.uniform(-0.05, 0.05)], rng.uniform([110, 85], [146, 105]))
        frames.append(("sim", synthetic_frame(shirt, A, seed=i, arm_u=float(rng.uniform(30, 226)), speckle=0.3)))
    for p in sorted(DATA.glob("*-before-color.jpeg")):
        frames.append(("real", load_frame(p)))
    register(segment_observation(frames[0][1]), shirt)  # warm the template cache

    rows = []
    for kind, obs in frames:
        params = SegmentParams(exclude_bottom_rows=8) if kind == "real" else SegmentParams()
        seg_ms, seg = timed(lambda: (lambda s: (s, coverage(s, shirt.flat_area_net_px)))(
            segment_observation(obs, params)), args.repeats, "segment")
        seg, cov = seg
        reg_ms, reg = timed(lambda: register(seg, shirt, RegisterParams(seed=0)), args.repeats, "register")
        _, alt = choose_alternative(shirt, reg)
        fold = [timed(lambda: plan_fold(seg, ln), args.repeats, "fold")[0] for ln in alt.lines]
        rows.append((kind, seg_ms, reg_ms, float(np.median(fold)), cov, reg.iou))

    print(f"{'frame':>6} {'segment ms':>11} {'register ms':>12} {'fold ms':>8} {'coverage':>9} {'IoU':>6}")
    for kind, a, b, c, cov, iou in rows:
        print(f"{kind:>6} {a:11.2f} {b:12.1f} {c:8.2f} {cov:9.3f} {iou:6.3f}")
    r = np.array([x[1:] for x in rows], float)
    res = {"segment_ms": round(float(np.median(r[:, 0])), 3), "register_ms": round(float(np.median(r[:, 1])), 2),
           "fold_geometry_ms": round(float(np.median(r[:, 2])), 3),
           "register_ms_p90": round(float(np.percentile(r[:, 1], 90)), 2),
           "segment_cpu_ms": round(float(np.median(CPU_MS["segment"])), 3),
           "register_cpu_ms": round(float(np.median(CPU_MS["register"])), 2),
           "fold_geometry_cpu_ms": round(float(np.median(CPU_MS["fold"])), 3),
           "register_iou_sim_median": round(float(np.median([x[5] for x in rows if x[0] == "sim"])), 4),
           "register_iou_real_median": round(float(np.median([x[5] for x in rows if x[0] == "real"])), 4),
           "frames": len(rows), "repeats": args.repeats, "machine": platform.machine(),
           "load_avg_1min": round(os.getloadavg()[0], 2), "note": "medians; wall on a shared 2-core machine"}
    print(f"CPU-time medians: segment {res['segment_cpu_ms']} ms, register {res['register_cpu_ms']} ms, "
          f"fold geometry {res['fold_geometry_cpu_ms']} ms (load average {res['load_avg_1min']})")
    print("goals: segment <= 5 ms, register <= 50 ms, fold geometry <= 10 ms")
    print(json.dumps(res))


if __name__ == "__main__":
    main()
