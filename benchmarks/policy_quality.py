"""Smoothing quality of the policies in simulation (the paper's "smoothing actions" column, 3.0 vs 5.1).

For each policy and each seed: the paper's reset (``world.reset_scene(seed)``), then the smoothing loop directly
(observe -> ``policy.propose(obs, reach)`` -> the skill of the chosen primitive -> home -> observe) until the policy
says Sufficiently Smoothed or ``--horizon`` actions were executed. Candidates the motion layer rejects before the
robot moves (ik_failed, unreachable, collision) are skipped to the next best (up to ``--candidates``); a step where
none plans counts as an action that did nothing. Reachability masks come from ``skills.motion.reachability``.

Per policy: mean smoothing actions to Sufficiently Smoothed (episodes that never declare it count as the horizon),
the same counting only correct declarations ("SS ok": declared and truly smoothed, else the horizon), the share
that declared it, coverage after 0..3 actions (a finished episode keeps its last value), and the share that ended
truly smoothed by the sim annotator's rule (|signed area| / flat area >= 0.9), the coverage at the end, and the
share of steps whose grasp failed (the symptom of issue #7).

Policies: ``bimama`` (its done decision as stored in the checkpoint: the calibrated P(done) threshold of
``models.calibrate``, else the argmax), ``max_value_map``, ``only_flings`` (same done decision), ``heuristic_exec``
(the executive's DEFAULT policy, ``executive.adapters.heuristic.HeuristicPolicy`` for the t-shirt: template-guided
flings and unfolds, done at coverage 0.70, recentre moves (counted as actions), next-best fling axes, unstick) and
``heuristic_plain`` (``models.heuristic`` defaults: done at 0.85; the "heuristic" of runs before 2026-12-15 05:30).
Every episode record keeps per state the ground-truth smoothness and, for the network policies, the head's
probabilities, so ``bimama_argmax`` (the uncalibrated argmax rule) is replayed from a calibrated run when the
threshold is >= 0.5 (exact: both rules choose the same primitives until the argmax one says done).

    python benchmarks/policy_quality.py --checkpoint models/checkpoints/bimama_cpu.pt --seeds 20
    python benchmarks/policy_quality.py --policies bimama --never-done --seed0 20000 --seeds 4 --horizon 6 \
        --jsonl out/calib_rollouts.jsonl    # calibration rollouts for models.calibrate (never stops early)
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
POLICIES = ("bimama", "max_value_map", "only_flings", "heuristic_exec", "heuristic_plain")
RENAMED = {"heuristic": "heuristic_plain"}  # JSONL files written before 2026-12-15 05:30
SMOOTHED_AT = 0.9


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
    if name == "heuristic_exec":
        from executive.adapters.heuristic import HeuristicPolicy

        return HeuristicPolicy(garment="tshirt")  # bound to the episode's context in exec_episode
    return HeuristicSmoothingPolicy(HeuristicParams(flat_area_px=flat_area_px))


def _probs(prop):
    p = getattr(prop, "primitive_probs", None)
    return None if p is None else [round(float(x), 5) for x in p]


def rollout(world, seed: int, horizon: int, n_candidates: int, decide, start=None) -> dict:
    """The smoothing loop both kinds of policy share: reset, then per step ``decide(obs, ctx)`` -> None (declared
    Sufficiently Smoothed) or (primitive label, candidates: an iterable of (skill name, typed action), best first);
    the first candidate the motion layer accepts runs (at most ``n_candidates``), then home and a look."""
    from models.collect import smoothness
    from skills import SkillContext, make_skill
    from skills.home import Home, HomeAction

    world.reset_scene(seed)
    ctx = SkillContext(robot=world.robot, motion=None, rng=np.random.default_rng(seed), world=world, garment="tshirt")
    if start is not None:
        start(ctx)
    cov, smooth, prims, declared = [world.coverage()], [smoothness(world.ground_truth)], [], False
    t0 = world.robot.now()
    while len(prims) < horizon:
        decision = decide(world.camera.capture(), ctx)
        if decision is None:
            declared = True
            break
        label, candidates = decision
        status = "no_candidate"
        for k, (name, typed) in enumerate(candidates):
            if k >= n_candidates:
                break
            res = make_skill(name).run(typed, ctx)
            if res.ok or res.reason.value not in PLANNING_FAILURES:
                status = "ok" if res.ok else res.reason.value
                break
            status = res.reason.value
        Home().run(HomeAction(), ctx)
        prims.append(f"{label}:{status}")
        cov.append(world.coverage())
        smooth.append(smoothness(world.ground_truth))
    return {"seed": seed, "actions": len(prims), "declared": declared, "coverage": [round(c, 4) for c in cov],
            "smoothness": round(smooth[-1], 4), "smooth": [round(x, 4) for x in smooth], "steps": prims,
            "robot_s": round(world.robot.now() - t0, 1)}


def episode(world, policy, reach, seed: int, horizon: int, n_candidates: int, never_done: bool = False) -> dict:
    """A network (or models.heuristic) policy: ``propose(obs, reach)`` -> pixel actions, next-best by iteration."""
    from models.action import Primitive
    from models.policy import choose_with_done_threshold
    from skills.pixels import skill_action_from_pixels

    probs = []

    def decide(obs, ctx):
        prop = policy.propose(obs, reach)
        probs.append(_probs(prop))
        if prop.primitive == Primitive.DONE and never_done and prop.primitive_probs is not None:
            # calibration rollouts: record the state, then carry on with the best other primitive
            prop = policy.propose(obs, reach, primitive=choose_with_done_threshold(prop.primitive_probs, 2.0))
        if prop.primitive == Primitive.DONE:
            return None
        return prop.primitive.value, ((a.primitive.value, skill_action_from_pixels(a, obs)) for a in prop)

    e = rollout(world, seed, horizon, n_candidates, decide)
    return {**e, "probs": probs}


def exec_episode(world, policy, seed: int, horizon: int, n_candidates: int) -> dict:
    """The executive's default heuristic through its own adapter (``act(observation, ctx)`` -> executive Action
    with next-best ``alternatives``); poses run through the same skills as the network policies' pixel actions."""
    from executive.ports import SMOOTHED
    from models.action import Action, PixelPose, primitive_from_name
    from skills import make_skill
    from skills.pixels import skill_action_from_pixels

    def typed(a, obs):
        if a.primitive == "move":
            return make_skill("move").action_type.from_generic(a)
        (u1, v1, h1), (u2, v2, h2) = a.pixel_poses
        return skill_action_from_pixels(Action(primitive_from_name(a.primitive), PixelPose(u1, v1, h1),
                                               PixelPose(u2, v2, h2), a.score), obs)

    def decide(obs, ctx):
        try:
            act = policy.act(obs, ctx)
        except ValueError:  # no candidate at all
            return "none", ()
        if act.primitive == SMOOTHED:
            return None
        return act.primitive, ((a.primitive, typed(a, obs)) for a in (act, *act.alternatives))

    return rollout(world, seed, horizon, n_candidates, decide, start=policy.bind)


def replay_argmax(e: dict) -> dict | None:
    """The episode under the argmax done rule, from a run whose done threshold was >= 0.5 (None without probs)."""
    from models.action import PRIMITIVES, Primitive

    if not e.get("probs") or any(p is None for p in e["probs"]):
        return None
    for k, p in enumerate(e["probs"]):
        if PRIMITIVES[int(np.argmax(p))] == Primitive.DONE:
            return {**e, "actions": k, "declared": True, "coverage": e["coverage"][:k + 1],
                    "smooth": e["smooth"][:k + 1], "smoothness": e["smooth"][k], "steps": e["steps"][:k]}
    return e


def summarise(eps: list[dict], horizon: int) -> dict:
    def cov_at(e, k):
        return e["coverage"][min(k, len(e["coverage"]) - 1)]

    acts = [e["actions"] if e["declared"] else horizon for e in eps]
    ok = [e["actions"] if e["declared"] and e["smoothness"] >= SMOOTHED_AT else horizon for e in eps]
    out = {"episodes": len(eps), "actions_mean": float(np.mean(acts)),
           "actions_se": float(np.std(acts, ddof=1) / np.sqrt(len(acts))) if len(acts) > 1 else 0.0,
           "actions_ok_mean": float(np.mean(ok)),
           "declared": float(np.mean([e["declared"] for e in eps])),
           "false_done": float(np.mean([e["declared"] and e["smoothness"] < SMOOTHED_AT for e in eps])),
           "smoothed_gt": float(np.mean([e["smoothness"] >= SMOOTHED_AT for e in eps]))}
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
    ap.add_argument("--never-done", action="store_true",
                    help="calibration rollouts: record the network's done answer but carry on to the horizon")
    a = ap.parse_args(argv)
    if a.from_jsonl:
        eps = [json.loads(line) for line in Path(a.from_jsonl).read_text().splitlines() if line.strip()]
        by = {}
        for e in eps:
            by.setdefault(RENAMED.get(e["policy"], e["policy"]), []).append(e)
        complete = _complete_seeds(by)
        by = {n: [e for e in v if e["seed"] in complete] for n, v in by.items()}
        report(with_replay(by, a.horizon), a, 0.0)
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
            pol = make_policy(name, net, flat_px, s)
            if name == "heuristic_exec":
                e = exec_episode(world, pol, s, a.horizon, a.candidates)
            else:
                e = episode(world, pol, reach, s, a.horizon, a.candidates, a.never_done)
            e["policy"] = name
            eps[name].append(e)
            print(f"{name:14s} seed {s}: {e['actions']} actions, declared {e['declared']}, coverage "
                  f"{' '.join(f'{c:.2f}' for c in e['coverage'])}, smoothness {e['smoothness']:.2f} "
                  f"[{', '.join(e['steps'])}] ({time.time() - t0:.0f} s)", flush=True)
            if a.jsonl:
                with open(a.jsonl, "a") as f:
                    f.write(json.dumps(e) + "\n")
    world.close()
    report(with_replay(eps, a.horizon), a, time.time() - t0)
    return 0


def _complete_seeds(by: dict) -> set:
    """Seeds every policy of the file finished (a cut-short run's last seed may lack some policies)."""
    sets = [{e["seed"] for e in v} for v in by.values()]
    return set.intersection(*sets) if sets else set()


def with_replay(by: dict, horizon: int) -> dict:
    """Summaries per policy, plus ``bimama_argmax`` replayed from the bimama episodes that carry probabilities."""
    results = {n: summarise(v, horizon) for n, v in by.items() if v}
    replayed = [replay_argmax(e) for e in by.get("bimama", [])]
    if replayed and all(r is not None for r in replayed):
        results["bimama_argmax"] = summarise(replayed, horizon)
    return results


def report(results: dict, a, wall_s: float) -> None:
    n_seeds = max(r["episodes"] for r in results.values())
    print(f"\npolicy quality, t-shirt, {n_seeds} seeds from {a.seed0}, horizon {a.horizon}, "
          f"{wall_s:.0f} s wall, load {os.getloadavg()[0]:.1f} (shared 2-core machine)")
    print(f"{'policy':15s} {'actions to SS':>14s} {'SS ok':>6s} {'declared':>9s} {'false done':>10s} "
          f"{'GT smoothed':>12s} {'cov0':>6s} {'cov1':>6s} {'cov2':>6s} {'cov3':>6s} {'cov_end':>7s} "
          f"{'grasp_failed':>12s}")
    for name, r in results.items():
        print(f"{name:15s} {r['actions_mean']:8.2f} ± {r['actions_se']:.2f} {r['actions_ok_mean']:6.2f} "
              f"{r['declared']:9.2f} {r['false_done']:10.2f} {r['smoothed_gt']:12.2f} {r['cov0']:6.3f} "
              f"{r['cov1']:6.3f} {r['cov2']:6.3f} {r['cov3']:6.3f} {r['cov_end']:7.3f} {r['grasp_failed']:12.2f}")
    flat = {f"{name}_{k}": round(v, 4) for name, r in results.items() for k, v in r.items()}
    print(json.dumps({"seeds": n_seeds, "seed0": a.seed0, "horizon": a.horizon, **flat, "wall_s": round(wall_s, 1)}))


if __name__ == "__main__":
    sys.exit(main())
