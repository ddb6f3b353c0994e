"""``python -m world show``: writes a picture; bad input ends with a message and exit code 2."""

import subprocess
import sys

import cv2
import pytest

from world.__main__ import main


def test_show_writes_grey_depth_and_side_views(tmp_path, capsys):
    out = tmp_path / "scene.png"
    assert main(["show", "--garment", "towel", "--flat", "--param", "garment_grid=(12, 8)", "--out", str(out)]) == 0
    img = cv2.imread(str(out))
    assert img is not None and img.shape == (384 + 512, 1024, 3)
    assert "coverage" in capsys.readouterr().out


@pytest.mark.parametrize("args, msg", [
    (["--garment", "sock"], "valid choices: tshirt, tshirt_unseen, towel"),
    (["--param", "dt_s=0.01"], "sim.dt_s"),
    (["--param", "nope=1"], "valid keys:"),
])
def test_bad_input_exits_2_with_valid_choices(args, msg, tmp_path):
    r = subprocess.run([sys.executable, "-m", "world", "show", "--flat", "--out", str(tmp_path / "x.png"), *args],
                       capture_output=True, text=True)
    assert r.returncode == 2
    assert msg in r.stderr and "Traceback" not in r.stderr
