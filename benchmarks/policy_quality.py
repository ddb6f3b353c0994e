"""Smoothing quality of the policies in simulation (the paper's "smoothing actions" column, 3.0 vs 5.1).

For each policy and each seed: the paper's reset (``world.reset_scene(seed)``), then the smoothing loop directly
(observe -> ``policy.propose(obs, reach)`` -> the skill of the chosen primitive -> home -> observe) until the policy
says Sufficiently Smoothed or ``--horizon`` actions were executed. Candidates the motion layer rejects before the
robot moves (ik_failed, unreachable, collision) are skipped to the next best (up to ``--candidates``); a step where
none plans counts as an action that did nothing. Reachability masks come from ``skills.motion.reachability``.

Per policy: mean smoothing actions to Sufficiently Smoothed (episodes that never declare it count as the horizon),
the share that declared it, coverage after 0..3 actions (a finished episode keeps its last value), and the share
that ended truly smoothed by the sim annotator's rule (|signed area| / flat area >= 0.9), the coverage at the end,
and the share of steps whose grasp failed (the symptom of issue #7).

    python benchmarks/policy_quality.py --checkpoint models/checkpoints/bimama_cpu.pt --seeds 20
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

PLANNING_FAILURES = ("ik_failed", "unreachable", "collision")
POLICIES = ("bimama", "max_value_map", "only_flings", "heuristic")


def make_policy(name: str, net, flat_area_px: float, seed: int):
    from models.baselines import MaxValueMapPolicy, OnlyFlingsPolicy
    from models.heuristic import HeuristicParams, HeuristicSmoothingPolicy
    from models.policy import BiMaMaPolicy
    from models.scaled import at_network_size

    if name == "bimama":
        return at_network_size(BiMaMaPolicy(net, seed=seed), net)
    if name == "max_value_map":
        return at_network_size(MaxValueMapPolicy(net), net)
    if name == "only_flings":
        return at_network_size(OnlyFlingsPolicy(net, seed=seed), net)
    return HeuristicSmoothingPolicy(HeuristicParams(flat_area_px=flat_area_px))


def episode(world, policy, reach, seed: int, horizon: int, n_candidates: int) -> dict:
    from models.action import Primitive
    from models.collect import smoothness
    from skills import SkillContext, make_skill
    from skills.home import Home, HomeAction
    from skills.pixels import skill_action_from_pixels

    world.reset_scene(seed)
    ctx = SkillContext(robot=world.robot, motion=None, rng=np.random.default_rng(seed), world=world, garment="tshirt")
    cov, prims, declared, robot_s = [world.coverage()], [], False, 0.0
    t0 = world.robot.now()
    while len(prims) < horizon:
        obs = world.camera.capture()
        prop = policy.propose(obs, reach)
        if prop.primitive == Primitive.DONE:
            declared = True
            break
        status = "no_candidate"
        for k, action in enumerate(prop):
            if k >= n_candidates:
                break
            res = make_skill(action.primitive.value).run(skill_action_from_pixels(action, obs), ctx)
            if res.ok or res.reason.value not in PLANNING_FAILURES:
                status = "ok" if res.ok else res.reason.value
                break
            status = res.reason.value
        Home().run(HomeAction(), ctx)
        prims.append(f"{prop.primitive.value}:{status}")
        cov.append(world.coverage())
    robot_s = world.robot.now() - t0
    return {"seed": seed, "actions": len(prims), "declared": declared, "coverage": [round(c, 4) for c in cov],
            "smoothness": round(smoothness(world.ground_truth), 4), "steps": prims, "robot_s": round(robot_s, 1)}


def summarise(eps: list[dict], horizon: int) -> dict:
    def cov_at(e, k):
        return e["coverage"][min(k, len(e["coverage"]) - 1)]

    acts = [e["actions"] if e["declared"] else horizon for e in eps]
    out = {"episodes": len(eps), "actions_mean": float(np.mean(acts)),
           "actions_se": float(np.std(acts, ddof=1) / np.sqrt(len(acts))) if len(acts) > 1 else 0.0,
           "declared": float(np.mean([e["declared"] for e in eps])),
           "smoothed_gt": float(np.mean([e["smoothness"] >= 0.9 for e in eps]))}
    for k in range(4):
        out[f"cov{k}"] = float(np.mean([cov_at(e, k) for e in eps]))
    out["cov_end"] = float(np.mean([e["coverage"][-1] for e in eps]))
    out["grasp_failed"] = float(np.mean([s.endswith(":grasp_failed") for e in eps for s in e["steps"]] or [0.0]))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", default="models/checkpoints/bimama_cpu.pt")
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--seed0", type=int, default=10_000, help="first reset seed (training scenes use other seeds)")
    ap.add_argument("--horizon", type=int, default=10)
    ap.add_argument("--candidates", type=int, default=5)
    ap.add_argument("--policies", default=",".join(POLICIES))
    ap.add_argument("--threads", type=int, default=1, help="torch threads (2 is 5-10x slower on the shared machine)")
    ap.add_argument("--jsonl", default=None, help="append each episode as a JSON line here")
    ap.add_argument("--from-jsonl", default=None, help="only print the table of the episodes in this file")
    a = ap.parse_args(argv)
    if a.from_jsonl:
        eps = [json.loads(line) for line in Path(a.from_jsonl).read_text().splitlines() if line.strip()]
        by = {}
        for e in eps:
            by.setdefault(e["policy"], []).append(e)
        report({n: summarise(v, a.horizon) for n, v in by.items()}, a, 0.0)
        return 0
    import logging

    import torch

    logging.basicConfig(level=logging.ERROR)
    torch.set_num_threads(a.threads)
    from models.checkpoint import load_checkpoint
    from skills.motion.reachability import load_or_build
    from world.sim import make_sim_world

    names = [n.strip() for n in a.policies.split(",") if n.strip()]
    bad = [n for n in names if n not in POLICIES]
    if bad:
        print(f"error: unknown policy {bad[0]!r}; valid choices: {', '.join(POLICIES)}", file=sys.stderr)
        return 2
    net = None
    if any(n != "heuristic" for n in names):
        net, _ = load_checkpoint(a.checkpoint, expect_config="cpu")
    reach = load_or_build()
    world = make_sim_world("tshirt", seed=a.seed0)
    cam = world.camera
    flat_px = float(world.scene.model.template_mask(cam.K, cam.T_world_camera, world.scene.cloth.pose).sum())
    eps, t0 = {n: [] for n in names}, time.time()
    for s in range(a.seed0, a.seed0 + a.seeds):  # seed-major: a cut-short run still compares every policy
        for name in names:
            e = episode(world, make_policy(name, net, flat_px, s), reach, s, a.horizon, a.candidates)
            e["policy"] = name
            eps[name].append(e)
            print(f"{name:14s} seed {s}: {e['actions']} actions, declared {e['declared']}, coverage "
                  f"{' '.join(f'{c:.2f}' for c in e['coverage'])}, smoothness {e['smoothness']:.2f} "
                  f"[{', '.join(e['steps'])}] ({time.time() - t0:.0f} s)", flush=True)
            if a.jsonl:
                with open(a.jsonl, "a") as f:
                    f.write(json.dumps(e) + "\n")
    results = {n: summarise(v, a.horizon) for n, v in eps.items()}
    world.close()
    report(results, a, time.time() - t0)
    return 0


def report(results: dict, a, wall_s: float) -> None:
    n_seeds = max(r["episodes"] for r in results.values())
    print(f"\npolicy quality, t-shirt, {n_seeds} seeds from {a.seed0}, horizon {a.horizon}, "
          f"{wall_s:.0f} s wall, load {os.getloadavg()[0]:.1f} (shared 2-core machine)")
    print(f"{'policy':14s} {'actions to SS':>14s} {'declared':>9s} {'GT smoothed':>12s} "
          f"{'cov0':>6s} {'cov1':>6s} {'cov2':>6s} {'cov3':>6s} {'cov_end':>7s} {'grasp_failed':>12s}")
    for name, r in results.items():
        print(f"{name:14s} {r['actions_mean']:8.2f} ± {r['actions_se']:.2f} {r['declared']:9.2f} "
              f"{r['smoothed_gt']:12.2f} {r['cov0']:6.3f} {r['cov1']:6.3f} {r['cov2']:6.3f} {r['cov3']:6.3f} "
              f"{r['cov_end']:7.3f} {r['grasp_failed']:12.2f}")
    flat = {f"{name}_{k}": round(v, 4) for name, r in results.items() for k, v in r.items()}
    print(json.dumps({"seeds": n_seeds, "seed0": a.seed0, "horizon": a.horizon, **flat, "wall_s": round(wall_s, 1)}))


if __name__ == "__main__":
    sys.exit(main())
