"""The turn before folding on the flat towel laid along world x: what it does to the cloth, and its robot time.

    python benchmarks/turn.py [--yaws 1.5708 1.2708 1.8708] [--garment towel]

For each yaw the garment is laid flat at (0.40, 0.0, yaw), seen by the camera, and turned by the first of
``skills.instruction_fold.plan_turn``'s turns that plans (``Move.run_first``); then the arms go home and the cloth
settles. Reported: the turn angle, the garment's depth along world x before and after (ground truth; the fold reach
band is 0.35 m deep), the coverage before and after (the flat garment's own area = 1), robot time of the turn and
wall time. Prints a table; the LAST line is one JSON object (medians over the yaws).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def run_one(garment: str, yaw: float, motion) -> dict:
    from perception.segmentation import segment_observation
    from skills import Home, HomeAction, Move, SkillContext
    from skills.turn import plan_turn
    from world.garments import FlatPose
    from world.sim import make_sim_world

    world = make_sim_world(garment, seed=0)
    try:
        world.lay_flat(FlatPose(0.40, 0.0, yaw))
        ctx = SkillContext(robot=world.robot, motion=motion, world=world, garment=garment)
        X = world.ground_truth.node_positions()
        row = {"yaw": yaw, "depth_before_m": float(np.ptp(X[:, 0])), "coverage_before": world.coverage()}
        obs = world.camera.capture()
        turns, why = plan_turn(segment_observation(obs), obs)
        if not turns:
            return {**row, "ok": False, "why": why}
        w0 = time.perf_counter()
        res = Move().run_first(turns, ctx)
        row.update(ok=res.ok, why=res.message[:80], turn_deg=float(np.degrees(turns[res.details.get("candidate", 0)]
                                                                             .turn_rad)),
                   robot_s=res.robot_time_s, wall_s=time.perf_counter() - w0)
        Home().run(HomeAction(), ctx)
        world.robot.wait(1.0)
        X = world.ground_truth.node_positions()
        row.update(depth_after_m=float(np.ptp(X[:, 0])), coverage_after=world.coverage())
        return row
    finally:
        world.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--garment", default="towel")
    ap.add_argument("--yaws", nargs="*", type=float, default=[np.pi / 2, np.pi / 2 - 0.3, np.pi / 2 + 0.3])
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    from skills.planning import make_motion_backend

    motion = make_motion_backend()
    rows = [run_one(args.garment, y, motion) for y in args.yaws]
    print(f"{'yaw':>6} {'turn deg':>8} {'depth m':>15} {'coverage':>13} {'robot s':>8} {'wall s':>7}  ok")
    for r in rows:
        if "turn_deg" not in r:
            print(f"{r['yaw']:6.2f} {'--':>8} {r['depth_before_m']:6.3f}{'':9} {r['coverage_before']:5.2f}{'':8}"
                  f" {'--':>8} {'--':>7}  no turn: {r['why']}")
            continue
        print(f"{r['yaw']:6.2f} {r['turn_deg']:8.0f} {r['depth_before_m']:6.3f} -> {r['depth_after_m']:5.3f}"
              f" {r['coverage_before']:5.2f} -> {r['coverage_after']:4.2f} {r['robot_s']:8.2f} {r['wall_s']:7.1f}"
              f"  {r['ok']} {r['why']}")
    done = [r for r in rows if "coverage_after" in r]
    med = (lambda k: round(statistics.median(r[k] for r in done), 3)) if done else (lambda k: None)
    print(json.dumps({"garment": args.garment, "turns": len(done), "ok": sum(bool(r["ok"]) for r in done),
                      "coverage_after_median": med("coverage_after"), "depth_after_m_median": med("depth_after_m"),
                      "robot_s_median": med("robot_s"), "wall_s_median": med("wall_s")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
