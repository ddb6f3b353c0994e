"""A fold line's own settings: an instruction line ``{start, end, params}`` folds with the instruction's settings and
its own on top (defaults < instruction < line < the user's explicit choice), in the skills' loop and the trees."""

from dataclasses import replace

import numpy as np
import pytest

from perception.errors import InstructionError
from perception.instructions import load_instruction, load_yaml_instruction
from skills.instruction_fold import instruction_params
from skills.params import BadParamsError

from test_instruction_params import BASE, _facade_registration, _write

LINES = BASE + """      - start: [100, 400]
        end: [900, 400]
        params:
          long_fold_edge_picks: [0.15, 0.85]
          fold: {approach_height_m: 0.03}
  - lines:
      - {start: [100, 400], end: [900, 400], params: {move_before_fold: true}}
"""


def test_a_line_may_carry_its_own_settings_over_the_instructions(tmp_path):
    inst = load_yaml_instruction(_write(tmp_path, LINES + "params:\n  move_before_fold: false\n"
                                        "  fold: {approach_height_step_m: 0.0}\n"))
    assert inst.alternatives[0].line_params == ({}, {"long_fold_edge_picks": [0.15, 0.85],
                                                      "fold": {"approach_height_m": 0.03}})
    assert inst.alternatives[0].line_param_lines[1]["long_fold_edge_picks"] == 10
    p = instruction_params(inst)
    first, half, other = p.for_line(0, 0), p.for_line(0, 1), p.for_line(1, 0)
    assert first.long_fold_edge_picks == () and first.move_before_fold is False  # the instruction's
    assert half.long_fold_edge_picks == (0.15, 0.85) and half.move_before_fold is False
    assert half.fold.approach_height_m == 0.03 and half.fold.approach_height_step_m == 0.0  # nested, key by key
    assert other.move_before_fold is True and other.long_fold_edge_picks == ()  # per alternative
    assert first.line_settings == half.line_settings == ()  # a line's settings are flat
    assert p.for_line(0, 7) == first  # a line without its own: the instruction's


def test_the_users_explicit_choice_wins_over_a_lines_own_settings(tmp_path):
    inst = load_yaml_instruction(_write(tmp_path, LINES))
    q = instruction_params(inst, {"long_fold_edge_picks": [], "fold": {"approach_height_m": 0.05}})
    assert q.for_line(0, 1).long_fold_edge_picks == () and q.for_line(0, 1).fold.approach_height_m == 0.05
    assert q.for_line(1, 0).move_before_fold is True  # what the user did not set stays the line's
    with pytest.raises(BadParamsError, match=r"--param.line_settings: is not a setting"):
        instruction_params(inst, {"line_settings": []}, where="--param")


@pytest.mark.parametrize("line_params, match", [
    ("{colour: red}", r"inst.yaml:8: alternatives\[0\].lines\[0\].params.colour: no such field"),
    ("{long_fold_edge_picks: [0.9, 0.1]}", r"inst.yaml:8: alternatives\[0\].lines\[0\].params.long_fold_edge_picks: "
                                           r"takes \[lo, hi\]"),
    ("{turn_before_fold: false}", r"inst.yaml:8: alternatives\[0\].lines\[0\].params.turn_before_fold: acts "
                                  r"before the first line, not per line"),
    ("[1, 2]", r"inst.yaml:8: alternatives\[0\].lines\[0\].params: expected a mapping of fold settings"),
])
def test_a_bad_line_setting_names_the_file_line_and_key(tmp_path, line_params, match):
    text = BASE.replace("      - [[516, 750], [516, 50]]\n",
                        f"      - start: [516, 750]\n        end: [516, 50]\n        params: {line_params}\n")
    with pytest.raises(InstructionError, match=match):
        instruction_params(load_yaml_instruction(_write(tmp_path, text)))


def test_only_line_mappings_of_our_yaml_take_settings(tmp_path):
    with pytest.raises(InstructionError, match=r"needs 'start' and 'end' \(and optionally params\), got keys "
                                                r"\['end', 'start', 'width'\]"):
        load_yaml_instruction(_write(tmp_path, BASE.replace("[[516, 750], [516, 50]]",
                                                            "{start: [516, 750], end: [516, 50], width: 2}")))
    assert load_instruction("shirt").alternatives[0].line_params == ()  # the authors' JSON: none


def test_the_tshirts_half_fold_holds_its_edge_and_its_side_folds_do_not():
    from perception.types import FoldLine
    from skills.fold_actions import fold_plan_params
    from test_skills_turn import rectangle_obs

    p = instruction_params(load_instruction("tshirt"))
    assert p.long_fold_edge_picks == ()  # not the instruction's: its half fold's own
    seg, obs = rectangle_obs(0.40, 0.0, 0.50, 0.30, np.pi / 2)
    across = FoldLine((20.0, 96.0), (236.0, 96.0))  # image row: a line across the robot (a long fold)
    for alt in (0, 1):
        kw = dict(long_fold_reach_only_unfit=False)
        assert fold_plan_params(obs, across, replace(p.for_line(alt, 2), **kw)).edge_picks == (0.15, 0.85)
        assert fold_plan_params(obs, across, replace(p.for_line(alt, 0), **kw)).edge_picks == ()


def test_the_facade_plans_each_line_with_its_own_settings():
    from perception.types import Alternative

    f, reg, seg, obs = _facade_registration({"fold": {"approach_height_step_m": 0.0}})
    own = ({"move_before_fold": False, "fold": {"approach_height_m": 0.03}},)
    reg.instruction.alternatives = (Alternative(tuple(reg.fold_lines), line_params=own,
                                                line_param_lines=({},)),)
    assert f.fold_settings(reg, index=0).move_before_fold is False and f.fold_settings(reg).move_before_fold
    with pytest.raises(ValueError, match=r"off for line 0 in instruction 'towel-test'"):
        f.move_for_folding_action(seg.mask, obs, reg, 0)
    a = f.fold_action(reg, 0, seg.mask, obs)
    assert a.details["skill_params"] == {"approach_height_step_m": 0.0, "approach_height_m": 0.03}


def test_the_skills_loops_line_folder_carries_each_lines_settings(tmp_path):
    """``InstructionFolder.line_folder(alternative, i)``, the folder ``run`` plans line i with, holds that line's own
    settings (run itself, on the simulated shirt: tests/test_skills_folding.py's slow loop test)."""
    from skills import instruction_fold as m

    inst = load_yaml_instruction(_write(tmp_path, LINES))
    folder = m.InstructionFolder(instruction_params(inst))
    assert folder.line_folder(0, 1).params.long_fold_edge_picks == (0.15, 0.85)
    assert folder.line_folder(0, 0).params == replace(folder.params, line_settings=())
