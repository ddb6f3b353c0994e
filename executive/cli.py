"""``python -m executive``: run, validate, show, list and export behaviour trees.

Exit codes: 0 success; 1 a tree, component or episode failed (one message, no traceback); 2 bad command line;
3 an internal error (``--debug`` shows the traceback); 130 interrupted.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import sys
import time
from pathlib import Path

import yaml

from executive.errors import ExecutiveError

log = logging.getLogger("executive")


def _params(pairs: list[str], flag: str = "--param") -> dict:
    out = {}
    for p in pairs or []:
        k, sep, v = p.partition("=")
        if not sep or not k:
            raise ExecutiveError(f"{flag} expects NAME=VALUE, got {p!r}")
        out[k.strip()] = yaml.safe_load(v)
    return out


def _load(path: str, params: dict | None = None):
    from executive.loader import load_tree

    return load_tree(path, params)


class Progress:
    """One status line on stderr (rewritten in place on a terminal, throttled otherwise)."""

    def __init__(self, enabled: bool):
        self.enabled, self.tty, self.last = enabled, sys.stderr.isatty(), 0.0
        self.prefix = ""

    def __call__(self, msg: str) -> None:
        now = time.monotonic()
        if not self.enabled or now - self.last < (0.1 if self.tty else 5.0):
            return
        self.last = now
        line = f"{self.prefix} {msg}"
        sys.stderr.write(("\r" + line[:150].ljust(150)) if self.tty else line + "\n")
        sys.stderr.flush()

    def done(self) -> None:
        if self.enabled and self.tty:
            sys.stderr.write("\n")


def cmd_validate(a) -> int:
    from executive.errors import TreeValidationError

    bad = 0
    for t in a.trees:
        if _is_instruction(t):
            bad += _validate_instruction(t)
            continue
        try:
            spec = _load(t, _params(a.param))
            print(f"ok  {t}  ({sum(1 for _ in spec.root.iterate())} nodes, {len(spec.files)} files)")
        except TreeValidationError as e:
            bad += 1
            print(str(e), file=sys.stderr)
    return 1 if bad else 0


def _is_instruction(path: str) -> bool:
    """A fold instruction rather than a tree: the authors' JSON, or YAML with ``alternatives`` at the top."""
    p = Path(path)
    if p.suffix == ".json":
        return True
    try:
        top = yaml.safe_load(p.read_text())
    except (OSError, yaml.YAMLError):
        return False  # the tree loader says what is wrong with it
    return isinstance(top, dict) and "alternatives" in top and "root" not in top


def _validate_instruction(path: str) -> int:
    """Load a fold instruction and check its fold settings; one line either way; 1 when bad."""
    from perception.errors import InstructionError
    from perception.instructions import load_instruction
    from skills.instruction_fold import instruction_params

    try:
        inst = load_instruction(path)
        instruction_params(inst)
    except InstructionError as e:
        print(str(e), file=sys.stderr)
        return 1
    n = {len(alt.lines) for alt in inst.alternatives}
    print(f"ok  {path}  (instruction {inst.name!r}: {len(inst.alternatives)} alternative(s) of "
          f"{'/'.join(map(str, sorted(n)))} lines, {len(inst.params)} fold setting(s))")
    return 0


def cmd_show(a) -> int:
    spec = _load(a.tree, _params(a.param))
    if a.dot:
        import py_trees

        from executive.build import build_tree

        print(py_trees.display.dot_tree(build_tree(spec)).to_string())
    else:
        from executive.display import unicode_tree

        print(unicode_tree(spec))
    return 0


def cmd_list(a) -> int:
    import executive.loader  # noqa: F401  (registers every node)
    from executive import components
    from executive.display import catalogue

    print(catalogue())
    print("== components (executive.components) ==")
    for kind, targets in components.TARGETS.items():
        for name in components.names(kind):
            print(f"{kind:<10} {name:<16} {targets.get(name, '(registered factory)')}")
    return 0


def cmd_export(a) -> int:
    from executive.xml_export import to_xml

    xml = to_xml(_load(a.tree, _params(a.param)))
    if a.output:
        Path(a.output).write_text(xml)
        print(f"wrote {a.output}")
    else:
        sys.stdout.write(xml)
    return 0


def cmd_run(a) -> int:
    from executive import components
    from executive.errors import ComponentUnavailableError
    from executive.metrics import format_table, summarise
    from executive.recording import Recorder, RerunRecorder
    from executive.runner import RunConfig, open_world, run_episodes

    spec = _load(a.tree, _params(a.param))
    for kind, name in (("policy", a.policy), ("perception", a.perception)):  # before opening a world
        if name not in components.names(kind):
            raise ComponentUnavailableError(kind, name, None, "unknown name", components.names(kind))
    if a.backend == "yumi" and not a.config:
        raise ExecutiveError("--backend yumi needs --config FILE (example: world/yumi_hw/yumi_example.yaml)")
    if a.config and a.backend != "yumi":
        raise ExecutiveError(f"--config is for --backend yumi (the hardware configuration), not {a.backend!r}")
    fold_settings = _params(a.fold_setting, "--fold-setting")
    if "fold" in fold_settings:
        raise ExecutiveError("--fold-setting fold: the fold primitive's own settings come from the instruction file's "
                             "params.fold (or an experiment cell's skill_params), not from here")
    if fold_settings and "instruction" not in spec.params:
        raise ExecutiveError(f"--fold-setting: {spec.name} folds no instruction (it has no 'instruction' param)")
    if "instruction" in spec.params:  # the fold instruction and its settings, before a world opens
        from executive.adapters.instruction_check import check_tree_instruction
        from perception.errors import InstructionError
        from skills.params import BadParamsError

        try:
            check_tree_instruction(a.garment, spec.params, fold_settings)
        except InstructionError as e:
            raise ExecutiveError(f"instruction: {e}") from None
        except BadParamsError as e:
            raise ExecutiveError(f"--fold-setting {e.key.removeprefix('override.')}: {e.problem}") from None
    world = open_world(a.backend, a.garment, a.seed, config_path=a.config)
    judged_by_rule = a.backend == "sim"  # the simulator's ground truth: the bench's fold rule (mock: no physics)
    recorder = RerunRecorder(a.record) if a.record else Recorder()
    try:
        kw = {"checkpoint": a.checkpoint} if a.checkpoint else {}
        kw.update(_params(a.policy_param, "--policy-param"))
        policy = components.resolve("policy", a.policy, world=world, **kw)
        perception = components.resolve("perception", a.perception, world=world)
        if fold_settings:
            perception.fold_overrides = dict(fold_settings)  # over the instruction's own settings
        try:
            motion = components.resolve("motion", "default", world=world)
        except ComponentUnavailableError as e:
            log.info("no motion backend for skills: %s", e)
            motion = None
        progress = Progress(not a.quiet)
        events = None if a.quiet else (lambda line: print(line, file=sys.stderr, flush=True))
        cfg = RunConfig(episodes=a.episodes, seed=a.seed, garment=a.garment, max_ticks=a.max_ticks,
                        progress=progress, events=events, reset_before_episode=not a.no_reset)
        episodes, verdicts = [], []
        for i in range(a.episodes):
            progress.prefix = f"[{spec.name} ep {i + 1}/{a.episodes} seed {a.seed + i}]"
            cfg_i = RunConfig(**{**cfg.__dict__, "episodes": 1, "seed": a.seed + i})
            m = run_episodes(spec, world, policy, perception, cfg_i, recorder, motion=motion)[0]
            m.episode = i
            episodes.append(m)
            progress.done()
            print(f"episode {i}: {m.status} after {m.smoothing_actions} smoothing actions, "
                  f"{m.duration_s:.1f} s robot time" + (f" -- {m.failure}" if m.failure else ""), file=sys.stderr)
            verdicts.append(_judge_fold(world, perception, motion, spec, a.garment) if m.folded else None)
    finally:
        recorder.close()
        world.close()
    print(format_table(episodes))
    for m, v in zip(episodes, verdicts):
        if v:
            print(f"episode {m.episode}: {_verdict_line(v)}")
    if judged_by_rule:  # the bench's success: the fold rule, not the tree's status
        judged = [v for v in verdicts if v and "error" not in v]
        print(f"fold rule: {sum(bool(v['success']) for v in judged)}/{len(episodes)} episodes pass "
              f"({len(episodes) - len(judged)} not folded or not judged; docs/evaluation.md)")
    if a.json:
        Path(a.json).write_text(json.dumps({"episodes": [{**e.to_dict(), "fold_rule": v}
                                                         for e, v in zip(episodes, verdicts)],
                                            "summary": summarise(episodes)}, indent=1, default=str))
    if a.record:
        print(f"recording: {a.record} ({Path(a.record).stat().st_size / 1e6:.1f} MB)")
    return 0 if all(e.status == "SUCCESS" for e in episodes) else 1


def _judge_fold(world, perception, motion, spec, garment: str) -> dict | None:
    """In simulation, the bench's fold-success rule on the folded garment (docs/evaluation.md); None elsewhere. The
    2-second fold is judged against the garment's own instruction, as the bench does."""
    if getattr(world, "ground_truth", None) is None:
        return None
    from executive.bench.episode import judge

    inst = str(spec.params.get("instruction", "") or "")
    verdict, _png = judge(world, perception, garment, "" if inst.startswith("2s") else inst, motion)
    return verdict


def _verdict_line(v: dict) -> str:
    if "error" in v:
        return f"fold rule not applied: {v['error']}"
    head = (f"fold rule (sim ground truth) {'PASS' if v['success'] else 'FAIL'}: IoU {v['iou']:.2f}, worst keypoint "
            f"{100 * v['keypoint_err_max_m']:.1f} cm, highest node {100 * v['height_max_m']:.1f} cm")
    return head + ("" if v["success"] else " -- " + "; ".join(v.get("reasons", [])))


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage wall
        self.exit(2, f"{self.prog}: error: {message} (see --help)\n")


def build_parser() -> argparse.ArgumentParser:
    p = _Parser(prog="python -m executive", description="Behaviour trees for SpeedFolding: run, validate, "
                "show, list and export YAML trees (trees/*.yaml).")
    p.add_argument("--debug", action="store_true", help="log at DEBUG and show tracebacks of internal errors")
    p.add_argument("--plugin", action="append", default=[], metavar="MODULE",
                   help="import MODULE first (it may register components with executive.components.register)")
    sub = p.add_subparsers(dest="command", required=True, parser_class=_Parser)

    r = sub.add_parser("run", help="run episodes of a tree", description="Run episodes of TREE and print a "
                       "per-episode summary (robot time). Exit 0 only when every episode succeeded.")
    r.add_argument("tree")
    r.add_argument("--garment", default="tshirt", help="garment (default: tshirt)")
    r.add_argument("--seed", type=int, default=0, help="seed of the first episode (then +1 per episode)")
    r.add_argument("--episodes", type=int, default=1)
    r.add_argument("--backend", default="sim", help="world backend: sim (default) | mock (tests only) | yumi "
                   "(hardware, needs --config) (world.backends)")
    r.add_argument("--config", metavar="FILE", help="hardware configuration for --backend yumi "
                   "(example: world/yumi_hw/yumi_example.yaml)")
    r.add_argument("--record", metavar="FILE.rrd", help="write a rerun recording")
    r.add_argument("--policy", default="heuristic", help="policy name in executive.components: heuristic (default, "
                   "image only), bimama (--checkpoint), max_value_map, oracle (sim ground truth: data collection)")
    r.add_argument("--checkpoint", help="policy checkpoint (passed to the policy as checkpoint=)")
    r.add_argument("--policy-param", action="append", default=[], metavar="NAME=VALUE",
                   help="keyword for the policy, e.g. done_coverage=0.8 (heuristic)")
    r.add_argument("--perception", default="default", help="perception component name")
    r.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="override a tree param")
    r.add_argument("--fold-setting", action="append", default=[], metavar="NAME=VALUE",
                   help="a fold setting (skills.instruction_fold.InstructionFoldParams field) over the instruction's "
                        "own params, e.g. long_fold_line_x_m=0.38")
    r.add_argument("--max-ticks", type=int, default=20000, help="stop an episode after this many ticks")
    r.add_argument("--no-reset", action="store_true", help="do not reset the scene before each episode")
    r.add_argument("--json", metavar="FILE", help="also write the metrics as JSON")
    r.add_argument("--quiet", action="store_true", help="no progress line")
    r.set_defaults(fn=cmd_run)

    v = sub.add_parser("validate", help="check tree files (and fold instructions) without running them",
                       description="Check every TREE (syntax, node types, ports, types, keys, includes); a fold "
                                   "instruction (trees/instructions/*.yaml, the authors' .json) is loaded and its "
                                   "fold settings checked.")
    v.add_argument("trees", nargs="+", metavar="TREE")
    v.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    v.set_defaults(fn=cmd_validate)

    s = sub.add_parser("show", help="print a tree", description="Print TREE as a unicode tree (or Graphviz dot).")
    s.add_argument("tree")
    s.add_argument("--dot", action="store_true", help="Graphviz dot source instead")
    s.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    s.set_defaults(fn=cmd_show)

    ls = sub.add_parser("list", help="list node types and components",
                        description="Every registered node type with its arguments/ports and docs.")
    ls.set_defaults(fn=cmd_list)

    x = sub.add_parser("export-xml", help="export to BehaviorTree.CPP XML (Groot2)",
                       description="Write TREE as BehaviorTree.CPP v4 XML (includes flattened).")
    x.add_argument("tree")
    x.add_argument("-o", "--output", help="file to write (default: stdout)")
    x.add_argument("--param", action="append", default=[], metavar="NAME=VALUE")
    x.set_defaults(fn=cmd_export)

    try:  # evaluation: python -m executive bench (executive/bench, the evaluation helper's package)
        from executive.bench.cli import add_parser as add_bench_parser
    except ImportError as e:
        log.debug("no bench subcommand: %s", e)
    else:
        add_bench_parser(sub)
    return p


def main(argv: list[str] | None = None) -> int:
    a = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.DEBUG if a.debug else logging.WARNING, format="%(levelname)s %(name)s: %(message)s")
    try:
        for mod in a.plugin:
            try:
                importlib.import_module(mod)
            except ImportError as e:
                raise ExecutiveError(f"--plugin {mod}: {e}") from None
        return a.fn(a)
    except BrokenPipeError:  # output piped into head & co.
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except ExecutiveError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    except Exception as e:  # world/skill/model errors carry their own messages
        from world.errors import WorldError

        if isinstance(e, (WorldError, OSError, ValueError)) and not a.debug:
            print(f"error: {type(e).__name__}: {e}", file=sys.stderr)
            return 1
        if a.debug:
            raise
        print(f"internal error: {type(e).__name__}: {e} (rerun with --debug for the traceback)", file=sys.stderr)
        return 3
