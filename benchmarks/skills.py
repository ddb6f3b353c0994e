"""Robot time (simulator clock) and wall time per primitive on the t-shirt, beside the paper's timings.

    python benchmarks/skills.py [--garment tshirt] [--seeds 0 1 2] [--stops]

Each primitive runs from its CLI start state (crumpled for fling / fling_to_fold / reset, flat otherwise) with
oracle poses; "fold" runs all oracle folding lines of the garment in a row, homing in between, like the paper's
"Fold" bar. Robot time is the sum of the SkillResult phases (plan + motion + gripper + settle), excluding imaging.
The paper's "Timings" figure sums each primitive type over a whole episode *including imaging and inference*, so
only the order of magnitude compares. ``--stops`` runs every primitive a second time with all its zones 0 (every
waypoint a stop, as before the nineteenth session) and adds that robot time and the ratio. Prints a table; the LAST
line is one JSON object.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

PAPER_S = {  # Fig. "Timings" (per episode, instruction / 2-second / fling-to-fold strategies)
    "fling": "25.5-47.1 (all flings, incl. imaging)", "drag": "14.9 (all drags)",
    "pick_and_place": "4.2 (all single pick-and-place)", "fling_to_fold": "23.2", "move": "5.8-6.7",
    "fold": "25.6-35.9 (all lines, dual pick-and-place)", "two_second_fold": "25.6 (2s strategy fold bar)",
}
PRIMS = ("fling", "fling_to_fold", "pick_and_place", "drag", "fold", "move", "two_second_fold", "reset", "home")
FOLD_LINES = {"tshirt": 3, "tshirt_unseen": 3, "towel": 2}


def without_zones(params):
    """A copy of a primitive's params with every ``*zone_m`` field 0, nested params too (fling-to-fold's fling)."""
    if not dataclasses.is_dataclass(params):
        return params
    changes = {}
    for f in dataclasses.fields(params):
        v = getattr(params, f.name)
        if f.name.endswith("zone_m"):
            changes[f.name] = 0.0
        elif dataclasses.is_dataclass(v):
            changes[f.name] = without_zones(v)
    return dataclasses.replace(params, **changes)


def run_one(primitive: str, garment: str, seed: int, motion, stops: bool = False) -> tuple[float, float, bool, str]:
    from skills import SkillContext, make_skill
    from skills.__main__ import oracle_actions, setup_scene
    from skills.home import Home, HomeAction
    from world.sim import make_sim_world

    world = make_sim_world(garment, seed=seed)
    rng = np.random.default_rng(seed)
    ctx = SkillContext(robot=world.robot, motion=motion, rng=rng, world=world, garment=garment)
    setup_scene(world, primitive, seed)
    if primitive == "home":  # start somewhere else: after a drag's retreat
        from skills import oracle
        from skills.drag import Drag

        Drag().run_first(oracle.drag_candidates(world), ctx)
    robot_s = wall_s = 0.0
    ok, reason = True, ""
    n = FOLD_LINES.get(garment, 2) if primitive == "fold" else 1
    for i in range(n):
        actions = oracle_actions(world, primitive, rng, i)
        w0 = time.perf_counter()
        skill = make_skill(primitive)
        if stops:
            skill = make_skill(primitive, without_zones(skill.params))
        res = skill.run_first(actions, ctx)
        wall_s += time.perf_counter() - w0
        robot_s += res.robot_time_s
        ok, reason = ok and res.ok, reason or res.reason.value
        if primitive == "fold" and i < n - 1:
            h = Home().run(HomeAction(), ctx)
            robot_s += h.robot_time_s
    world.close()
    return robot_s, wall_s, ok, reason


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--garment", default="tshirt")
    ap.add_argument("--seeds", type=int, nargs="+", default=[0])
    ap.add_argument("--only", nargs="*", default=None, help="subset of primitives")
    ap.add_argument("--stops", action="store_true", help="also run each primitive with every zone 0 (all stops)")
    args = ap.parse_args()
    from skills.planning import make_motion_backend

    motion = make_motion_backend()
    out = {}
    print(f"{'primitive':<16} {'robot s (median)':>16} {'wall s (median)':>16} {'ok':>5}  "
          + (f"{'all stops s':>11} {'ratio':>6}  " if args.stops else "") + "paper s")
    for prim in args.only or PRIMS:
        rs, ws, oks, why = [], [], 0, set()
        for seed in args.seeds:
            r, w, ok, reason = run_one(prim, args.garment, seed, motion)
            rs.append(r)
            ws.append(w)
            oks += ok
            if reason:
                why.add(reason)
        out[f"robot_s_{prim}"] = round(statistics.median(rs), 2)
        out[f"wall_s_{prim}"] = round(statistics.median(ws), 2)
        out[f"ok_{prim}"] = f"{oks}/{len(args.seeds)}"
        extra = ""
        if args.stops:
            stop_s = statistics.median(run_one(prim, args.garment, seed, motion, stops=True)[0] for seed in args.seeds)
            out[f"robot_s_{prim}_stops"] = round(stop_s, 2)
            extra = f"{stop_s:11.2f} {statistics.median(rs) / stop_s if stop_s else float('nan'):6.3f}  "
        print(f"{prim:<16} {statistics.median(rs):16.2f} {statistics.median(ws):16.2f} {oks:>2}/{len(args.seeds)}  "
              f"{extra}{PAPER_S.get(prim, '-')}{'  (' + ','.join(sorted(why)) + ')' if why else ''}")
    print(json.dumps(out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
