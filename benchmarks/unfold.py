"""Laying back a folded-over corner: the heuristic policy's pick-and-place on a flat towel with one corner folded.
    python benchmarks/unfold.py [--garment towel] [--poses 3] [--seed 7] [--fold-m 0.10] [--corners NAME,NAME]
        [--policy-param NAME=VALUE ...] [--hold]

For each of ``--poses`` flat poses (``benchmarks/flat_fold.py``'s, drawn from ``--seed``) and each named corner
(default: every corner of the garment's model whose name starts with ``corner``), the garment is laid flat, the corner
is folded over by a ground-truth pick-and-place (picked at the corner, placed ``--fold-m`` along the diagonal toward
the garment's centre), and the default heuristic policy (``executive.adapters.heuristic.HeuristicPolicy``, image
only, ``--policy-param`` as run's) is asked for a pick-and-place on the image; its candidates are planned in order and
the first that plans runs (``skills.pick_and_place.PickAndPlace.run_first``, as the tree's ``Execute``). The towel is
then judged against its flat layout as ``benchmarks/fling.py`` judges a landing: coverage, worst keypoint, and
**flat** (IoU >= 0.85 and every keypoint within 5 cm). ``--hold``: each candidate with perception's hold point (the
second arm pressing the garment behind the pick; facts 4.3), which the tree's pick-and-places do not use.

Prints a row per case and, as the LAST line, one JSON object: how many cases were laid flat, and the medians of the
coverage and the worst keypoint before and after.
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


def fold_corner_over(world, ctx, corner: str, fold_m: float):
    """Pick ``corner`` (ground truth) and place it ``fold_m`` along the diagonal toward the garment's centre; the
    skill's result."""
    from skills.geometry import PlanarPose
    from skills.pick_and_place import PickAndPlace, PickAndPlaceAction

    X = world.ground_truth.node_positions()
    c = X[world.scene.model.keypoints[corner]]
    d = (X.mean(axis=0) - c)[:2]
    d /= np.linalg.norm(d)
    yaw = float(np.arctan2(d[1], d[0]))
    pick = PlanarPose(float(c[0]), float(c[1]), yaw)
    place = PlanarPose(float(c[0] + fold_m * d[0]), float(c[1] + fold_m * d[1]), yaw)
    return PickAndPlace().run(PickAndPlaceAction(pick, place, None), ctx)


def policy_candidates(world, garment: str, policy_kw: dict, hold: bool) -> list:
    """The heuristic policy's pick-and-place candidates on the current image, as typed skill actions."""
    from types import SimpleNamespace

    from executive.adapters.heuristic import HeuristicPolicy
    from executive.adapters.perception import PerceptionFacade
    from models.action import PixelPose
    from skills.pick_and_place import PickAndPlaceAction
    from skills.pixels import skill_action_from_pixels

    obs = world.camera.capture()
    ctx = SimpleNamespace(garment=garment, perception=PerceptionFacade(world, garment=garment))
    a = HeuristicPolicy(world, garment=garment, **policy_kw).act(obs, ctx, primitive="pick_and_place")
    out = []
    for c in (a, *a.alternatives):
        if c.primitive != "pick_and_place":
            continue
        typed = PickAndPlaceAction.from_generic(c)
        if hold:
            (u1, v1, *_), (u2, v2, *_) = c.pixel_poses
            px = SimpleNamespace(primitive="pick_and_place", pose1=PixelPose(int(u1), int(v1), 0),
                                 pose2=PixelPose(int(u2), int(v2), 0))
            typed = PickAndPlaceAction(typed.pick, typed.place, skill_action_from_pixels(px, obs).hold)
        out.append(typed)
    return out


def run_one(garment: str, pose, corner: str, fold_m: float, motion, policy_kw: dict, hold: bool) -> dict:
    from benchmarks.fling import flat_verdict
    from skills import SkillContext, oracle
    from skills.pick_and_place import PickAndPlace
    from world.errors import WorldError
    from world.garments import FlatPose
    from world.sim import make_sim_world

    world = make_sim_world(garment, seed=0)
    row = {"pose": pose, "corner": corner}
    try:
        world.lay_flat(FlatPose(*pose))
        ctx = SkillContext(robot=world.robot, motion=motion, world=world, garment=garment,
                           rng=np.random.default_rng(0))
        w0 = time.perf_counter()
        try:
            folded = fold_corner_over(world, ctx, corner, fold_m)
            if not folded.ok:
                return {**row, "error": f"fold-over {folded.reason.value}: {folded.message}"}
            before, _ = flat_verdict(world, garment, motion)
            row.update(coverage_before=oracle.coverage(world), keypoint_before_m=before["keypoint_err_max_m"])
            cands = policy_candidates(world, garment, policy_kw, hold)
            if not cands:
                return {**row, "error": "the policy proposed no pick-and-place"}
            res = PickAndPlace().run_first(cands, ctx)
            if not res.ok:
                return {**row, "error": f"pick-and-place {res.reason.value}: {res.message[:80]}"}
            after, _ = flat_verdict(world, garment, motion)
        except WorldError as e:  # the cloth blew up: not judged
            return {**row, "error": f"{type(e).__name__}: {e}"}
        return {**row, "coverage": oracle.coverage(world), "keypoint_err_max_m": after["keypoint_err_max_m"],
                "worst_keypoint": after["worst_keypoint"], "flat": after["flat"],
                "candidate": int(res.details.get("candidate", 0)), "candidates": len(cands),
                "robot_s": res.robot_time_s, "wall_s": time.perf_counter() - w0}
    finally:
        world.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--garment", default="towel")
    ap.add_argument("--poses", type=int, default=3)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--fold-m", type=float, default=0.10, help="how far the corner is carried toward the centre (m)")
    ap.add_argument("--corners", default="", metavar="NAME,NAME", help="these keypoints (default: every corner_*)")
    ap.add_argument("--policy-param", action="append", default=[], metavar="NAME=VALUE",
                    help="a keyword argument of the heuristic policy, as run's --policy-param")
    ap.add_argument("--hold", action="store_true", help="give each candidate perception's hold point")
    args = ap.parse_args()
    from benchmarks.fling import policy_kwargs
    from benchmarks.flat_fold import poses
    from world.garments import GARMENTS, build_model

    if args.garment not in GARMENTS:
        raise SystemExit(f"error: --garment {args.garment!r}: expected one of {', '.join(sorted(GARMENTS))}")
    if args.poses < 1:
        raise SystemExit("error: --poses must be at least 1")
    if not 0.02 <= args.fold_m <= 0.3:
        raise SystemExit(f"error: --fold-m {args.fold_m}: expected 0.02 to 0.3 m")
    names = sorted(k for k in build_model(GARMENTS[args.garment]).keypoints if k.startswith("corner"))
    if not names:
        raise SystemExit(f"error: --garment {args.garment}: its model has no corner_* keypoints to fold over")
    corners = [c for c in args.corners.split(",") if c] or names
    bad = [c for c in corners if c not in names]
    if bad:
        raise SystemExit(f"error: --corners {','.join(bad)}: expected among {', '.join(names)}")
    policy_kw = policy_kwargs(args.policy_param)
    import torch

    torch.set_num_threads(1)
    from skills.planning import make_motion_backend

    motion = make_motion_backend()
    print(f"{'x':>5} {'y':>6} {'yaw':>6} {'corner':>20} {'cov0':>5} {'cov':>5} {'kp0 cm':>6} {'kp cm':>6} "
          f"{'cand':>4} {'robot s':>7}  flat")
    rows = []
    for pose in poses(args.poses, args.seed):
        for corner in corners:
            r = run_one(args.garment, pose, corner, args.fold_m, motion, policy_kw, args.hold)
            rows.append(r)
            head = f"{pose[0]:5.2f} {pose[1]:6.3f} {pose[2]:6.3f} {corner:>20}"
            if r.get("error"):
                print(f"{head}  not judged: {r['error']}", flush=True)
                continue
            print(f"{head} {r['coverage_before']:5.2f} {r['coverage']:5.2f} {100 * r['keypoint_before_m']:6.1f} "
                  f"{100 * r['keypoint_err_max_m']:6.1f} {r['candidate']:>4} {r['robot_s']:7.1f}  "
                  + ("FLAT" if r["flat"] else f"no ({r['worst_keypoint']})"), flush=True)
    judged = [r for r in rows if not r.get("error")]
    med = (lambda k: round(statistics.median(r[k] for r in judged), 3)) if judged else (lambda k: None)
    print(json.dumps({"garment": args.garment, "fold_m": args.fold_m, "cases": len(rows), "judged": len(judged),
                      "laid_flat": sum(bool(r["flat"]) for r in judged),
                      "coverage_before_median": med("coverage_before"), "coverage_median": med("coverage"),
                      "keypoint_before_m_median": med("keypoint_before_m"),
                      "keypoint_err_m_median": med("keypoint_err_max_m"), "hold": args.hold,
                      "policy_params": policy_kw}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
