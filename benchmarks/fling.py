"""How flat one fling lands a crumpled garment: coverage, and how far the landed garment is from lying flat.

    python benchmarks/fling.py [--garment towel] [--seeds 10] [--first-seed 0] [--flings 1] [--grasp oracle|heuristic]
        [--start crumpled|flat] [--oracle-pair short|long|diagonal] [--sim NAME=VALUE ...]
        [--fling-param NAME=VALUE ...] [--policy-param NAME=VALUE ...] [--seed-list S,S,...] [--images DIR]

Each seed crumples the garment (``world.reset_scene(seed)``, as an episode starts), then flings it once (``--flings
K``: K times, each on the image the last left, the arms home between; the row is the last fling's), grasped
either by the ground-truth pairs of ``skills.oracle.fling_candidates`` (``--grasp oracle``, the default: the
towel's short-edge corners, a shirt's shoulders; the first pair that plans), or by the default heuristic policy's
fling candidates on the first image (``--grasp heuristic``: ``executive.adapters.heuristic.HeuristicPolicy``, image
only, as an episode's first fling). Each grasp is scored by how far (in the garment's rest shape) the top cloth node
under it lies from the nearest named keypoint: a corner buried in the crumple is grasped through the layer on top of
it, and a towel flung by two points away from its corners does not spread. When both grasps meet keypoints,
``span m`` is their distance in the rest shape: for the towel 0.30 m (a short edge), 0.50 m (a long edge) or 0.58 m
(the diagonal, which cannot spread it). After the arms go home and the cloth rests 3 s it is judged against the
garment lying flat, with the fold rule's machinery (``executive.bench.fold_success``; the target is the flat layout, a face-down garment allowed):

- coverage (seen cloth area / flat area, the paper's measure), and the IoU of the final mask with the fitted flat
  silhouette;
- the worst named keypoint's distance from its place in the fitted flat layout (a corner folded under is 5-20 cm
  off), and the highest node above the mattress;
- **flat**: IoU >= 0.85 and every keypoint within 5 cm (what a fold from flat needs: ``benchmarks/flat_fold.py``);
- what the policy can see of it, image only: the seen coverage (mask area / the template's) and ``tIoU``, the IoU of
  the mask with the garment's flat template placed rigidly on it (``models.heuristic_template.fit_template``, the
  template unfold's registration), and ``gap px``, how far the two outlines lie apart at worst
  (``outline_gap_px``): how well an image-only measure of shape tells a flat landing from a corner off.

``--start flat`` lays the garment flat instead (at the seed-th of ``benchmarks/flat_fold.py``'s poses) and
flings it from there: what a fling does to a spread garment. ``--oracle-pair`` (the towel, ``--grasp oracle``) holds
it by the corners of a short edge, a long edge or the diagonal (both pairs of the kind, the first that plans):
which two corners a fling holds decides how the towel lands. With ``--grasp heuristic`` each row names the source of
the candidate flung (``models.action.Action.source``, e.g. ``corners:short``).

``--fling-param`` overrides a ``skills.fling.FlingParams`` field (values read as YAML); ``fling`` takes the
stroke waypoints as ``[[x, z, pitch, speed], ...]`` with speed one of fling, drag, full, half, stretch or a number
in m/s. Prints a row per seed, and as the LAST line one JSON object of the medians and counts.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

FLAT_IOU, FLAT_KEYPOINT_M = 0.85, 0.05
AT_KEYPOINT_M = 0.04  # a grasp whose top node lies this close to a keypoint (rest shape) holds that keypoint
TOWEL_PAIRS = {  # --oracle-pair: the towel's corner pairs by kind (world.garments: x 0.50 m wide, y 0.30 m long)
    "short": (("corner_bottom_left", "corner_top_left"), ("corner_bottom_right", "corner_top_right")),
    "long": (("corner_bottom_left", "corner_bottom_right"), ("corner_top_left", "corner_top_right")),
    "diagonal": (("corner_bottom_left", "corner_top_right"), ("corner_bottom_right", "corner_top_left")),
}


def speed(v):
    from skills import types

    named = {"fling": types.FLING_SPEED, "drag": types.DRAG_SPEED, "full": types.FULL_SPEED,
             "half": types.HALF_SPEED, "stretch": types.STRETCH_SPEED}
    if isinstance(v, str) and v in named:
        return named[v]
    if isinstance(v, (int, float)) and not isinstance(v, bool) and v > 0:
        return types.Speed(float(v), float(v) * np.pi)
    raise ValueError(f"speed {v!r}: expected one of {', '.join(named)} or a positive number (m/s)")


def fling_params(pairs: list[str]):
    """``FlingParams()`` with NAME=VALUE fields replaced; one line naming the flag and key on a bad value."""
    from skills.fling import FlingParams
    from skills.params import check_zone  # its BadParamsError is a ValueError

    default = FlingParams()
    names = {f.name: getattr(default, f.name) for f in dataclasses.fields(FlingParams)}
    kw = {}
    for p in pairs:
        k, sep, raw = p.partition("=")
        if not sep or k not in names:
            raise SystemExit(f"error: --fling-param {p!r}: expected NAME=VALUE with NAME one of {', '.join(names)}")
        try:
            v = yaml.safe_load(raw)
        except yaml.YAMLError as e:
            raise SystemExit(f"error: --fling-param {p!r}: not YAML ({e.problem})") from None
        try:
            kw[k] = _convert(k, v, names[k])
            if k.endswith("zone_m"):
                check_zone(k, kw[k])
        except (TypeError, ValueError) as e:
            raise SystemExit(f"error: --fling-param {p!r}: {e}") from None
    return dataclasses.replace(default, **kw)


def _convert(key: str, v, default):
    if key == "fling":
        if not isinstance(v, list) or not v or not all(isinstance(w, list) and len(w) == 4 for w in v):
            raise ValueError("fling takes a list of [x, z, pitch, speed] waypoints")
        return tuple((float(x), float(z), float(b), speed(s)) for x, z, b, s in v)
    if key == "lift":
        if not isinstance(v, list) or not all(isinstance(w, list) and len(w) == 3 for w in v):
            raise ValueError("lift takes a list of [x, z, pitch] waypoints")
        return tuple(tuple(float(c) for c in w) for w in v)
    if key.endswith("_speed"):
        return speed(v)
    if isinstance(default, bool):
        if not isinstance(v, bool):
            raise ValueError(f"{key} takes true or false")
        return v
    if isinstance(default, (int, float)):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            raise ValueError(f"{key} takes a number (default {default!r})")
        return type(default)(v)
    raise ValueError(f"{key} cannot be set from the command line")


def flat_verdict(world, garment: str, motion) -> tuple[dict, np.ndarray]:
    """Arms home, 3 s of rest, then the landed garment against its flat layout (fitted rigidly, mirror allowed)."""
    from executive.adapters.perception import PerceptionFacade
    from executive.bench.episode import SETTLE_S, retract
    from executive.bench.fold_success import fold_target, judge_fold
    from perception.instructions import load_instruction

    retract(world, motion, garment)
    world.robot.wait(SETTLE_S)
    obs = world.camera.capture()
    mask = np.asarray(PerceptionFacade(world, garment=garment).segment(obs), bool)
    target = fold_target(garment, garment)
    flat = dataclasses.replace(target, folded_xy=(target.flat_xy,))
    v = judge_fold(flat, world.ground_truth.node_positions(), mask, obs.intrinsics, obs.T_world_camera)
    worst = max(v.keypoint_err_m, key=v.keypoint_err_m.get) if v.keypoint_err_m else ""
    out = {"iou": v.iou, "keypoint_err_max_m": v.keypoint_err_max_m, "worst_keypoint": worst,
           "height_max_m": v.height_max_m, **seen_shape(mask, load_instruction(garment)),
           "flat": bool(v.iou >= FLAT_IOU and v.keypoint_err_max_m <= FLAT_KEYPOINT_M)}
    return out, obs.gray


def seen_shape(mask: np.ndarray, instruction) -> dict:
    """What the policy can see of the garment's shape: seen coverage, the placed template's IoU, the outline gap."""
    from models.heuristic_template import fit_template, outline_gap_px

    template = instruction.template_net()
    fit = fit_template(mask, template) if mask.any() else None
    return {"seen_coverage": float(mask.sum() / instruction.flat_area_net_px),
            "template_iou": float(fit.iou) if fit else 0.0,
            "outline_gap_px": outline_gap_px(mask, fit) if fit else float("inf")}


def keypoint_miss_m(world, pose, radius_m: float = 0.03, layer_m: float = 0.01) -> float:
    """Rest-shape distance from the cloth node a top-down gripper at ``pose`` meets first (of the nodes within
    ``radius_m`` horizontally, those within ``layer_m`` of the highest: the top layer; of these the nearest) to the
    nearest named keypoint; inf when no cloth lies under it."""
    return grasped_keypoint(world, pose, radius_m, layer_m)[1]


def grasped_keypoint(world, pose, radius_m: float = 0.03, layer_m: float = 0.01) -> tuple[str, float]:
    """The named keypoint nearest (rest shape) the cloth node a top-down gripper at ``pose`` meets first, and that
    distance (``keypoint_miss_m``); ("", inf) when no cloth lies under it."""
    X = world.ground_truth.node_positions()
    rest = world.scene.cloth.rest_nodes
    dxy = np.linalg.norm(X[:, :2] - np.array([pose.x, pose.y]), axis=1)
    near = np.flatnonzero(dxy < radius_m)
    if not len(near):
        return "", float("inf")
    layer = near[X[near, 2] >= X[near, 2].max() - layer_m]
    top = layer[int(np.argmin(dxy[layer]))]
    names, kps = zip(*world.scene.model.keypoints.items())
    d = np.linalg.norm(rest[np.array(kps)] - rest[top], axis=1)
    return names[int(d.argmin())], float(d.min())


def pair_span_m(world, a: str, b: str) -> float:
    """Rest-shape distance between two named keypoints (the towel: 0.30 m a short edge, 0.50 m a long one, 0.58 m
    the diagonal); nan when either is unnamed."""
    kp = world.scene.model.keypoints
    if a not in kp or b not in kp:
        return float("nan")
    rest = world.scene.cloth.rest_nodes
    return float(np.linalg.norm(rest[kp[a]] - rest[kp[b]]))


def grasp_row(world, grasped) -> dict:
    """The fling's two grasps as a row's fields: the worst miss, and the rest-shape span of the keypoint pair the two
    grasps met when both met one (within AT_KEYPOINT_M), else nan."""
    (ka, ma), (kb, mb) = grasped
    both = ma <= AT_KEYPOINT_M and mb <= AT_KEYPOINT_M and ka != kb
    return {"grasp_miss_m": max(ma, mb), "grasp_keypoints": (ka, kb),
            "pair_span_m": pair_span_m(world, ka, kb) if both else float("nan")}


def policy_kwargs(pairs: list[str]) -> dict:
    """``--policy-param NAME=VALUE`` pairs as keyword arguments of the heuristic policy (values read as YAML),
    checked by building the policy once; one line naming the flag on a bad name or value."""
    from executive.adapters.heuristic import HeuristicPolicy

    kw = {}
    for pair in pairs:
        name, sep, value = pair.partition("=")
        if not sep or not name:
            raise SystemExit(f"error: --policy-param expects NAME=VALUE, got {pair!r}")
        kw[name.strip()] = yaml.safe_load(value)
    try:
        HeuristicPolicy(None, **kw)
    except (TypeError, ValueError) as e:
        raise SystemExit(f"error: --policy-param: {e}") from None
    return kw


def candidates(world, garment: str, grasp: str, policy_kw: dict | None = None,
               oracle_pair: str = "") -> tuple[list, list[str]]:
    """The fling candidates, best first, and the source of each (the oracle's pair names, the policy's sources)."""
    from skills import oracle
    from skills.fling import FlingAction

    if grasp == "oracle" and oracle_pair:
        pairs = TOWEL_PAIRS[oracle_pair]
        return [oracle.fling_at(world, a, b) for a, b in pairs], [f"{oracle_pair}:{a}+{b}" for a, b in pairs]
    if grasp == "oracle":
        return oracle.fling_candidates(world), []
    from executive.adapters.heuristic import HeuristicPolicy
    from executive.adapters.perception import PerceptionFacade

    ctx = type("PolicyContext", (), {"garment": garment, "perception": PerceptionFacade(world, garment=garment)})()
    a = HeuristicPolicy(world, garment=garment, **(policy_kw or {})).act(world.camera.capture(), ctx, primitive="fling")
    flings = [c for c in (a, *a.alternatives) if c.primitive == "fling"]
    return [FlingAction(c.pose_1, c.pose_2) for c in flings], [str(c.details.get("source", "")) for c in flings]


def run_one(garment: str, seed: int, params, motion, grasp: str = "oracle",
            policy_kw: dict | None = None, flings: int = 1, sim: dict | None = None, start: str = "crumpled",
            oracle_pair: str = "") -> tuple[dict, np.ndarray | None]:
    """The crumpled start of ``seed`` (``start="flat"``: laid flat at ``benchmarks/flat_fold.py``'s seed-th pose) flung
    ``flings`` times (the arms home and the cloth at rest between), each on the current image; the row is the last
    fling's (its grasps and source, the coverage before and after it, the landing)."""
    from executive.bench.episode import SETTLE_S, retract
    from skills import SkillContext, oracle
    from skills.fling import Fling
    from world.errors import WorldError
    from world.sim import make_sim_world

    world = make_sim_world(garment, seed=seed, **(sim or {}))
    try:
        if start == "flat":
            from benchmarks.flat_fold import poses
            from world.garments import FlatPose

            world.lay_flat(FlatPose(*poses(seed + 1, 0)[seed]))  # flat_fold.py's seed-th pose (its --seed 0)
        else:
            world.reset_scene(seed)
        ctx = SkillContext(robot=world.robot, motion=motion, rng=np.random.default_rng(seed), world=world,
                           garment=garment)
        w0 = time.perf_counter()
        path = [oracle.coverage(world)]
        try:
            for k in range(flings):
                if k:
                    retract(world, motion, garment)
                    world.robot.wait(SETTLE_S)
                cands, sources = candidates(world, garment, grasp, policy_kw, oracle_pair)
                grasped = [(grasped_keypoint(world, a.pose_1), grasped_keypoint(world, a.pose_2)) for a in cands]
                res = Fling(params).run_first(cands, ctx)
                if not res.ok:
                    return {"seed": seed, "error": f"fling {k + 1} {res.reason.value}: {res.message}"}, None
                path.append(oracle.coverage(world))
            verdict, gray = flat_verdict(world, garment, motion)
            landed_x = float(world.ground_truth.node_positions()[:, 0].mean())  # the robot's base is at x = 0
        except WorldError as e:  # the cloth blew up: not judged
            return {"seed": seed, "error": f"{type(e).__name__}: {e}"}, None
        k = int(res.details.get("candidate", 0))
        return {"seed": seed, "coverage_before": path[-2], "coverage": path[-1], "coverage_path": path,
                "source": sources[k] if k < len(sources) else "", "landed_x_m": landed_x,
                "robot_s": res.robot_time_s, **grasp_row(world, grasped[k]),
                "tension": bool(res.plan is not None and "stretched_y" in res.plan.notes),
                "wall_s": time.perf_counter() - w0, **verdict}, gray
    finally:
        world.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--garment", default="towel")
    ap.add_argument("--seeds", type=int, default=10, help="how many crumpled starts")
    ap.add_argument("--first-seed", type=int, default=0)
    ap.add_argument("--flings", type=int, default=1, help="fling this many times, judge the last (default 1)")
    ap.add_argument("--grasp", choices=("oracle", "heuristic"), default="oracle",
                    help="ground-truth keypoint pairs, or the default heuristic policy's fling candidates")
    ap.add_argument("--start", choices=("crumpled", "flat"), default="crumpled",
                    help="crumpled as an episode starts (default), or laid flat at flat_fold.py's seed-th pose")
    ap.add_argument("--oracle-pair", choices=tuple(TOWEL_PAIRS), default="",
                    help="the towel held by two corners of this kind (--grasp oracle)")
    ap.add_argument("--fling-param", action="append", default=[], metavar="NAME=VALUE",
                    help="a skills.fling.FlingParams field")
    ap.add_argument("--policy-param", action="append", default=[], metavar="NAME=VALUE",
                    help="a keyword argument of the heuristic policy (--grasp heuristic), as run's --policy-param")
    ap.add_argument("--seed-list", default="", metavar="S,S,...", help="these seeds instead of --first-seed/--seeds")
    ap.add_argument("--images", type=Path, default=None, help="write each landed garment's image here")
    ap.add_argument("--sim", action="append", default=[], metavar="NAME=VALUE",
                    help="a world.sim.params.SimParams field (e.g. stack_grasp_height_m=0)")
    args = ap.parse_args()
    from world.garments import GARMENTS

    if args.garment not in GARMENTS:
        raise SystemExit(f"error: --garment {args.garment!r}: expected one of {', '.join(sorted(GARMENTS))}")
    if args.seeds < 1:
        raise SystemExit("error: --seeds must be at least 1")
    if args.flings < 1:
        raise SystemExit("error: --flings must be at least 1")
    params = fling_params(args.fling_param)
    if args.oracle_pair and (args.grasp != "oracle" or args.garment != "towel"):
        raise SystemExit("error: --oracle-pair is for --grasp oracle on the towel")
    if args.policy_param and args.grasp != "heuristic":
        raise SystemExit("error: --policy-param is for --grasp heuristic")
    policy_kw = policy_kwargs(args.policy_param)
    from benchmarks.flat_fold import sim_overrides

    sim = sim_overrides(args.sim)
    try:
        seeds = [int(v) for v in args.seed_list.split(",")] if args.seed_list else \
            list(range(args.first_seed, args.first_seed + args.seeds))
    except ValueError:
        raise SystemExit(f"error: --seed-list {args.seed_list!r}: expected integers separated by commas") from None
    import torch

    torch.set_num_threads(1)
    from skills.planning import make_motion_backend

    motion = make_motion_backend()
    if args.images:
        args.images.mkdir(parents=True, exist_ok=True)
    print(f"{'seed':>4} {'grasp cm':>8} {'span m':>6} {'cov0':>5} {'cov':>5} {'IoU':>5} {'kp cm':>6} {'worst':>20} {'high cm':>7} "
          f"{'robot s':>7} {'wall s':>6} {'seen':>5} {'tIoU':>5} {'gap px':>6} {'x m':>5}  flat  source")
    rows = []
    for seed in seeds:
        r, gray = run_one(args.garment, seed, params, motion, args.grasp, policy_kw, args.flings, sim, args.start,
                          args.oracle_pair)
        rows.append(r)
        if r.get("error"):
            print(f"{seed:4d}  not judged: {r['error']}", flush=True)
            continue
        if args.images is not None and gray is not None:
            import cv2

            cv2.imwrite(str(args.images / f"{args.garment}-seed{seed}.png"), gray)
        print(f"{seed:4d} {100 * r['grasp_miss_m']:8.1f} {r['pair_span_m']:6.2f} {r['coverage_before']:5.2f} {r['coverage']:5.2f} {r['iou']:5.2f} "
              f"{100 * r['keypoint_err_max_m']:6.1f} {r['worst_keypoint']:>20} {100 * r['height_max_m']:7.1f} "
              f"{r['robot_s']:7.1f} {r['wall_s']:6.1f} {r['seen_coverage']:5.2f} {r['template_iou']:5.2f} "
              f"{r['outline_gap_px']:6.1f} {r['landed_x_m']:5.2f}  "
              f"{'FLAT' if r['flat'] else '-':4}  {r['source']}", flush=True)
    judged = [r for r in rows if not r.get("error")]
    med = (lambda k: round(statistics.median(r[k] for r in judged), 3)) if judged else (lambda k: None)
    print(json.dumps({"garment": args.garment, "seeds": len(rows), "judged": len(judged),
                      "grasp": args.grasp, "start": args.start, "oracle_pair": args.oracle_pair,
                      "flings": args.flings, "flat": sum(r["flat"] for r in judged),
                      "at_keypoints": sum(r["grasp_miss_m"] <= AT_KEYPOINT_M for r in judged),
                      # pairs of keypoints held, by their rest-shape span (the towel: edges 0.30 / 0.50, diagonal 0.58)
                      "pair_spans_m": sorted(round(r["pair_span_m"], 2) for r in judged
                                             if not math.isnan(r["pair_span_m"])),
                      "sources": sorted({r["source"] for r in judged} - {""}),
                      "coverage_median": med("coverage"),
                      "iou_median": med("iou"), "keypoint_err_m_median": med("keypoint_err_max_m"),
                      "height_m_median": med("height_max_m"), "template_iou_median": med("template_iou"),
                      "outline_gap_px_median": med("outline_gap_px"),
                      "robot_s_median": med("robot_s"), "landed_x_m_median": med("landed_x_m"),
                      "wall_s_median": med("wall_s"), "params": args.fling_param,
                      "policy_params": args.policy_param, "sim": args.sim}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
