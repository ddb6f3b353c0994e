"""Instruction loading: the authors' JSON, our YAML, and clear errors naming file, line and key."""

from pathlib import Path

import numpy as np
import pytest

from perception.errors import InstructionError
from perception.instructions import load_instruction, load_json_instruction, load_yaml_instruction
from perception.types import FoldLine
from world.garments import get_garment
from world.types import PHOXI_T_WORLD_CAMERA, network_intrinsics

DATA = Path(__file__).parent / "data"
SF = DATA / "speedfolding"


def test_authors_json_shirt_towel_2s():
    shirt = load_json_instruction(SF / "shirt.json")
    assert shirt.template.shape == (772, 1032) and len(shirt.alternatives) == 2
    a0, a1 = shirt.alternatives
    assert a0.lines[0] == FoldLine((380.0, 757.0), (380.0, 57.0)) and a1.lines[0] == FoldLine((629.0, 57.0),
                                                                                                (629.0, 757.0))
    assert a0.grasp_points == ((417.0, 394.0), (592.0, 394.0))
    ys, xs = np.nonzero(shirt.template)
    assert (xs.min(), xs.max(), ys.min(), ys.max()) == (194, 835, 120, 664)  # data README: raw pixels > 127
    towel = load_instruction(SF / "towel.json")
    assert len(towel.alternatives) == 4 and all(a.grasp_points is None for a in towel.alternatives)
    assert towel.alternatives[3].lines[0] == FoldLine((880.0, 386.0), (180.0, 386.0))
    assert len(load_instruction(SF / "2s.json").alternatives[0].lines) == 1
    # Coverage denominator: the flat shirt in network pixels (not cut by the view's bottom edge).
    assert 20500 < shirt.flat_area_net_px < 21500
    assert shirt.template_net().sum() < shirt.flat_area_net_px


def test_yaml_equals_json():
    y = load_yaml_instruction(DATA / "instructions" / "shirt.yaml")
    j = load_json_instruction(SF / "shirt.json")
    assert [a.lines for a in y.alternatives] == [a.lines for a in j.alternatives]
    assert [a.grasp_points for a in y.alternatives] == [a.grasp_points for a in j.alternatives]
    assert y.alternatives[1].name == "right-sleeve-first"
    assert np.array_equal(y.template, j.template) and np.allclose(y.T_net_template, j.T_net_template)


def test_yaml_normalized_units():
    t = load_instruction(DATA / "instructions" / "towel-normalized.yaml")
    ref = load_instruction(SF / "towel.json").alternatives[0].lines
    for a, b in zip(t.alternatives[0].lines, ref):
        assert np.allclose([a.start, a.end], [b.start, b.end], atol=1e-3)
    assert t.name == "towel-normalized"


def test_lookup_by_name_and_unknown_name():
    assert load_instruction("towel").name == "towel"
    with pytest.raises(InstructionError, match=r"no such instruction; valid: .*shirt.*towel"):
        load_instruction("sock")


def _write(tmp_path, text, name="bad.yaml"):
    (tmp_path / "t.png").write_bytes((SF / "towel-template.png").read_bytes())
    p = tmp_path / name
    p.write_text(text)
    return p


GOOD = """template:
  mask: t.png
  frame: full
alternatives:
  - lines:
      - [[516, 750], [516, 50]]
"""


@pytest.mark.parametrize("text, match", [
    (GOOD.replace("frame: full", "frame: camera"),
     r"bad.yaml:3: template.frame: unknown frame 'camera'; valid: full, net"),
    (GOOD + "colour: red\n", r"bad.yaml:7: colour: unknown key; valid: alternatives, name, params, template, units"),
    (GOOD.replace("[[516, 750], [516, 50]]", "[[516, 750], [516]]"),
     r"bad.yaml:6: alternatives\[0\].lines\[0\]\[1\]: expected a point \[x, y\] of two numbers"),
    (GOOD.replace("[[516, 750], [516, 50]]", "[[516, 750], [516, 750]]"),
     r"alternatives\[0\].lines\[0\]: start and end are the same point"),
    (GOOD.replace("mask: t.png", "mask: missing.png"), r"template.mask: template image .*missing.png is missing"),
    (GOOD.replace("frame: full", "frame: net"),
     r"template.mask: template t.png is 1032x772 but frame 'net' is 256x192"),
    (GOOD.replace("  - lines:\n      - [[516, 750], [516, 50]]\n", "  - folds: []\n"),
     r"bad.yaml:5: alternatives\[0\]: unknown keys \['folds'\]; valid: grasp_points, lines, name"),
    ("alternatives: []\n", r"missing key 'template'"),
    (GOOD.replace("alternatives:\n", "units: inch\nalternatives:\n"),
     r"units: unknown units 'inch'; valid: px, normalized"),
    (GOOD + "    grasp_points: 3\n", r"alternatives\[0\].grasp_points: expected a list of points or null"),
    ("template: [\n", r"cannot read YAML"),
])
def test_yaml_errors_name_file_line_key(tmp_path, text, match):
    with pytest.raises(InstructionError, match=match):
        load_yaml_instruction(_write(tmp_path, text))


def test_json_errors(tmp_path):
    p = tmp_path / "towel.json"
    p.write_text('{"lines": []}')
    with pytest.raises(InstructionError, match=r"towel.json: instructions: missing top-level key 'instructions'"):
        load_json_instruction(p)
    p.write_text('{"instructions": [{"folding-lines": [[[1, 2], [3, 4]]]}]}')
    with pytest.raises(InstructionError, match=r"template: template image .*towel-template.png is missing"):
        load_json_instruction(p)


def test_yaml_sim_garment_template_in_garment_metres():
    ins = load_instruction(DATA / "instructions" / "tshirt-sim.yaml")
    assert ins.template.shape == (192, 256) and np.allclose(ins.T_net_template, np.eye(3))
    line = ins.alternatives[0].lines[0]  # x = -0.11 m, travelling to the collar = image up, left of the centre
    assert line.end[1] < line.start[1] and line.start[0] < 128
    flat = get_garment("tshirt").template_mask(network_intrinsics(), PHOXI_T_WORLD_CAMERA)
    assert abs(ins.flat_area_net_px - flat.sum()) < 50


@pytest.mark.parametrize("text, match", [
    ("template: {garment: sock}\nalternatives: [{lines: [[[0, 0], [1, 1]]]}]\n",
     r"bad.yaml:1: template.garment: unknown garment 'sock'; valid: tshirt"),
    ("template: {garment: towel, frame: full}\nalternatives: [{lines: [[[0, 0], [1, 1]]]}]\n",
     r"template.frame: a garment template is rendered in the network view"),
    ("template: {mask: t.png}\nunits: garment_m\nalternatives: [{lines: [[[0, 0], [1, 1]]]}]\n",
     r"units: garment_m needs template.garment"),
    ("template: {mask: t.png, garment: towel}\nalternatives: [{lines: [[[0, 0], [1, 1]]]}]\n",
     r"template: expected a mapping with exactly one of 'mask'"),
])
def test_yaml_garment_template_errors(tmp_path, text, match):
    with pytest.raises(InstructionError, match=match):
        load_yaml_instruction(_write(tmp_path, text))
