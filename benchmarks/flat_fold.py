"""Folding a garment that already lies flat, judged by the bench's fold-success rule: the ceiling of the fold alone.

    python benchmarks/flat_fold.py [--garment towel] [--poses 12] [--seed 7] [--yaw-offset RAD] [--range KEY LO HI]
        [--fold-param NAME=VALUE ...] [--param NAME=VALUE ...] [--sim NAME=VALUE ...] [--per-line]
        [--states FILE ...] [--instruction NAME_OR_FILE] [--save-states DIR] [--repeat K [--shift-m M]]

The garment is laid flat at ``--poses`` poses drawn from ``--seed`` (x 0.40-0.48 m, y -0.05-0.05 m, yaw -0.08-0.08
rad: what a smoothing policy hands over at its best; ``--yaw-offset`` turns every pose, e.g. by pi/2 so that the
fold's turn runs first), then ``skills.instruction_fold.fold_instruction`` folds its own instruction (the turn, the
move before a line and the single-arm fallbacks included, as in the trees) and ``executive.bench.episode.judge``
applies the rule (IoU >= 0.70 with the ideal fold, every keypoint within 6 cm, no node above 6 cm). ``--fold-param``
/ ``--param`` / ``--sim`` override a ``skills.fold.FoldParams`` / ``InstructionFoldParams`` /
``world.sim.params.SimParams`` field for a comparison (``--sim self_collision=true``: folded layers rest on each
other); the fold settings are the defaults, then the instruction file's own ``params``, then these flags.
``--per-line`` also measures the cloth after each line: the worst named keypoint's distance from where the lines so
far put it (the rule's keypoint criterion, line by line: which line went wrong). ``--states`` starts
from saved cloth states instead of flat poses (``python -m executive bench --save-handover DIR`` keeps each
episode's hand-over to the fold as DIR/<cell>-seed<S>.npz): the skills' fold loop on what smoothing left (the
bench's ``--start-states DIR`` runs the tree's fold on them instead). ``--instruction`` folds with another
instruction (a name in trees/instructions/ or a .yaml / .json file, e.g. the same lines in another order) and judges
the fold against that instruction's own target on this garment (``executive.bench.fold_success.fold_target``).
``--save-states DIR`` folds nothing: it saves each flat pose as a hand-over state (``flat-seed<i>.npz``) for the
bench's ``--start-states DIR``, so a tree folds from the same poses. Prints a row per pose,
and as the LAST line one JSON object: pass count, the medians of IoU, worst keypoint and highest node, how many
poses fail each criterion, robot and wall time (with ``--per-line``, ``line_kp_m_median`` and
``line_height_m_median``, the highest node after each line: one per line). Each row also
gives ``raised``, the share of the start's mask standing more than 8 mm above its median height
(``perception.segmentation.raised_fraction``), and the JSON splits the passes by it (``passed_by_start``: starts
at most ``FLAT_START_RAISED`` raised, and the rest): a towel handed over with its held edge bunched folds far worse
than one handed over flat (twenty-first session: 1/14 against 21/30 on 44 saved hand-overs). ``--repeat K`` folds
each start K times, the copies moved rigidly by ``--shift-m`` (0.5 mm): the cloth is chaotic, so one verdict per start
says little about a setting (docs/evaluation.md, twenty-first session); the passes of the copies do.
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
import yaml

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

RANGES = {"x": (0.40, 0.48), "y": (-0.05, 0.05), "yaw": (-0.08, 0.08)}
FLAT_START_RAISED = 0.01  # the heuristic's done_max_raised: at most 1 % of the mask standing up counts as flat


def repeated(starts: list[tuple], repeat: int, shift_m: float, seed: int = 0) -> list[tuple]:
    """Each start, then ``repeat - 1`` copies of it moved rigidly by ``shift_m`` in a seeded random direction (a flat
    pose's x, y; a saved state's nodes): the same start a hair elsewhere. The cloth is chaotic, so a copy's verdict
    can differ; their pass rate says how likely the start is to pass, which one verdict does not."""
    rng = np.random.default_rng(seed)
    out = []
    for label, g, pose, nodes in starts:
        out.append((label, g, pose, nodes))
        for r in range(1, repeat):
            a = rng.uniform(0.0, 2.0 * np.pi)
            dx, dy = shift_m * np.cos(a), shift_m * np.sin(a)
            if nodes is None:
                out.append((f"{label[:16]} ~{r}", g, (pose[0] + dx, pose[1] + dy, pose[2]), None))
            else:
                out.append((f"{label[:16]} ~{r}", g, None, nodes + np.array([dx, dy, 0.0])))
    return out


def per_line_medians(rows: list[dict], k: int) -> list[float]:
    """Per line, the median over ``rows`` of item ``k`` of their ``line_kp`` entries (rows that folded fewer lines
    count for the lines they folded)."""
    n = max((len(r["line_kp"]) for r in rows), default=0)
    return [round(statistics.median(r["line_kp"][i][k] for r in rows if len(r["line_kp"]) > i), 3) for i in range(n)]


def passed_by_start(rows: list[dict], flat_max: float = FLAT_START_RAISED) -> dict:
    """Judged rows' passes split by how much of the start stood up: {"flat": [passed, n], "raised": [passed, n]}
    (flat: ``raised_start`` at most ``flat_max``)."""
    out = {"flat": [0, 0], "raised": [0, 0]}
    for r in rows:
        if r.get("error"):
            continue
        k = out["flat" if r["raised_start"] <= flat_max else "raised"]
        k[0] += bool(r["success"])
        k[1] += 1
    return out


def poses(n: int, seed: int, yaw_offset: float = 0.0, ranges: dict | None = None) -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(seed)
    ranges = dict(RANGES, **(ranges or {}))
    out = [tuple(float(rng.uniform(*ranges[k])) for k in ("x", "y", "yaw")) for _ in range(n)]
    return [(x, y, yaw + yaw_offset) for x, y, yaw in out]


def pairs_mapping(pairs: list[str], flag: str) -> dict:
    """NAME=VALUE pairs as a mapping, values read as YAML; one line naming the flag on a pair without '='."""
    kw = {}
    for p in pairs:
        k, sep, v = p.partition("=")
        if not sep or not k:
            raise SystemExit(f"error: {flag} {p!r}: expected NAME=VALUE")
        kw[k] = yaml.safe_load(v)
    return kw


def fold_settings(instruction: str, param: dict, fold_param: dict):
    """The InstructionFoldParams a fold of ``instruction`` runs with: the defaults, the instruction file's own
    ``params``, then ``--param`` / ``--fold-param`` on top; one line naming the file or the flag when one is bad."""
    from perception.errors import InstructionError
    from perception.instructions import load_instruction
    from skills.fold import FoldParams
    from skills.instruction_fold import InstructionFoldParams, instruction_params
    from skills.params import BadParamsError, with_overrides

    for cls, over, flag in ((InstructionFoldParams, param, "--param"), (FoldParams, fold_param, "--fold-param")):
        try:
            with_overrides(cls(), over, flag)
        except BadParamsError as e:
            raise SystemExit(f"error: {e}") from None
    over = dict(param)
    if fold_param:
        over["fold"] = {**(param.get("fold") or {}), **fold_param}
    try:
        return instruction_params(load_instruction(instruction), over, where="--param")
    except InstructionError as e:
        raise SystemExit(f"error: instruction {e}") from None
    except BadParamsError as e:  # a value out of its range (its kind was checked above)
        raise SystemExit(f"error: {e}") from None


def overrides(cls, pairs: list[str], flag: str):
    """``cls()`` with NAME=VALUE fields replaced (values read as YAML, checked by ``skills.params.with_overrides``);
    one line naming the flag on a bad pair."""
    from skills.params import BadParamsError, with_overrides

    kw = pairs_mapping(pairs, flag)
    try:
        out = with_overrides(cls(), kw, cls.__name__)
    except BadParamsError as e:
        raise SystemExit(f"error: {flag}: {e}") from None
    if hasattr(out, "validate"):  # SimParams checks its own ranges
        from world.errors import WorldError

        try:
            out.validate()
        except WorldError as e:
            raise SystemExit(f"error: {flag}: {e}") from None
    return out


def sim_overrides(pairs: list[str]) -> dict:
    """``--sim NAME=VALUE`` pairs as ``make_sim_world`` keywords: only the fields that differ from ``SimParams()``
    (checked by ``overrides``, one line naming the flag on a bad name or value)."""
    from world.sim.params import SimParams

    default = SimParams()
    return {k: v for k, v in dataclasses.asdict(overrides(SimParams, pairs, "--sim")).items()
            if v != getattr(default, k)}


def load_state(path: Path, garment: str | None) -> tuple[str, str, None, np.ndarray]:
    """A saved cloth state (``--save-handover``'s npz) as a start: (row label, garment, None, nodes (N, 3)); one line
    naming the file on a missing file, a file of another kind, another garment than ``--garment`` or a node count
    that is not its garment's."""
    from executive.bench.episode import load_handover

    try:
        st = load_handover(path, check_nodes=True)
    except ValueError as e:
        raise SystemExit(f"error: --states {e}") from None
    if garment and st["garment"] != garment:
        raise SystemExit(f"error: --states {path}: a {st['garment']} state, not {garment} (--garment)")
    return f"{path.stem[-12:]} c{st['coverage']:4.2f}", st["garment"], None, st["nodes"]


def run_one(garment: str, pose, params, motion, sim: dict | None = None, per_line: bool = False,
            nodes: np.ndarray | None = None, instruction: str | None = None) -> dict:
    """Lay ``garment`` flat at ``pose`` (or, with ``nodes``, its cloth nodes there: a saved state), fold its
    instruction (or ``instruction``), judge it against that instruction's target. With ``per_line``, ``line_kp``
    lists after each line the worst named keypoint's distance (m) from where the lines so far put it, its name
    (``executive.bench.fold_success.partial_fold_errors``) and the highest node above the mattress (m)."""
    from executive.adapters.perception import PerceptionFacade
    from executive.bench.episode import judge
    from executive.bench.fold_success import fold_target, partial_fold_errors
    from perception.segmentation import raised_fraction, segment_observation
    from skills import SkillContext
    from skills.instruction_fold import fold_instruction
    from world.errors import WorldError
    from world.garments import FlatPose
    from world.sim import make_sim_world
    from world.types import MATTRESS_TOP_Z_M

    instruction = instruction or garment
    world = make_sim_world(garment, seed=0, **(sim or {}))
    try:
        if nodes is not None:
            world.lay_nodes(nodes)
        else:
            world.lay_flat(FlatPose(*pose))
        obs = world.camera.capture()
        raised = raised_fraction(segment_observation(obs).mask, obs)
        ctx = SkillContext(robot=world.robot, motion=motion, world=world, garment=garment)
        w0 = time.perf_counter()
        line_kp = []

        def after_line(i, alternative, _rep):
            now = world.ground_truth.node_positions()
            err = partial_fold_errors(fold_target(garment, instruction), alternative, i + 1, now)
            worst = max(err, key=err.get)
            line_kp.append((round(err[worst], 4), worst, round(float(now[:, 2].max() - MATTRESS_TOP_Z_M), 4)))

        try:
            rep = fold_instruction(ctx, instruction, params, after_line if per_line else None)
            verdict, _ = judge(world, PerceptionFacade(world, garment=garment), garment, instruction, motion)
        except WorldError as e:  # the cloth blew up (seen with --sim self_collision=true): this pose is not judged
            return {"pose": pose, "error": f"{type(e).__name__}: {e}", "wall_s": time.perf_counter() - w0,
                    "raised_start": raised}
        single = sum(1 for r in rep.lines if r.result is not None and r.result.plan is not None
                     and len(r.result.plan.notes.get("arms", ())) == 1)
        return {"pose": pose, "raised_start": raised, "lines_ok": sum(r.ok for r in rep.lines), "lines": len(rep.lines),
                "single_arm_lines": single, "moves": sum(len(r.moves) for r in rep.lines),
                "turned": rep.turn is not None, "robot_s": rep.robot_time_s,
                "wall_s": time.perf_counter() - w0, **{k: verdict.get(k) for k in ("success", "iou",
                                                                                   "keypoint_err_max_m",
                                                                                   "height_max_m", "error")},
                "reasons": verdict.get("reasons", []), **({"line_kp": line_kp} if per_line else {})}
    finally:
        world.close()


def save_flat_state(garment: str, pose, path: Path, sim: dict | None = None) -> Path:
    """``garment`` laid flat at ``pose``, saved as a hand-over state (``executive.bench.episode.write_handover``:
    coverage nan) at ``path``."""
    from executive.bench.episode import write_handover
    from world.garments import FlatPose
    from world.sim import make_sim_world

    world = make_sim_world(garment, seed=0, **(sim or {}))
    try:
        world.lay_flat(FlatPose(*pose))
        nodes = world.ground_truth.node_positions()
    finally:
        world.close()
    return write_handover(path, nodes, garment, int(path.stem.rsplit("seed", 1)[-1]), "flat")


def check_instruction(garment: str, instruction: str | None) -> None:
    """One line naming ``--instruction`` when it cannot be loaded or judged on ``garment`` (no file, a bad file, a
    template that does not fit the garment)."""
    from executive.bench.fold_success import FoldRuleError, fold_target

    if instruction:
        try:
            fold_target(garment, instruction)
        except FoldRuleError as e:
            raise SystemExit(f"error: --instruction {instruction}: {e.reason}") from None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--garment", default=None, help="towel (default) or tshirt; with --states, the files' garment")
    ap.add_argument("--poses", type=int, default=12)
    ap.add_argument("--seed", type=int, default=7)
    ap.add_argument("--yaw-offset", type=float, default=0.0, metavar="RAD",
                    help="added to every pose's yaw (1.5708: the garment lies along x and the fold turns it first)")
    ap.add_argument("--range", nargs=3, action="append", default=[], metavar=("KEY", "LO", "HI"),
                    help="draw the poses' x, y or yaw from [LO, HI] (m, rad) instead of " + str(RANGES))
    ap.add_argument("--fold-param", action="append", default=[], metavar="NAME=VALUE",
                    help="a skills.fold.FoldParams field")
    ap.add_argument("--param", action="append", default=[], metavar="NAME=VALUE",
                    help="a skills.instruction_fold.InstructionFoldParams field")
    ap.add_argument("--sim", action="append", default=[], metavar="NAME=VALUE",
                    help="a world.sim.params.SimParams field (e.g. self_collision=true)")
    ap.add_argument("--states", nargs="+", type=Path, default=[], metavar="FILE",
                    help="fold from these saved cloth states (python -m executive bench --save-handover DIR: "
                         "DIR/*.npz, an episode's hand-over to the fold) instead of flat poses")
    ap.add_argument("--repeat", type=int, default=1, metavar="K",
                    help="fold each start K times, copies 2..K moved rigidly by --shift-m (a pass rate per start)")
    ap.add_argument("--shift-m", type=float, default=0.0005, metavar="M",
                    help="how far --repeat moves each copy (m, default 0.5 mm)")
    ap.add_argument("--instruction", default=None, metavar="NAME_OR_FILE",
                    help="fold with this instruction (a name or a .yaml/.json file) instead of the garment's own, "
                         "judged against its own target")
    ap.add_argument("--save-states", type=Path, default=None, metavar="DIR",
                    help="only lay each flat pose and save it as DIR/flat-seed<i>.npz (a hand-over state: the "
                         "bench's --start-states DIR then runs a tree's fold from the same flat poses); no fold")
    ap.add_argument("--per-line", action="store_true",
                    help="after each line, the worst keypoint's distance from where the lines so far put it")
    args = ap.parse_args()
    import torch

    torch.set_num_threads(1)
    from skills.planning import make_motion_backend

    param, fold_param = pairs_mapping(args.param, "--param"), pairs_mapping(args.fold_param, "--fold-param")
    sim = sim_overrides(args.sim)
    ranges = {}
    for key, lo, hi in args.range:
        if key not in RANGES:
            raise SystemExit(f"error: --range {key}: expected one of {', '.join(RANGES)}")
        try:
            ranges[key] = (float(lo), float(hi))
        except ValueError:
            raise SystemExit(f"error: --range {key} {lo} {hi}: LO and HI must be numbers") from None
    if args.repeat < 1 or not 0.0 <= args.shift_m <= 0.05:
        raise SystemExit(f"error: --repeat {args.repeat} --shift-m {args.shift_m}: expected K >= 1 and 0 <= M <= 0.05")
    if args.repeat > 1 and args.save_states:
        raise SystemExit("error: --save-states saves each pose once; it does not take --repeat")
    starts = [(f"{x:5.2f} {y:6.3f} {yaw:6.3f}", args.garment or "towel", (x, y, yaw), None)
              for x, y, yaw in poses(args.poses, args.seed, args.yaw_offset, ranges)] if not args.states else \
        [load_state(f, args.garment) for f in args.states]
    starts = repeated(starts, args.repeat, args.shift_m, args.seed)
    garment = starts[0][1] if starts else (args.garment or "towel")
    settings = {}  # garment -> the InstructionFoldParams its fold runs with
    for g in dict.fromkeys(st[1] for st in starts):  # every garment the starts hold (--states may mix them)
        check_instruction(g, args.instruction)
        settings[g] = fold_settings(args.instruction or g, param, fold_param)
    if args.save_states:
        if args.states:
            raise SystemExit("error: --save-states lays flat poses; it does not take --states")
        for i, (label, g, pose, _) in enumerate(starts):
            print(f"{label}  -> {save_flat_state(g, pose, args.save_states / f'flat-seed{i}.npz', sim)}", flush=True)
        print(json.dumps({"garment": garment, "saved": len(starts), "dir": str(args.save_states)}))
        return 0
    motion = make_motion_backend()
    print(f"{'start' if args.states else '    x      y    yaw':<19} {'lines':>6} {'1-arm':>5} {'IoU':>5} {'kp cm':>6} "
          f"{'high cm':>7} {'raised':>6} {'robot s':>7} {'wall s':>6}  verdict")
    rows = []
    for label, g, pose, nodes in starts:
        r = run_one(g, pose, settings[g], motion, sim, args.per_line, nodes, args.instruction)
        rows.append(r)
        if r.get("error"):
            print(f"{label:<19}  not judged: {r['error']}", flush=True)
            continue
        print(f"{label:<19} {r['lines_ok']:>3}/{r['lines']:<2} "
              f"{r['single_arm_lines']:5d} {r['iou']:5.2f} {100 * r['keypoint_err_max_m']:6.1f} "
              f"{100 * r['height_max_m']:7.1f} {r['raised_start']:6.3f} {r['robot_s']:7.1f} {r['wall_s']:6.1f}  "
              + ("PASS" if r["success"] else "fail: " + "; ".join(r["reasons"])), flush=True)
        if args.per_line:
            print("      after each line, worst keypoint (highest node): " + ", ".join(
                f"{i + 1}: {100 * e:.1f} cm {name} ({100 * hi:.1f} cm)"
                for i, (e, name, hi) in enumerate(r["line_kp"])), flush=True)
    judged = [r for r in rows if not r.get("error")]
    med = (lambda k: round(statistics.median(r[k] for r in judged), 3)) if judged else (lambda k: None)
    fails = lambda word: sum(any(word in s for s in r["reasons"]) for r in judged)  # noqa: E731
    print(json.dumps({"garment": garment, "poses": len(rows), "judged": len(judged),
                      "passed": sum(bool(r["success"]) for r in judged),
                      "repeat": args.repeat, "shift_m": args.shift_m if args.repeat > 1 else 0.0,
                      "all_lines_folded": sum(r["lines_ok"] == r["lines"] for r in judged),
                      "iou_median": med("iou"), "keypoint_err_m_median": med("keypoint_err_max_m"),
                      "height_m_median": med("height_max_m"), "fail_iou": fails("IoU"),
                      "fail_keypoint": fails("keypoint"), "fail_height": fails("resting"),
                      "start_raised_median": med("raised_start"), "passed_by_start": passed_by_start(judged),
                      "robot_s_median": med("robot_s"), "wall_s_median": med("wall_s"),
                      "moves_median": med("moves"),
                      **({"line_kp_m_median": per_line_medians(judged, 0),
                          "line_height_m_median": per_line_medians(judged, 2)} if args.per_line and judged else {}),
                      "instruction": args.instruction or garment, "yaw_offset": args.yaw_offset,
                      "ranges": dict(RANGES, **ranges),
                      "params": dict(kv.split("=", 1) for kv in args.param + args.fold_param + args.sim)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
