"""`python -m perception draw|info` on the authors' JPEGs and on a saved sim frame; clear errors."""

import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np

from perception.__main__ import main
from perception.frames import save_frame
from perception.instructions import load_instruction
from perception.synthetic import synthetic_frame, warp_params

SF = Path(__file__).parent / "data" / "speedfolding"
JPEG = SF / "2022-02-04-15-00-19-830-before-color.jpeg"


def test_draw_real_jpeg(tmp_path, capsys):
    out = tmp_path / "out.png"
    assert main(["draw", "--image", str(JPEG), "--instruction", "shirt", "--out", str(out)]) == 0
    img = cv2.imread(str(out))
    assert img.shape[1] == 768 and img.shape[0] > 576
    assert "wrote" in capsys.readouterr().out


def test_draw_and_info_sim_npz(tmp_path, capsys):
    shirt = load_instruction(SF / "shirt.json")
    A = warp_params(shirt, [0, 0, 0.3, np.log(0.9), np.log(0.9), 0.0], (120, 96))
    frame = tmp_path / "sim.npz"
    save_frame(frame, synthetic_frame(shirt, A, seed=0, arm_u=220, speckle=0.3))
    assert main(["draw", "--image", str(frame), "--instruction", str(SF / "shirt.json"),
                 "--out", str(tmp_path / "sim.png")]) == 0
    assert (tmp_path / "sim.png").exists()
    capsys.readouterr()
    assert main(["info", "--image", str(frame), "--instruction", "shirt"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["iou"] > 0.97 and 0.75 < info["coverage"] <= 0.85  # 0.9^2 of the flat area
    assert len(info["folds"]) == 3 and all(f["reason"] == "" for f in info["folds"])


def test_errors_exit_nonzero_without_traceback(tmp_path):
    r = subprocess.run([sys.executable, "-m", "perception", "draw", "--image", str(JPEG), "--instruction", "sock",
                        "--out", str(tmp_path / "x.png")], capture_output=True, text=True)
    assert r.returncode == 2 and "no such instruction; valid:" in r.stderr and "Traceback" not in r.stderr
    r = subprocess.run([sys.executable, "-m", "perception", "info", "--image", str(tmp_path / "none.jpeg")],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "no such file" in r.stderr and "Traceback" not in r.stderr
