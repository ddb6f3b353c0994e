"""Fold settings per instruction: a YAML instruction's ``params`` (fields of InstructionFoldParams, ``fold`` nested
for the fold primitive's FoldParams), where they apply and in which order: defaults < the instruction file < the
user's explicit choice (a command line's flags, an experiment cell's skill_params)."""

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from perception.errors import InstructionError
from perception.instructions import load_instruction, load_yaml_instruction
from skills.fold import FoldParams
from skills.instruction_fold import InstructionFoldParams, instruction_params
from skills.params import BadParamsError

from test_perception_instructions import GOOD as BASE  # a six-line instruction on the authors' towel template
from test_perception_instructions import _write as _write_bad


def _write(tmp_path, text, name="inst.yaml"):
    return _write_bad(tmp_path, text, name)


def test_params_are_kept_as_written_with_their_lines(tmp_path):
    p = _write(tmp_path, BASE + "params:\n  move_before_fold: false\n  fold:\n    approach_height_step_m: 0.0\n")
    inst = load_yaml_instruction(p)
    assert inst.params == {"move_before_fold": False, "fold": {"approach_height_step_m": 0.0}}
    assert inst.param_lines["move_before_fold"] == 8 and inst.param_lines["fold.approach_height_step_m"] == 10
    assert load_yaml_instruction(_write(tmp_path, BASE, "plain.yaml")).params == {}


def test_params_must_be_a_mapping(tmp_path):
    with pytest.raises(InstructionError, match=r"inst.yaml:7: params: expected a mapping of fold settings"):
        load_yaml_instruction(_write(tmp_path, BASE + "params: [1, 2]\n"))


def test_instruction_settings_apply_over_the_defaults_and_overrides_over_them(tmp_path):
    inst = load_yaml_instruction(_write(tmp_path, BASE + "params:\n  long_fold_line_x_m: 0.40\n"
                                        "  long_fold_edge_picks: [0.15, 0.85]\n"
                                        "  fold: {approach_height_step_m: 0.0}\n"))
    p = instruction_params(inst)
    assert p.long_fold_line_x_m == 0.40 and p.long_fold_edge_picks == (0.15, 0.85)
    assert p.fold.approach_height_step_m == 0.0 and p.fold.approach_height_m == FoldParams().approach_height_m
    assert p.move_before_fold is InstructionFoldParams().move_before_fold  # not named: the default
    q = instruction_params(inst, {"long_fold_line_x_m": 0.375, "fold": {"approach_height_m": 0.05}})
    assert q.long_fold_line_x_m == 0.375 and q.long_fold_edge_picks == (0.15, 0.85)  # the user's choice wins
    assert q.fold.approach_height_m == 0.05 and q.fold.approach_height_step_m == 0.0
    with pytest.raises(BadParamsError, match=r"override.bogus: no such field"):
        instruction_params(inst, {"bogus": 1})


@pytest.mark.parametrize("text, match", [
    ("params:\n  move_before_fold: false\n  colour: red\n",
     r"inst.yaml:9: params.colour: no such field of InstructionFoldParams; valid: .*move_before_fold"),
    ("params:\n  fold:\n    approach_height_step_m: high\n",
     r"inst.yaml:9: params.fold.approach_height_step_m: takes a number \(default 0.015\), got 'high'"),
    ("params:\n  fold:\n    bogus: 1\n", r"inst.yaml:9: params.fold.bogus: no such field of FoldParams"),
])
def test_a_bad_setting_names_the_file_line_and_key(tmp_path, text, match):
    inst = load_yaml_instruction(_write(tmp_path, BASE + text))
    with pytest.raises(InstructionError, match=match):
        instruction_params(inst)


def test_the_shipped_instructions_settings_load():
    """Every shipped instruction's settings are valid fields with values of the right kind."""
    for name in ("tshirt", "towel", "tshirt_unseen", "2s-tshirt"):
        assert isinstance(instruction_params(load_instruction(name)), InstructionFoldParams)
    assert instruction_params(SimpleNamespace(name="x")) == InstructionFoldParams()  # a duck-typed instruction


def test_fold_instruction_without_params_folds_with_the_instructions_own(monkeypatch):
    from skills import instruction_fold as m

    seen = []
    monkeypatch.setattr(m.InstructionFolder, "run", lambda self, ctx, instruction: seen.append(self.params))
    m.fold_instruction(None, "tshirt")
    m.fold_instruction(None, "tshirt", InstructionFoldParams())
    assert seen[0] == instruction_params(load_instruction("tshirt")) and seen[1] == InstructionFoldParams()


# ---- the tree's side: the facade and the skill adapter ---------------------------------------------------------

def _facade_registration(params: dict):
    from executive.adapters.perception import FacadeRegistration, PerceptionFacade
    from perception.camera import world_to_pixel
    from perception.types import FoldLine
    from test_skills_turn import rectangle_obs

    f = PerceptionFacade(None, garment="towel")
    seg, obs = rectangle_obs(0.45, 0.0, 0.50, 0.15, np.pi / 2)
    px = lambda x, y: tuple(map(float, world_to_pixel(np.array([[x, y, 0.0]]), obs.intrinsics,  # noqa: E731
                                                      obs.T_world_camera)[0]))
    inst = SimpleNamespace(name="towel-test", params=params, param_lines={}, source="towel-test.yaml")
    reg = FacadeRegistration(inst, None, 0, [FoldLine(px(0.45, 0.3), px(0.45, -0.3))])
    return f, reg, seg, obs


def test_a_fold_action_carries_its_instructions_fold_settings():
    f, reg, seg, obs = _facade_registration({"fold": {"approach_height_step_m": 0.0}})
    a = f.fold_action(reg, 0, seg.mask, obs)
    assert a.details["skill_params"] == {"approach_height_step_m": 0.0}
    assert all(alt.details["skill_params"] == {"approach_height_step_m": 0.0} for alt in a.alternatives)
    f, reg, seg, obs = _facade_registration({})
    assert "skill_params" not in f.fold_action(reg, 0, seg.mask, obs).details


def test_the_move_before_a_line_and_the_turn_follow_the_instruction():
    f, reg, seg, obs = _facade_registration({"move_before_fold": False})
    with pytest.raises(ValueError, match=r"off in instruction 'towel-test' \(params.move_before_fold: false\)"):
        f.move_for_folding_action(seg.mask, obs, reg)
    assert f.fold_settings(reg).move_before_fold is False
    assert f.fold_settings(None, "towel") == instruction_params(load_instruction("towel"))
    assert f.fold_settings(None, "no-such-instruction-anywhere") == InstructionFoldParams()


def test_the_turn_is_off_when_the_instruction_says_so(tmp_path):
    from executive.adapters.perception import PerceptionFacade
    from test_skills_turn import rectangle_obs

    towel = (Path(__file__).parents[1] / "trees" / "instructions" / "towel.yaml").read_text()
    p = tmp_path / "towel-noturn.yaml"
    p.write_text(towel + "params:\n  turn_before_fold: false\n")
    seg, obs = rectangle_obs(0.45, 0.0, 0.50, 0.30, 0.0)  # along x: deeper than the reach band, a turn is due
    f = PerceptionFacade(None, garment="towel")
    assert f.turn_for_folding_action(seg.mask, obs).details["turn_rad"] != 0.0
    with pytest.raises(ValueError, match=r"no turn: off in instruction .*params.turn_before_fold: false"):
        f.turn_for_folding_action(seg.mask, obs, instruction=str(p))


class _Skill:
    name, action_type = "fold", FoldParams  # anything with action_type and plan is wrapped

    def __init__(self, params):
        self.params, self.ran = params, []

    def plan(self, *a):
        pass

    def run(self, action, ctx):
        return self.params


def test_the_adapter_applies_the_actions_settings_under_the_users_explicit_ones():
    from executive.adapters.skills import SkillAdapter
    from executive.ports import Action

    user = {"approach_height_m": 0.05}
    skill = _Skill(FoldParams(approach_height_m=0.05))
    ad = SkillAdapter(skill, user)
    ad.typed_action = lambda a: a
    act = Action("fold", (0.4, 0.1, 0.0), None, 1.0,
                 details={"skill_params": {"approach_height_step_m": 0.0, "approach_height_m": 0.03}})
    used = ad.run(act, SimpleNamespace(motion=object()))
    assert used.approach_height_step_m == 0.0 and used.approach_height_m == 0.05  # the explicit value wins
    assert skill.params == FoldParams(approach_height_m=0.05)  # the shared skill is not changed
    assert ad.run(Action("fold", (0.4, 0.1, 0.0), None, 1.0), SimpleNamespace(motion=object())) is skill.params


def test_flat_folds_settings_are_the_instructions_under_its_flags():
    import benchmarks.flat_fold as ff  # the repository root is on the path (pyproject: pythonpath)

    own = instruction_params(load_instruction("tshirt"))
    assert ff.fold_settings("tshirt", {}, {}) == own
    s = ff.fold_settings("tshirt", {"move_before_fold": True}, {"approach_height_step_m": 0.03})
    assert s.move_before_fold is True and s.fold.approach_height_step_m == 0.03
    assert s.long_fold_band_x_m == own.long_fold_band_x_m
    with pytest.raises(SystemExit, match=r"error: --fold-param.bogus: no such field of FoldParams"):
        ff.fold_settings("tshirt", {}, {"bogus": 1})
    with pytest.raises(SystemExit, match=r"error: --param.move_before_fold: takes true or false"):
        ff.fold_settings("tshirt", {"move_before_fold": 3}, {})


# ---- checked before a run ----------------------------------------------------------------------------------------

def _towel_line(k: int) -> int:
    """The file line of line ``k`` (1-based) of what ``_towel_with`` appends to the shipped towel instruction."""
    return len((Path(__file__).parents[1] / "trees" / "instructions" / "towel.yaml").read_text().splitlines()) + k


def _towel_with(tmp_path, extra: str, name="towel-x.yaml"):
    p = tmp_path / name
    p.write_text((Path(__file__).parents[1] / "trees" / "instructions" / "towel.yaml").read_text() + extra)
    return p


def test_a_tree_refuses_a_bad_or_switched_off_setting_before_the_run(tmp_path):
    from executive.adapters.instruction_check import check_tree_instruction
    from executive.errors import ExecutiveError

    assert check_tree_instruction("towel", {"instruction": ""}).endswith("towel.yaml")
    bad = _towel_with(tmp_path, "params:\n  move_before_fold: maybe\n")
    with pytest.raises(InstructionError, match=r"towel-x.yaml:\d+: params.move_before_fold: takes true or false"):
        check_tree_instruction("towel", {"instruction": str(bad)})
    side = _towel_with(tmp_path, "params:\n  side_move_before_fold: true\n", "towel-side.yaml")
    with pytest.raises(ExecutiveError, match=r"towel-side.yaml: params.side_move_before_fold: True asks for a rule "
                                             r"this tree switches with its param side_move_before_fold \(false here\)"):
        check_tree_instruction("towel", {"instruction": str(side), "side_move_before_fold": False})
    check_tree_instruction("towel", {"instruction": str(side), "side_move_before_fold": True})


def test_run_and_bench_say_so_in_one_line_before_anything_runs(tmp_path):
    import subprocess
    import sys

    from executive.bench.experiment import BenchConfigError, load_experiment

    root = Path(__file__).parents[1]
    bad = _towel_with(tmp_path, "params:\n  fold: {approach_height_step_m: high}\n")
    r = subprocess.run([sys.executable, "-m", "executive", "run", "trees/instruction_fold.yaml", "--garment", "towel",
                        "--backend", "mock", "--param", f"instruction={bad}"], cwd=root, capture_output=True,
                       text=True, timeout=120)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert r.stderr.strip().splitlines()[-1].startswith(f"error: instruction: {bad}:")
    assert "params.fold.approach_height_step_m: takes a number" in r.stderr and "episode 0" not in r.stderr
    exp = tmp_path / "exp.yaml"
    exp.write_text(f"backend: mock\ncells:\n  - tree: trees/instruction_fold.yaml\n    garment: towel\n"
                   f"    policy: heuristic\n    instruction: {bad}\n")
    with pytest.raises(BenchConfigError, match=rf"exp.yaml:6: instruction: towel: .*towel-x.yaml:{_towel_line(2)}: "
                                               r"params.fold.approach_height_step_m"):
        load_experiment(str(exp))


# ---- an experiment cell's fold_settings: over the instruction's own ----------------------------------------------

CELL = "backend: mock\ncells:\n  - tree: {tree}\n    garment: tshirt\n    policy: heuristic\n    fold_settings: {fs}\n"


@pytest.mark.parametrize("tree, fs, match", [
    ("trees/instruction_fold.yaml", "{bogus: 1}", r"exp.yaml:6: fold_settings: fold_settings.bogus: no such field"),
    ("trees/instruction_fold.yaml", "{fold: {approach_height_m: 0.03}}",
     r"exp.yaml:6: fold_settings: the fold primitive's own settings go in skill_params"),
    ("trees/instruction_fold.yaml", "{side_move_before_fold: true}",
     r"exp.yaml:6: fold_settings: tshirt: fold_settings.side_move_before_fold: True asks for a rule this tree "
     r"switches with its param side_move_before_fold \(false here\)"),
    ("trees/smooth.yaml", "{long_fold_line_x_m: 0.38}", r"fold_settings: this tree folds no instruction"),
])
def test_a_cells_bad_fold_settings_are_one_line(tmp_path, tree, fs, match):
    from executive.bench.experiment import BenchConfigError, load_experiment

    exp = tmp_path / "exp.yaml"
    exp.write_text(CELL.format(tree=tree, fs=fs))
    with pytest.raises(BenchConfigError, match=match):
        load_experiment(str(exp))


def test_a_cells_fold_settings_reach_the_facade_over_the_instructions(tmp_path):
    from executive.adapters.perception import PerceptionFacade
    from executive.bench.experiment import load_experiment

    exp = tmp_path / "exp.yaml"
    tree = Path(__file__).parents[1] / "trees" / "instruction_fold.yaml"
    exp.write_text(CELL.format(tree=tree, fs="{long_fold_line_x_m: 0.38}"))
    cell = load_experiment(str(exp)).cells[0]
    assert cell.fold_settings == {"long_fold_line_x_m": 0.38}
    f = PerceptionFacade(None, garment="tshirt", fold_overrides=cell.fold_settings)
    s, own = f.fold_settings(None), instruction_params(load_instruction("tshirt"))
    assert s.long_fold_line_x_m == 0.38 and own.long_fold_line_x_m == 0.40  # the cell's wins ...
    assert s.long_fold_edge_picks == own.long_fold_edge_picks and s.move_before_fold is False  # ... the rest stays


@pytest.mark.parametrize("args, match", [
    (["trees/instruction_fold.yaml", "--fold-setting", "bogus=1"],
     r"^error: --fold-setting bogus: no such field of InstructionFoldParams"),
    (["trees/instruction_fold.yaml", "--fold-setting", "move_before_fold=3"],
     r"^error: --fold-setting move_before_fold: takes true or false"),
    (["trees/instruction_fold.yaml", "--fold-setting", "fold={approach_height_m: 0.03}"],
     r"^error: --fold-setting fold: the fold primitive's own settings come from the instruction file"),
    (["trees/instruction_fold.yaml", "--fold-setting", "side_move_before_fold=true"],
     r"^error: fold_settings.side_move_before_fold: True asks for a rule this tree switches"),
    (["trees/smooth.yaml", "--fold-setting", "long_fold_line_x_m=0.38"], r"^error: --fold-setting: smooth folds no"),
    (["trees/instruction_fold.yaml", "--fold-setting", "nonsense"], r"^error: --fold-setting expects NAME=VALUE"),
])
def test_run_checks_its_fold_settings_before_a_world_opens(args, match):
    import re
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "executive", "run", *args, "--backend", "mock", "--quiet"],
                       cwd=Path(__file__).parents[1], capture_output=True, text=True, timeout=120)
    assert r.returncode != 0 and "Traceback" not in r.stderr and "episode" not in r.stderr
    assert re.search(match, r.stderr.strip().splitlines()[-1]), r.stderr


@pytest.mark.parametrize("text, match", [
    ("params:\n  long_fold_band_x_m: [0.64, 0.15]\n",
     r"inst.yaml:8: params.long_fold_band_x_m: takes \[lo, hi\] with 0.0 <= lo < hi <= 1.0, got \[0.64, 0.15\]"),
    ("params:\n  long_fold_edge_picks: [0.15, 1.2]\n", r"inst.yaml:8: params.long_fold_edge_picks: takes \[lo, hi\]"),
    ("params:\n  turn_grasp_ratio: 0.9\n", r"inst.yaml:8: params.turn_grasp_ratio: takes a number in \[0.05, 0.5\]"),
])
def test_a_setting_out_of_range_names_the_file_line_and_key(tmp_path, text, match):
    with pytest.raises(InstructionError, match=match):
        instruction_params(load_yaml_instruction(_write(tmp_path, BASE + text)))


def test_an_override_out_of_range_names_where_it_came_from():
    assert InstructionFoldParams().validate() == InstructionFoldParams()
    with pytest.raises(BadParamsError, match=r"fold_settings.long_fold_band_x_m: takes \[lo, hi\]"):
        instruction_params(load_instruction("tshirt"), {"long_fold_band_x_m": [0.6, 0.6]}, where="fold_settings")
    assert instruction_params(load_instruction("tshirt"), {"long_fold_edge_picks": []}).long_fold_edge_picks == ()


def test_flat_fold_and_a_cell_refuse_a_range_error_in_one_line(tmp_path):
    import benchmarks.flat_fold as ff
    from executive.bench.experiment import BenchConfigError, load_experiment

    with pytest.raises(SystemExit, match=r"error: --param.long_fold_band_x_m: takes \[lo, hi\]"):
        ff.fold_settings("tshirt", {"long_fold_band_x_m": [0.7, 0.2]}, {})
    exp = tmp_path / "exp.yaml"
    exp.write_text(CELL.format(tree="trees/instruction_fold.yaml", fs="{long_fold_band_x_m: [0.7, 0.2]}"))
    with pytest.raises(BenchConfigError, match=r"exp.yaml:6: fold_settings: fold_settings.long_fold_band_x_m: takes"):
        load_experiment(str(exp))


def test_validate_checks_fold_instructions_and_their_settings(tmp_path):
    import subprocess
    import sys

    bad = _towel_with(tmp_path, "params:\n  long_fold_band_x_m: [0.6, 0.2]\n")
    r = subprocess.run([sys.executable, "-m", "executive", "validate", "trees/smooth.yaml",
                        "trees/instructions/tshirt.yaml", str(bad)], cwd=Path(__file__).parents[1],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "Traceback" not in r.stderr
    assert "ok  trees/smooth.yaml" in r.stdout
    assert "ok  trees/instructions/tshirt.yaml  (instruction 'tshirt': 2 alternative(s) of 3 lines" in r.stdout
    assert r.stderr.strip() == (f"{bad}:{_towel_line(2)}: params.long_fold_band_x_m: takes [lo, hi] with "
                                "0.0 <= lo < hi <= 1.0, got [0.6, 0.2]")
