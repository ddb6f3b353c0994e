"""Planning benchmark: wall time to plan a typical two-arm primitive end to end (IK + TOPP-RA + checks), and to
build the reachability masks.

    python benchmarks/planning.py [--runs 60] [--skip-masks] [--zone 0.02]

Each primitive is also planned with its lift and carry waypoints blended (``Waypoint.zone_m``, default the
reference's z20 = 0.02 m; ``--zone 0`` skips it): the robot time of both and their ratio, primitive by primitive.
Prints a table, then (last line) one JSON object: plan_ms_median, plan_ms_p95, mask_build_s, ...
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from skills.motion import (FULL_SPEED, HALF_SPEED, MOVE_CLOTH_SPEED, MotionError, Waypoint,  # noqa: E402
                           grasp_sequence, planner_for)
from skills.motion.poses import lifted  # noqa: E402
from world.types import HOME_Q  # noqa: E402


def primitive(rng) -> list[Waypoint]:
    """Bimanual pick-and-place (7 waypoints): approach, tilt, push-in grasp, lift, carry, lower, retreat."""
    x, y = rng.uniform(0.35, 0.55), rng.uniform(0.08, 0.25)
    yaw = rng.uniform(0.6, 1.0) * np.pi * rng.choice([-1, 1])
    gl, gr = grasp_sequence(x, y, 0.045, yaw), grasp_sequence(x, -y, 0.045, -yaw)
    dx = rng.uniform(-0.15, 0.1)
    carry = []
    for g in (gl, gr):
        T = lifted(g["grasp"], 0.10)
        T[0, 3] += dx
        carry.append(T)
    return [Waypoint(gl["approach"], gr["approach"], FULL_SPEED, "approach"),
            Waypoint(gl["tilt"], gr["tilt"], HALF_SPEED, "tilt"),
            Waypoint(gl["grasp"], gr["grasp"], HALF_SPEED, "push-in"),
            Waypoint(lifted(gl["grasp"], 0.10), lifted(gr["grasp"], 0.10), MOVE_CLOTH_SPEED, "lift"),
            Waypoint(carry[0], carry[1], MOVE_CLOTH_SPEED, "carry"),
            Waypoint(lifted(carry[0], -0.07), lifted(carry[1], -0.07), HALF_SPEED, "lower"),
            Waypoint(lifted(carry[0], 0.05), lifted(carry[1], 0.05), FULL_SPEED, "retreat")]


def _phase_timers(mp) -> dict[str, list]:
    """Wrap the planner's three stages with CPU timers (this thread's time): line tracking (IK), TOPP-RA timing,
    the limit check. Returns {name: [seconds accumulated]} (reset it per plan)."""
    import skills.motion.planner as planner_mod

    acc = {"ik": [0.0], "timing": [0.0], "check": [0.0]}

    def timed(fn, key):
        def run(*a, **k):
            t = time.thread_time()
            try:
                return fn(*a, **k)
            finally:
                acc[key][0] += time.thread_time() - t
        return run

    planner_mod.track_line = timed(planner_mod.track_line, "ik")
    planner_mod.time_path = timed(planner_mod.time_path, "timing")
    mp.checker.check = timed(mp.checker.check, "check")
    return acc


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=60)
    ap.add_argument("--skip-masks", action="store_true", help="do not rebuild the reachability masks")
    ap.add_argument("--zone", type=float, default=0.02,
                    help="blend radius (m) at the lift and carry waypoints for the blended plans (0: none)")
    args = ap.parse_args(argv)
    if not args.zone >= 0:
        ap.error(f"--zone must be a distance >= 0 (m), got {args.zone}")
    t0 = time.perf_counter()
    mp = planner_for()
    init_ms = (time.perf_counter() - t0) * 1e3
    rng = np.random.default_rng(0)
    prims = [primitive(rng) for _ in range(args.runs)]
    for p in prims[:3]:  # warm-up
        try:
            mp.plan_cartesian(p, HOME_Q)
        except MotionError:
            pass
    phases = _phase_timers(mp)
    times, cpu, durations, fails, planned = [], [], [], [], {}  # planned: primitive index -> robot time
    split = {k: [] for k in phases}
    for i, p in enumerate(prims):
        for k in phases:
            phases[k][0] = 0.0
        t, c = time.perf_counter(), time.process_time()
        try:
            tr = mp.plan_cartesian(p, HOME_Q)
        except MotionError as e:
            fails.append(type(e).__name__)
            continue
        times.append((time.perf_counter() - t) * 1e3)
        cpu.append((time.process_time() - c) * 1e3)
        durations.append(tr.duration_s)
        planned[i] = tr.duration_s
        for k in phases:
            split[k].append(phases[k][0] * 1e3)
    times = np.array(times)
    blended, blend_ratio, blend_ms = [], [], []
    if args.zone > 0:  # the same primitives, lift -> carry -> lower passed without stopping
        for i, d in planned.items():
            q = [dataclasses.replace(w, zone_m=args.zone) if w.label in ("lift", "carry") else w for w in prims[i]]
            t = time.perf_counter()
            try:
                tr = mp.plan_cartesian(q, HOME_Q)
            except MotionError as e:
                fails.append(f"blended {type(e).__name__}")
                continue
            blend_ms.append((time.perf_counter() - t) * 1e3)
            blended.append(tr.duration_s)
            blend_ratio.append(tr.duration_s / d)
    load = os.getloadavg()[0]
    mask_s = mask_cpu_s = None
    if not args.skip_masks:
        import tempfile

        from skills.motion.reachability import load_or_build
        with tempfile.TemporaryDirectory() as d:
            t, c = time.perf_counter(), time.process_time()
            masks = load_or_build(mp, cache_dir=d, rebuild=True)
            mask_s, mask_cpu_s = time.perf_counter() - t, time.process_time() - c
        mask_fill = float(masks.mean())
    print(f"{'figure':32s} value")
    print(f"{'planner construction (ms)':32s} {init_ms:.0f}")
    print(f"{'primitives planned / refused':32s} {len(times)} / {len(fails)} {sorted(set(fails))}")
    print(f"{'plan time median (ms)':32s} {np.median(times):.1f}")
    print(f"{'plan time p95 (ms)':32s} {np.percentile(times, 95):.1f}")
    print(f"{'plan CPU time median (ms)':32s} {np.median(cpu):.1f}   (load average {load:.1f} on {os.cpu_count()} cores)")
    print(f"{'  of which CPU (ms, medians)':32s} " + ", ".join(f"{k} {np.median(v):.1f}" for k, v in split.items()))
    print(f"{'robot time per primitive (s)':32s} {np.median(durations):.2f}")
    if blended:
        print(f"{'  lift/carry blended z=' + format(args.zone, 'g'):32s} {np.median(blended):.2f}   (ratio to "
              f"stopping, per primitive: median {np.median(blend_ratio):.3f}, max {np.max(blend_ratio):.3f}; "
              f"plan {np.median(blend_ms):.1f} ms)")
    if mask_s is not None:
        print(f"{'mask build, 2 x 20 masks (s)':32s} {mask_s:.1f} wall, {mask_cpu_s:.1f} CPU "
              f"(reachable fraction {mask_fill:.2f})")
    print(json.dumps({"plan_ms_median": round(float(np.median(times)), 2),
                      "plan_ms_p95": round(float(np.percentile(times, 95)), 2),
                      "mask_build_s": None if mask_s is None else round(mask_s, 1),
                      "plan_cpu_ms_median": round(float(np.median(cpu)), 2),
                      "mask_build_cpu_s": None if mask_s is None else round(mask_cpu_s, 1),
                      "plan_cpu_ms_p95": round(float(np.percentile(cpu, 95)), 2),
                      **{f"{k}_cpu_ms_median": round(float(np.median(v)), 2) for k, v in split.items()},
                      "load_average": round(load, 1),
                      "planned": len(times), "refused": len(fails),
                      "robot_time_s_median": round(float(np.median(durations)), 3),
                      "blend_zone_m": args.zone,
                      "robot_time_s_median_blended": round(float(np.median(blended)), 3) if blended else None,
                      "blend_time_ratio_median": round(float(np.median(blend_ratio)), 4) if blended else None}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
