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


def test_another_instruction_is_checked_before_anything_runs_and_judged_by_its_own_target(tmp_path):
    from benchmarks.flat_fold import check_instruction
    from executive.bench.fold_success import fold_target

    missing = tmp_path / "nope.yaml"
    with pytest.raises(SystemExit, match=f"error: --instruction {missing}: .*nope.yaml"):
        check_instruction("tshirt", str(missing))
    # the shipped t-shirt lines with the half fold first: reflections across perpendicular lines commute, so the
    # folded target is the same, node for node (what the sixteenth session's fold-order comparison relied on)
    f = tmp_path / "tshirt_half_first.yaml"
    f.write_text("""name: tshirt_half_first
template: {garment: tshirt}
units: garment_m
alternatives:
  - name: half-first
    lines:
      - [[-0.40, 0.0], [0.40, 0.0]]
      - [[-0.11, -0.30], [-0.11, 0.35]]
      - [[0.11, 0.35], [0.11, -0.30]]
""")
    check_instruction("tshirt", str(f))
    mine, shipped = fold_target("tshirt", str(f)), fold_target("tshirt", "tshirt")
    assert np.allclose(mine.folded_xy[0], shipped.folded_xy[0], atol=1e-6)
    assert not np.allclose(mine.folded_xy[0], mine.flat_xy, atol=1e-3)  # it does fold
    check_instruction("tshirt", None)  # the garment's own: nothing to check
    half = tmp_path / "tshirt_half_only.yaml"
    sides = "      - [[-0.11, -0.30], [-0.11, 0.35]]\n      - [[0.11, 0.35], [0.11, -0.30]]\n"
    half.write_text(f.read_text().replace(sides, "").replace("tshirt_half_first", "tshirt_half_only"))
    only = fold_target("tshirt", str(half))  # the file's own target, not the garment's instruction
    assert not np.allclose(only.folded_xy[0], shipped.folded_xy[0], atol=1e-3)
    assert len(only.lines_px[0]) == 1


def test_a_saved_state_with_another_garments_node_count_is_one_line(tmp_path):
    f = tmp_path / "cell-seed3.npz"
    np.savez(f, nodes=np.ones((10, 3)), garment="towel", coverage=0.9)
    with pytest.raises(SystemExit, match=r"cell-seed3.npz: nodes of shape \(10, 3\), the towel has \(240, 3\)"):
        load_state(f, None)
    np.savez(f, nodes=np.ones((10, 3)), garment="sock")
    with pytest.raises(SystemExit, match="unknown garment 'sock'"):
        load_state(f, None)


def test_a_flat_pose_saved_as_a_state_lays_the_garment_there(tmp_path):
    from benchmarks.flat_fold import save_flat_state
    from executive.bench.episode import load_handover

    p = save_flat_state("towel", (0.44, 0.03, 0.0), tmp_path / "flat-seed3.npz")
    st = load_handover(p, check_nodes=True)  # the bench's --start-states reads it
    assert st["garment"] == "towel" and np.isnan(st["coverage"])
    xy = st["nodes"][:, :2]
    assert np.allclose(xy.mean(axis=0), (0.44, 0.03), atol=0.02)
    assert np.ptp(xy[:, 1]) == pytest.approx(0.50, abs=0.03)  # the towel's 0.50 m across the robot at yaw 0
    with np.load(p) as z:
        assert int(z["seed"]) == 3


def test_passes_are_split_by_how_much_of_the_start_stood_up():
    from benchmarks.flat_fold import FLAT_START_RAISED, passed_by_start

    rows = [{"raised_start": 0.0, "success": True}, {"raised_start": FLAT_START_RAISED, "success": False},
            {"raised_start": 0.05, "success": True}, {"raised_start": 0.03, "success": False},
            {"raised_start": 0.0, "error": "ClothUnstable: blew up"}]  # not judged: in neither count
    assert passed_by_start(rows) == {"flat": [1, 2], "raised": [1, 2]}
    assert passed_by_start(rows, flat_max=0.04) == {"flat": [1, 3], "raised": [1, 1]}


def test_per_line_medians_count_each_line_over_the_rows_that_folded_it():
    from benchmarks.flat_fold import per_line_medians

    rows = [{"line_kp": [(0.01, "a", 0.03), (0.05, "b", 0.06)]}, {"line_kp": [(0.03, "a", 0.02)]},
            {"line_kp": [(0.02, "c", 0.04), (0.07, "a", 0.05)]}]
    assert per_line_medians(rows, 0) == [0.02, 0.06]
    assert per_line_medians(rows, 2) == [0.03, 0.055]
    assert per_line_medians([], 0) == []


def test_repeated_starts_are_the_start_then_rigid_copies_a_hair_away():
    from benchmarks.flat_fold import repeated

    nodes = np.arange(12, dtype=float).reshape(4, 3)
    starts = [("pose", "towel", (0.44, 0.0, 0.05), None), ("state", "towel", None, nodes)]
    out = repeated(starts, 3, 0.0005, seed=1)
    assert [s[0] for s in out] == ["pose", "pose ~1", "pose ~2", "state", "state ~1", "state ~2"]
    assert out[0] == starts[0] and out[3][3] is nodes  # the start itself first, unchanged
    for copy in out[1:3]:
        assert np.hypot(copy[2][0] - 0.44, copy[2][1]) == pytest.approx(0.0005) and copy[2][2] == 0.05
    for copy in out[4:]:
        d = copy[3] - nodes
        assert np.allclose(d, d[0]) and d[0, 2] == 0.0 and np.hypot(*d[0, :2]) == pytest.approx(0.0005)
    assert repeated(starts, 3, 0.0005, seed=1)[1][2] == out[1][2]  # seeded
    assert repeated(starts, 1, 0.0005) == starts
