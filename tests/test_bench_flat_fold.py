"""benchmarks/flat_fold.py: saved cloth states as starts (one-line errors naming the file)."""

import numpy as np
import pytest

from benchmarks.flat_fold import load_state  # the repository root is on the path (pyproject: pythonpath)


def test_a_saved_state_loads_as_a_start_and_bad_files_name_themselves(tmp_path):
    load = load_state
    f = tmp_path / "cell-seed7.npz"
    np.savez(f, nodes=np.ones((240, 3)), garment="towel", coverage=0.97)
    label, garment, pose, nodes = load(f, None)
    assert garment == "towel" and pose is None and nodes.shape == (240, 3) and "c0.97" in label
    with pytest.raises(SystemExit, match="a towel state, not tshirt"):
        load(f, "tshirt")
    bad = tmp_path / "bad.npz"
    bad.write_text("no")
    with pytest.raises(SystemExit, match=f"--states {bad}: not a saved cloth state"):
        load(bad, None)
    np.savez(tmp_path / "no_nodes.npz", garment="towel")
    with pytest.raises(SystemExit, match="no_nodes.npz: not a saved cloth state"):
        load(tmp_path / "no_nodes.npz", None)
