"""One trial of one cell, run in whatever process calls :func:`run_trial` (a pool worker, a Ray task or the CLI).

A trial builds its own world (its own PyBullet client in simulation), policy, perception and motion backend, resets
the scene with the trial's seed, runs the tree once through :func:`executive.runner.run_episodes`, judges the final
state with :mod:`executive.bench.fold_success` and returns a plain, picklable dict (the episode record).
Worlds are cached per process and backend/garment; ``reset_scene(seed)`` rebuilds the scene, so a trial's result
depends only on its seed, never on which worker ran it or what ran before.
"""

from __future__ import annotations

import logging
import os
import time
import traceback
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

log = logging.getLogger(__name__)
_WORLDS: dict = {}


@dataclass(frozen=True)
class Trial:
    cell: str
    tree: str
    garment: str
    policy: str
    backend: str
    seed: int
    index: int
    horizon: int = 10
    checkpoint: str = ""
    instruction: str = ""
    judge_with: str = ""
    params: dict = field(default_factory=dict)
    max_ticks: int = 20000
    policy_params: dict = field(default_factory=dict)
    save_handover: str = ""  # a folder: the cloth's nodes where the fold begins go to <cell>-seed<seed>.npz there
    start_state: str = ""  # a saved cloth state (save_handover's npz) to start from instead of the seed's reset
    skill_params: dict = field(default_factory=dict)  # primitive -> {field: value} (the cell's skill_params)
    fold_settings: dict = field(default_factory=dict)  # InstructionFoldParams fields (the cell's fold_settings)


def init_worker(silence_stdout: bool = True) -> None:
    """Pool initializer: one thread per worker (the cores are the workers), quiet logs; C-level stdout (PyBullet's
    banners) goes to /dev/null in workers -- results come back as return values."""
    os.environ.setdefault("OMP_NUM_THREADS", "1")
    if silence_stdout:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, 1)
    try:
        import torch

        torch.set_num_threads(1)
    except ImportError:
        pass
    logging.getLogger().setLevel(logging.ERROR)


def _world(backend: str, garment: str, seed: int):
    from executive.runner import open_world

    key = (backend, garment)
    if key not in _WORLDS:
        _WORLDS[key] = open_world(backend, garment, seed)
    return _WORLDS[key]


def close_worlds() -> None:
    for w in _WORLDS.values():
        try:
            w.close()
        except Exception:  # closing is best effort
            pass
    _WORLDS.clear()


def _tree_params(trial: Trial):
    from executive.loader import load_tree

    params = {"horizon": trial.horizon, **trial.params}
    if trial.instruction and "instruction" in load_tree(trial.tree, params).params:
        params["instruction"] = trial.instruction
    spec = load_tree(trial.tree, params)
    return spec, str(spec.params.get("instruction", "") or "")


SETTLE_S = 3.0  # robot time the cloth rests before it is judged (the reference pauses 3 s after a fold)


def retract(world, motion, garment: str) -> str:
    """Open the grippers and send the arms home so the camera sees the garment as a reviewer would ('' or why
    not). Not part of the episode's robot time."""
    if motion is None:
        return "no motion backend"
    try:
        from skills.base import SkillContext
        from skills.home import Home, HomeAction

        res = Home().run(HomeAction(), SkillContext(robot=world.robot, motion=motion, world=world, garment=garment))
        return "" if getattr(res, "ok", True) else f"home: {getattr(res, 'reason', res)}"
    except Exception as e:  # judging goes on with the arms where they are
        return f"home: {type(e).__name__}: {e}"


def judge(world, perception, garment: str, instruction: str, motion=None) -> tuple[dict, bytes]:
    """Retract the arms, let the cloth settle ``SETTLE_S``, then the fold-success verdict (``{"error": ...}`` when
    it cannot be judged) and a PNG of the final image: the mask outline (green), the fitted target (red)."""
    import cv2
    import numpy as np

    from executive.bench.fold_success import FoldRuleError, fold_target, judge_fold, rigid_fit, silhouette

    gt = getattr(world, "ground_truth", None)
    if gt is None:
        return {"error": "no ground truth (not a simulated world)"}, b""
    retracted = retract(world, motion, garment)
    world.robot.wait(SETTLE_S)
    obs = world.camera.capture()
    mask = np.asarray(perception.segment(obs), bool)
    img = cv2.cvtColor(obs.gray, cv2.COLOR_GRAY2BGR)
    try:
        target = fold_target(garment, instruction or garment)
        nodes = gt.node_positions()
        v = judge_fold(target, nodes, mask, obs.intrinsics, obs.T_world_camera)
        R, t = rigid_fit(target.folded_xy[v.alternative], nodes[:, :2], v.mirrored)
        sil = silhouette(target.folded_xy[v.alternative] @ R.T + t, target.triangles, obs.intrinsics,
                         obs.T_world_camera)
        for m, colour in ((sil, (0, 0, 255)), (mask, (0, 200, 0))):
            cs, _ = cv2.findContours(m.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
            cv2.drawContours(img, cs, -1, colour, 1)
        out = {**v.to_dict(), "retract": retracted}
    except FoldRuleError as e:
        out = {"error": str(e)}
    return out, cv2.imencode(".png", img)[1].tobytes()


def _skills(world, trial: Trial):
    """The episode's primitives, those in ``trial.skill_params`` built with their params overridden."""
    from executive import components
    from executive.adapters.skills import wrap
    from executive.runner import LazySkills
    from skills.params import with_overrides

    over = {}
    for prim, fields in trial.skill_params.items():
        skill = components.resolve("skill", prim, world=world)
        skill.params = with_overrides(skill.params, fields, prim)
        over[prim] = wrap(skill, fields)
    return LazySkills(world, over)


def handover_path(trial: Trial) -> Path:
    return Path(trial.save_handover) / f"{trial.cell}-seed{trial.seed}.npz"


def save_handover(trial: Trial, ctx) -> None:
    """Keep the cloth's state where smoothing hands the garment to the fold (sim only: ground-truth nodes), for
    ``benchmarks/flat_fold.py --states``, which folds from there again: the fold alone, on what smoothing left."""
    gt = getattr(ctx.world, "ground_truth", None)
    if gt is None:
        return
    write_handover(handover_path(trial), gt.node_positions(), trial.garment, trial.seed, trial.cell,
                   ctx.metrics.coverage[-1] if ctx.metrics.coverage else np.nan, ctx.metrics.steps)


def write_handover(path: Path, nodes, garment: str, seed: int, cell: str, coverage: float = np.nan,
                   steps: int = 0) -> Path:
    """A cloth state in the format ``load_handover`` reads, written whole or not at all (a temporary file moved
    into place)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    np.savez_compressed(tmp, nodes=np.asarray(nodes, float), garment=garment, seed=int(seed), cell=cell,
                        coverage=coverage, steps=steps)
    os.replace(tmp, path)
    return path


def load_handover(path, check_nodes: bool = False) -> dict:
    """A state ``save_handover`` wrote: {"nodes": (N, 3), "garment": str, "coverage": float (nan if unknown)}.
    Raises ValueError naming the file when it is missing or not such a state; with ``check_nodes`` also when its
    garment is unknown or its node count is not that garment's (a state that would fail once laid)."""
    try:
        with np.load(path, allow_pickle=False) as z:
            st = {"nodes": np.asarray(z["nodes"], float), "garment": str(z["garment"]),
                  "coverage": float(z["coverage"]) if "coverage" in z else float("nan")}
    except (OSError, ValueError, KeyError) as e:
        raise ValueError(f"{path}: not a saved cloth state (npz with 'nodes' and 'garment'): {e}") from None
    if check_nodes:
        from world.errors import WorldError
        from world.garments import get_garment

        try:
            n = get_garment(st["garment"]).n_nodes
        except WorldError as e:
            raise ValueError(f"{path}: {e}") from None
        if st["nodes"].shape != (n, 3):
            raise ValueError(f"{path}: nodes of shape {st['nodes'].shape}, the {st['garment']} has ({n}, 3)")
    return st


def run_trial(trial: Trial) -> dict:
    """Run ``trial``; never raises (an exception of ours becomes status ERROR with its traceback's last line)."""
    from executive import components
    from executive.bench.policies import policy_kwargs, register_bench_policies
    from executive.errors import ComponentUnavailableError
    from executive.bench.stats import executed_smoothing_actions
    from executive.runner import RunConfig, run_episodes

    register_bench_policies()
    rec = {"cell": trial.cell, "seed": trial.seed, "index": trial.index, "garment": trial.garment,
           "policy": trial.policy, "tree": trial.tree}
    t0 = time.perf_counter()
    try:
        spec, instruction = _tree_params(trial)
        world = _world(trial.backend, trial.garment, trial.seed)
        kw = policy_kwargs(trial.policy, trial.checkpoint, trial.seed, trial.garment, trial.policy_params)
        policy = components.resolve("policy", trial.policy, world=world, **kw)
        perception = components.resolve("perception", "default", world=world)
        if trial.fold_settings:
            perception.fold_overrides = dict(trial.fold_settings)  # over the instruction's own settings
        try:
            motion = components.resolve("motion", "default", world=world)
        except ComponentUnavailableError:
            motion = None
        if trial.start_state:
            world.lay_nodes(load_handover(trial.start_state)["nodes"])
        cfg = RunConfig(episodes=1, seed=trial.seed, garment=trial.garment, max_ticks=trial.max_ticks,
                        on_fold_start=partial(save_handover, trial) if trial.save_handover else None,
                        reset_before_episode=not trial.start_state)
        m = run_episodes(spec, world, policy, perception, cfg, motion=motion, skills=_skills(world, trial))[0]
        m.episode = trial.index
        rec.update(m.to_dict())
        rec["fold_rule"], rec["final_png"] = judge(world, perception, trial.garment,
                                                   trial.judge_with or instruction, motion)
        rule_ok = rec["fold_rule"].get("success")
        within_h = m.steps <= trial.horizon
        rec["success"] = bool(m.folded and within_h and (rule_ok if "error" not in rec["fold_rule"] else
                                                          rec["fold_rule"]["error"].startswith("no ground truth")))
        rec["actions"] = [{"primitive": a["primitive"], "status": a["status"], "robot_time_s": a["robot_time_s"],
                           "reason": a["reason"], "folding": bool(a.get("folding", False)),
                           **({"label": a["label"]} if a.get("label") else {})} for a in rec["actions"]]
        rec["smoothing_actions_executed"] = executed_smoothing_actions(rec["actions"])
    except Exception as e:  # recorded, reported, left out of the statistics
        rec.update(status="ERROR", success=False, failure=f"{type(e).__name__}: {e}",
                   traceback=traceback.format_exc(limit=-3))
    rec["wall_s"] = time.perf_counter() - t0
    return rec

