"""Experiment files (experiments/*.yaml): validated on load, expanded into cells (tree x garment x policy).

```yaml
name: paper
backend: sim                 # world backend for every cell (sim | mock)
episodes: 15                 # trials per cell (the paper's protocol)
seed: 0                      # trial i of EVERY cell uses seed + i: all cells start from the same scenes
horizon: 10                  # H, passed to each tree as param horizon
quick: {episodes: 2, garments: [towel, tshirt]}   # what --quick keeps
defaults: {checkpoint: models/bimama.pt}          # default cell keys
cells:
  - name: bimama-instruction        # default: policy/tree/garment
    method: BiMaMa-Net              # table labels
    approach: Instruction
    tree: trees/instruction_fold.yaml      # a path or a list of paths
    garment: tshirt                        # a name or a list
    policy: bimama                         # a name (executive --policy registry) or a list
    checkpoint: models/bimama.pt           # for network policies; missing file -> the cell is skipped
    instruction: tests/data/instructions/tshirt-sim.yaml   # or {garment: instruction}; '' = the garment's name
    params: {}                             # more tree params
    policy_params: {}                      # keyword arguments of the policy (as run's --policy-param NAME=VALUE)
    skill_params: {fold: {approach_height_step_m: 0.0}}   # fields of a primitive's params dataclass
    fold_settings: {long_fold_line_x_m: 0.38}   # InstructionFoldParams fields, over the instruction's own params
    table: true                            # a Table I row (false: curves only)
    paper: {smoothing_actions: [3.0, 0.4], duration_s: [108.7, 7.3], success: 0.93, cycle_s: [116.9, 7.9],
            fph: [30.8, 2.1]}
```
Every mistake raises :class:`BenchConfigError` with file:line, the key and the valid choices.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, field
from pathlib import Path

from executive.errors import ExecutiveError, TreeLoadError
from executive.yaml_lines import LDict, LList, load_yaml

TOP_KEYS = ("name", "doc", "backend", "episodes", "seed", "horizon", "quick", "defaults", "cells")
CELL_KEYS = ("name", "method", "approach", "tree", "garment", "policy", "checkpoint", "instruction", "judge_with",
             "params", "policy_params", "skill_params", "fold_settings", "table", "curves", "paper", "episodes")
PAPER_KEYS = ("smoothing_actions", "duration_s", "success", "cycle_s", "fph")


class BenchConfigError(ExecutiveError):
    def __init__(self, path: str, line: int | None, key: str, problem: str, valid: str = ""):
        self.path, self.line, self.key, self.problem, self.valid = str(path), line, key, problem, valid
        where = f"{self.path}:{line}" if line else self.path
        super().__init__(f"{where}: {key}: {problem}" + (f" (valid: {valid})" if valid else ""))


@dataclass(frozen=True)
class Cell:
    name: str
    tree: str
    garment: str
    policy: str
    method: str = ""
    approach: str = ""
    checkpoint: str = ""
    instruction: str = ""
    judge_with: str = ""  # instruction whose folded state the fold-success rule expects ('' = instruction)
    params: dict = field(default_factory=dict)
    table: bool = True
    curves: bool = True
    paper: dict = field(default_factory=dict)
    episodes: int = 15
    policy_params: dict = field(default_factory=dict)  # keyword arguments of the policy's factory
    skill_params: dict = field(default_factory=dict)  # primitive -> {field: value} of its params dataclass
    fold_settings: dict = field(default_factory=dict)  # InstructionFoldParams fields over the instruction's own


@dataclass(frozen=True)
class Experiment:
    name: str
    path: str
    backend: str
    seed: int
    horizon: int
    cells: tuple[Cell, ...]
    doc: str = ""

    def seeds(self, cell: Cell) -> list[int]:
        return [self.seed + i for i in range(cell.episodes)]


def _names(kind: str) -> tuple[str, ...]:
    from executive import components
    from executive.bench.policies import register_bench_policies

    register_bench_policies()
    return components.names(kind)


def _empty() -> LDict:
    d = LDict()
    d.line, d.key_lines = 0, {}
    return d


def check_instruction(tree_params: dict, garment: str, instruction: str, error, fold_settings=None) -> None:
    """A tree with an ``instruction`` param: the instruction its episodes on ``garment`` fold (the cell's, else the
    tree's param, else the garment's own) loads and its fold settings (then the cell's ``fold_settings``) are valid
    and not switched off by the tree (``executive.adapters.instruction_check.check_tree_instruction``); ``error(why)``
    builds the exception to raise."""
    if "instruction" not in tree_params:
        if fold_settings:
            raise error("fold_settings: this tree folds no instruction (it has no 'instruction' param)")
        return
    from executive.adapters.instruction_check import check_tree_instruction
    from perception.errors import InstructionError

    try:
        check_tree_instruction(garment, {**tree_params, **({"instruction": instruction} if instruction else {})},
                               fold_settings)
    except (InstructionError, ExecutiveError) as e:
        raise error(f"{garment}: {e}") from None


def check_skill_params(skill_params, error) -> None:
    """``skill_params`` must map primitive names to overrides of their params dataclasses
    (``skills.params.with_overrides``); ``error(why)`` builds the exception to raise."""
    from executive import components
    from skills.params import BadParamsError, with_overrides

    if not isinstance(skill_params, dict):
        raise error("expected a mapping primitive: {field: value}")
    prims = components.names("skill")
    for prim, over in skill_params.items():
        if prim not in prims:
            raise error(f"unknown primitive {prim!r} (valid: {', '.join(prims)})")
        try:
            with_overrides(components.resolve("skill", prim).params, over, prim)
        except BadParamsError as e:
            raise error(str(e)) from None


def _resolve_path(p: str, base: Path) -> str:
    if Path(p).exists() or not (base / p).exists():
        return p
    return str(base / p)


def load_experiment(path: str, quick: bool = False, episodes: int | None = None,
                    seed: int | None = None) -> Experiment:
    """Load, validate and expand ``path``; ``quick`` applies its ``quick:`` section (default 2 episodes, towel and
    t-shirt); ``episodes`` overrides the trials per cell, ``seed`` the first trial's seed."""
    from world.backends import backend_names
    from world.garments import garment_names

    p = Path(path)
    try:
        text = p.read_text()
    except OSError as e:
        raise BenchConfigError(path, None, "<file>", f"cannot read: {e.strerror}") from None
    try:
        raw = load_yaml(text, path)
    except TreeLoadError as e:
        raise BenchConfigError(path, e.line, "<yaml>", e.problem) from None
    if not isinstance(raw, LDict):
        raise BenchConfigError(path, 1, "<root>", "expected a mapping with 'cells:'")

    def err(d, key, problem, valid=""):
        line = d.line_of(key) if isinstance(d, (LDict, LList)) else None
        return BenchConfigError(path, line, key, problem, valid)

    def check_keys(d, allowed, what):
        if not isinstance(d, LDict):
            raise BenchConfigError(path, getattr(d, "line", None), what, "expected a mapping")
        for k in d:
            if k not in allowed:
                raise err(d, k, f"unknown key in {what}", ", ".join(allowed))

    def integer(d, key, default, lo=0):
        v = d.get(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < lo:
            raise err(d, key, f"expected an integer >= {lo}, got {v!r}")
        return v

    check_keys(raw, TOP_KEYS, "experiment")
    backend = raw.get("backend", "sim")
    if backend not in backend_names():
        raise err(raw, "backend", f"unknown backend {backend!r}", ", ".join(backend_names()))
    seed, horizon = integer(raw, "seed", 0) if seed is None else seed, integer(raw, "horizon", 10, 1)
    n_default = integer(raw, "episodes", 15, 1)
    q = raw.get("quick") or _empty()
    check_keys(q, ("episodes", "garments"), "quick")
    q_eps, q_garments = integer(q, "episodes", 2, 1), q.get("garments", ["towel", "tshirt"])
    defaults = raw.get("defaults") or _empty()
    check_keys(defaults, CELL_KEYS, "defaults")
    cells_raw = raw.get("cells")
    if not isinstance(cells_raw, LList) or not cells_raw:
        raise err(raw, "cells", "expected a non-empty list of cells")
    garments, policies, base = garment_names(), _names("policy"), p.parent
    cells, seen = [], set()
    for ci, c in enumerate(cells_raw):
        check_keys(c, CELL_KEYS, f"cells[{ci}]")
        c2 = LDict({**defaults, **c})
        c2.line, c2.key_lines = c.line, {**getattr(defaults, "key_lines", {}), **c.key_lines}
        for key in ("tree", "garment", "policy"):
            if key not in c2:
                raise err(c2, key, f"cells[{ci}] needs '{key}'")
        lists = {k: c2[k] if isinstance(c2[k], list) else [c2[k]] for k in ("tree", "garment", "policy")}
        for g in lists["garment"]:
            if g not in garments:
                raise err(c2, "garment", f"unknown garment {g!r}", ", ".join(garments))
        for pol in lists["policy"]:
            if pol not in policies:
                raise err(c2, "policy", f"unknown policy {pol!r}", ", ".join(policies))
        params = c2.get("params", {})
        if not isinstance(params, dict):
            raise err(c2, "params", "expected a mapping of tree params")
        policy_params = c2.get("policy_params", {})
        if not isinstance(policy_params, dict) or not all(isinstance(k, str) for k in policy_params):
            raise err(c2, "policy_params", "expected a mapping NAME: VALUE of the policy's keyword arguments")
        skill_params = c2.get("skill_params", {})
        check_skill_params(skill_params, lambda why: err(c2, "skill_params", why))
        fold_settings = c2.get("fold_settings", {}) or {}
        if not isinstance(fold_settings, dict):
            raise err(c2, "fold_settings", "expected a mapping of InstructionFoldParams fields")
        if "fold" in fold_settings:
            raise err(c2, "fold_settings", "the fold primitive's own settings go in skill_params: {fold: {...}}")
        from skills.instruction_fold import InstructionFoldParams
        from skills.params import BadParamsError, with_overrides

        try:
            with_overrides(InstructionFoldParams(), fold_settings, "fold_settings").validate()
        except BadParamsError as e:
            key = e.key if e.key.startswith("fold_settings") else f"fold_settings.{e.key}"
            raise err(c2, "fold_settings", f"{key}: {e.problem}") from None
        trees, tree_params = [], {}
        for t in lists["tree"]:
            tp = _resolve_path(str(t), base)
            if not Path(tp).exists():
                raise err(c2, "tree", f"no such tree file {t!r}")
            try:
                from executive.loader import load_tree

                tree_params[tp] = dict(load_tree(tp, {"horizon": horizon, **params}).params)
            except ExecutiveError as e:
                raise err(c2, "tree", f"tree {t} does not load: {e}") from None
            trees.append(tp)
        inst = c2.get("instruction", "")
        for key in ("instruction", "judge_with"):
            if not isinstance(c2.get(key, ""), (str, dict)):
                raise err(c2, key, "expected a name/path or a mapping garment -> name/path")
        paper = c2.get("paper", {})
        if not isinstance(paper, dict) or any(k not in PAPER_KEYS for k in paper):
            raise err(c2, "paper", "expected a mapping", ", ".join(PAPER_KEYS))
        n = integer(c2, "episodes", n_default, 1)
        for t, g, pol in itertools.product(trees, lists["garment"], lists["policy"]):
            if quick and g not in q_garments:
                continue
            name = str(c2.get("name", ""))
            parts = [str(v) for k, v in (("policy", pol), ("tree", Path(t).stem), ("garment", g))
                     if len(lists[k]) > 1 or not name]
            name = "-".join([name] * bool(name) + parts)
            if name in seen:
                raise err(c2, "name", f"duplicate cell name {name!r}")
            seen.add(name)
            ck = str(c2.get("checkpoint", "") or "")
            gi = inst.get(g, "") if isinstance(inst, dict) else inst
            jw = c2.get("judge_with", "")
            jw = jw.get(g, "") if isinstance(jw, dict) else jw
            check_instruction(tree_params[t], g, _resolve_path(str(gi), base) if gi else "",
                              lambda why: err(c2, "fold_settings" if "fold_settings" in why
                                              else "instruction" if gi else "tree", why), dict(fold_settings))
            cells.append(Cell(name, t, g, pol, str(c2.get("method", pol)), str(c2.get("approach", Path(t).stem)),
                              _resolve_path(ck, base) if ck else "", _resolve_path(str(gi), base) if gi else "",
                              _resolve_path(str(jw), base) if jw else "", dict(params), bool(c2.get("table", True)), bool(c2.get("curves", True)), dict(paper),
                              episodes if episodes else (q_eps if quick else n), dict(policy_params),
                              dict(skill_params), dict(fold_settings)))
    return Experiment(str(raw.get("name", p.stem)), str(p), backend, seed, horizon, tuple(cells),
                      str(raw.get("doc", "")))
