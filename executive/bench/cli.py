"""``python -m executive bench EXPERIMENT.yaml``: run every cell's trials and write a results folder."""

from __future__ import annotations

import json
import os
import shlex
import sys
import time
from datetime import datetime, timezone
from pathlib import Path


def add_parser(sub) -> None:
    b = sub.add_parser("bench", help="run an experiment file (cells x trials) and write a results folder",
                       description="Run N trials (default 15, seeds seed..seed+N-1, the same for every cell) of "
                       "every tree x garment x policy cell of EXPERIMENT and write results.json, table.md "
                       "(the paper's Table I layout), smoothing.png and timing.png.")
    b.add_argument("experiment")
    b.add_argument("--quick", action="store_true", help="2 trials per cell, towel and t-shirt cells only")
    b.add_argument("--episodes", type=int, help="trials per cell (overrides the file)")
    b.add_argument("--seed", type=int, help="the first trial's seed (overrides the file's seed:)")
    b.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="local worker processes "
                   "(default: the number of cores)")
    b.add_argument("--ray", metavar="ADDRESS", help="run the trials as Ray tasks (needs ray): 'local' starts Ray "
                   "on this machine, 'auto' joins the cluster `ray start` runs here, HOST:PORT or ray://HOST:PORT a "
                   "remote one")
    b.add_argument("--out", help="results folder (default: results/<experiment>-<quick|full>-<UTC date>)")
    b.add_argument("--cells", action="append", default=[], metavar="TEXT",
                   help="only cells whose name contains TEXT (repeatable)")
    b.add_argument("--backend", help="override the file's backend (e.g. mock for a dry run)")
    b.add_argument("--max-ticks", type=int, default=20000)
    b.add_argument("--quiet", action="store_true", help="no progress bar")
    b.add_argument("--from-jsonl", metavar="FILE", help="run nothing: write the results of the trials in FILE (the "
                   "episodes.jsonl of an earlier, possibly cut-short run of EXPERIMENT) into --out (default: FILE's "
                   "folder)")
    b.add_argument("--save-handover", metavar="DIR", default="",
                   help="simulation: keep each trial's cloth state where the fold begins as DIR/<cell>-seed<S>.npz "
                        "(benchmarks/flat_fold.py --states folds from there again)")
    b.add_argument("--start-states", metavar="DIR", default="",
                   help="simulation: start each trial from DIR's saved state of its seed (--save-handover's "
                        "<cell>-seed<S>.npz, that cell's or, if none, any of the garment's) instead of the seed's "
                        "crumpled reset: the fold again on what smoothing handed over")
    b.set_defaults(fn=cmd_bench)


def start_state(folder: str, cell: str, garment: str, seed: int) -> str:
    """The saved state a trial starts from (``--start-states``): ``<cell>-seed<seed>.npz`` in ``folder``, else
    another cell's state of that seed and garment; '' when there is none (an episode that never handed over)."""
    d = Path(folder)
    own = d / f"{cell}-seed{seed}.npz"
    if own.is_file():
        return str(own)
    from executive.bench.episode import load_handover

    for f in sorted(d.glob(f"*-seed{seed}.npz")):
        try:
            if load_handover(f)["garment"] == garment:
                return str(f)
        except ValueError:  # not a saved state: not this trial's
            continue
    return ""


def check_state(path: str) -> None:
    """A chosen start state must be laid as it is (its garment's node count): else one line naming the file (laid,
    it would make every trial that uses it an ERROR record)."""
    from executive.bench.episode import load_handover
    from executive.errors import ExecutiveError

    try:
        load_handover(path, check_nodes=True)
    except ValueError as e:
        raise ExecutiveError(f"--start-states {e}") from None


def read_trials(path: Path, names: set[str]) -> list[dict]:
    """The trial records of an episodes.jsonl; a torn last line (a run killed mid-write) is dropped, a record of a
    cell ``names`` does not hold is an error naming the line."""
    from executive.errors import ExecutiveError

    try:
        lines = path.read_text().splitlines()
    except OSError as e:
        raise ExecutiveError(f"--from-jsonl {path}: cannot read: {e.strerror}") from None
    out = []
    for i, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            r = json.loads(line)
        except json.JSONDecodeError:
            if i == len(lines):
                print(f"{path}:{i}: torn last line dropped", file=sys.stderr)
                continue
            raise ExecutiveError(f"{path}:{i}: not a JSON trial record") from None
        if r.get("cell") not in names:
            raise ExecutiveError(f"{path}:{i}: cell {r.get('cell')!r} is not in the experiment "
                                 f"(cells: {', '.join(sorted(names))})")
        out.append(r)
    return out


def preflight(cell, backend: str) -> str:
    """'' when the cell can run, else why it is skipped (a missing checkpoint, a policy that cannot be built)."""
    from executive import components
    from executive.bench.policies import NEEDS_CHECKPOINT, policy_kwargs, register_bench_policies
    from executive.errors import ExecutiveError
    from world.backends import make_world

    register_bench_policies()
    if cell.policy in NEEDS_CHECKPOINT:
        if not cell.checkpoint:
            return f"policy {cell.policy!r} needs a trained checkpoint: set 'checkpoint:' in the cell"
        if not Path(cell.checkpoint).is_file():
            return f"policy {cell.policy!r}: checkpoint {cell.checkpoint} does not exist (train one first)"
    world = make_world("mock", garment=cell.garment, seed=0)
    world.connect()
    try:
        components.resolve("policy", cell.policy, world=world,
                           **policy_kwargs(cell.policy, cell.checkpoint, 0, cell.garment, cell.policy_params))
    except (ExecutiveError, ValueError, OSError) as e:
        if cell.policy_params:  # the cell's own keyword arguments may be what is wrong: a mistake, not a skip
            try:
                components.resolve("policy", cell.policy, world=world,
                                   **policy_kwargs(cell.policy, cell.checkpoint, 0, cell.garment))
            except (ExecutiveError, ValueError, OSError):
                return str(e)
            raise ExecutiveError(f"cell {cell.name}: policy_params {cell.policy_params}: {e}") from None
        return str(e)
    finally:
        world.close()
    return ""


COMMIT_FILE = Path(__file__).with_name("COMMIT")  # "$Format:%h$" in the repository; git archive fills it in


def _commit() -> str:
    """The code's commit: from COMMIT in a ``git archive`` export, else from git ("-dirty" with local changes);
    "" when neither knows."""
    import subprocess

    try:
        stamped = COMMIT_FILE.read_text().strip()
    except OSError:
        stamped = ""
    if stamped and not stamped.startswith("$Format"):
        return stamped
    root = COMMIT_FILE.parents[2]
    try:
        top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=root, capture_output=True, text=True,
                             timeout=10).stdout.strip()
        if not top or Path(top).resolve() != root.resolve():  # not our checkout (an export inside another repo)
            return ""
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=root, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=root,
                               capture_output=True, text=True, timeout=10).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""
    return head + ("-dirty" if head and dirty else "")


def cmd_bench(a) -> int:
    from executive.bench.episode import Trial
    from executive.bench.experiment import load_experiment
    from executive.bench.parallel import import_ray, probe_ray_address, run_trials
    from executive.errors import ExecutiveError

    if a.episodes is not None and a.episodes < 1:
        raise ExecutiveError("--episodes must be >= 1")
    if a.seed is not None and a.seed < 0:
        raise ExecutiveError("--seed must be >= 0")
    if a.ray:  # fail before any work when the address is wrong, nothing answers there or ray is missing
        probe_ray_address(a.ray)
        import_ray()
    exp = load_experiment(a.experiment, quick=a.quick, episodes=a.episodes, seed=a.seed)
    backend = a.backend or exp.backend
    for flag, value in (("--save-handover", a.save_handover), ("--start-states", a.start_states)):
        if value and backend != "sim":  # cloth states are the simulator's: another world has none to save or lay
            raise ExecutiveError(f"{flag} needs the sim backend (this run's backend: {backend})")
    names = {c.name for c in exp.cells}  # an exact name selects that cell only, other text any cell containing it
    cells = [c for c in exp.cells if not a.cells or any(t == c.name or (t not in names and t in c.name)
                                                          for t in a.cells)]
    if not cells:
        raise ExecutiveError(f"no cell matches --cells {a.cells}; cells: {', '.join(c.name for c in exp.cells)}")
    mode = "quick" if a.quick else f"{max(c.episodes for c in cells)} trials per cell"
    stamp = datetime.now(timezone.utc).strftime("%Y-%m-%dT%H%MZ")
    if a.from_jsonl:
        out = Path(a.out or Path(a.from_jsonl).parent)
    else:
        out = Path(a.out or f"results/{exp.name}-{'quick' if a.quick else 'full'}-{stamp}")
    records, trials = [], []
    for c in cells:
        why = preflight(c, backend)
        records.append({"name": c.name, "method": c.method, "approach": c.approach, "tree": c.tree,
                        "garment": c.garment, "policy": c.policy, "checkpoint": c.checkpoint,
                        "instruction": c.instruction, "judge_with": c.judge_with, "policy_params": c.policy_params,
                        "skill_params": c.skill_params, "fold_settings": c.fold_settings,
                        "table": c.table, "curves": c.curves, "paper": c.paper,
                        "seeds": exp.seeds(c), "skipped": why, "episodes": []})
        print(f"cell {c.name}: " + (f"SKIPPED -- {why}" if why else f"{c.episodes} trials, seeds "
                                     f"{exp.seeds(c)[0]}..{exp.seeds(c)[-1]}"), file=sys.stderr)
    by_name = {r["name"]: r for r in records}
    n_max = max(c.episodes for c in cells)
    no_state, checked = {}, set()
    for i in range(n_max):  # trial-major: a partial run still covers every cell
        for c in cells:
            if i < c.episodes and not by_name[c.name]["skipped"]:
                state = start_state(a.start_states, c.name, c.garment, exp.seed + i) if a.start_states else ""
                if a.start_states and not state:  # that seed's episode never handed over to the fold
                    no_state.setdefault(c.name, []).append(exp.seed + i)
                    continue
                if state and state not in checked:
                    check_state(state)
                    checked.add(state)
                trials.append(Trial(c.name, c.tree, c.garment, c.policy, backend, exp.seed + i, i, exp.horizon,
                                    c.checkpoint, c.instruction, c.judge_with, dict(c.params), a.max_ticks,
                                    dict(c.policy_params), a.save_handover, state, dict(c.skill_params),
                                    dict(c.fold_settings)))
    for name, seeds in no_state.items():
        print(f"cell {name}: no saved state in {a.start_states} for seeds {', '.join(map(str, seeds))}: skipped",
              file=sys.stderr)
    if a.start_states and not trials:
        raise ExecutiveError(f"--start-states {a.start_states}: no saved state of any trial's seed and garment (it "
                             f"holds {len(list(Path(a.start_states).glob('*.npz')))} .npz files)")
    if a.start_states:
        skipped = sum(len(v) for v in no_state.values())
        mode = f"{mode}, from the saved states in {a.start_states} ({skipped} trials without one skipped)"
    out.mkdir(parents=True, exist_ok=True)
    log_path = out / "episodes.jsonl"
    if a.from_jsonl:
        done = read_trials(Path(a.from_jsonl), set(by_name))
        for r in done:
            by_name[r["cell"]]["episodes"].append(r)
        if Path(a.from_jsonl).resolve() != log_path.resolve():
            log_path.write_text("".join(json.dumps(r, default=str) + "\n" for r in done))
        return _finish(a, exp, out, records, backend, f"{len(done)} of {len(trials)} trials (from {a.from_jsonl})",
                       n_max, a.workers, 0.0)
    log_path.write_text("")

    def keep(r: dict) -> None:
        png = r.pop("final_png", b"")
        if png:  # the final image with the mask (green) and the fold rule's target (red)
            (out / "final").mkdir(exist_ok=True)
            (out / "final" / f"{r['cell'].replace('/', '_')}-seed{r['seed']}.png").write_bytes(png)
        with log_path.open("a") as f:
            f.write(json.dumps(r, default=str) + "\n")

    workers = 1 if a.ray else max(1, min(a.workers, len(trials) or 1))
    print(f"{len(trials)} trials on {'ray ' + a.ray if a.ray else f'{workers} local worker(s)'}; "
          f"results -> {out}", file=sys.stderr)
    t0 = time.perf_counter()
    n_done = 0
    try:
        for r in run_trials(trials, workers, a.ray, keep, not a.quiet):
            by_name[r["cell"]]["episodes"].append(r)
            n_done += 1
    except KeyboardInterrupt:  # keep what finished: the results of a cut-short run
        print(f"\ninterrupted: writing the {n_done} of {len(trials)} trials that finished", file=sys.stderr)
        mode = f"{mode}, interrupted after {n_done} of {len(trials)} trials"
    return _finish(a, exp, out, records, backend, mode, n_max, a.ray or workers, time.perf_counter() - t0)


def _finish(a, exp, out: Path, records: list[dict], backend: str, mode: str, n_max: int, workers,
            wall_s: float) -> int:
    from executive.bench.report import table_md, write_results

    meta = {"experiment": exp.name, "file": exp.path, "commit": _commit(), "mode": mode, "backend": backend, "horizon": exp.horizon,
            "seeds": f"{exp.seed}..{exp.seed + n_max - 1}", "workers": workers,
            "command": "python -m executive " + " ".join(shlex.quote(x) for x in sys.argv[1:])
            if sys.argv and sys.argv[0].endswith("__main__.py") else f"bench {a.experiment}",
            "date": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "wall_s": wall_s}
    write_results(out, meta, records, exp.horizon)
    print(table_md(records))
    print(json.dumps({r["name"]: ({"skipped": True} if r["skipped"] else {
        k: r["summary"][k] for k in ("trials", "success_rate", "smoothing_actions", "duration_s", "cycle_s", "fph",
                                     "grasp_success")}) for r in records}))  # last line: the figures
    print(f"results: {out}/table.md, results.json, smoothing.png, timing.png", file=sys.stderr)
    return 0
