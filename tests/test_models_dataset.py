"""Our crash-safe action dataset (round trip, recovery) and the reader for the authors' SQLite + PNG layout."""

import json
import math
import os
import sqlite3

import cv2
import numpy as np
import pytest

import models.dataset as dsmod
from models.action import Action, PixelPose, Primitive
from models.authors import AuthorsDataset, full_to_net, net_to_full
from models.dataset import ActionDataset, ActionRecord, DatasetWriter
from models.errors import DatasetError
from models.trainset import is_train_episode, open_dataset

H, W = 48, 64


def _record(i: int, prim=Primitive.FLING, after=False) -> ActionRecord:
    rng = np.random.default_rng(i)
    gray = rng.integers(0, 255, (H, W), dtype=np.uint8)
    depth = rng.uniform(0.9, 1.2, (H, W)).astype(np.float32)
    depth[0, :5] = 0.0  # invalid pixels survive the round trip
    poses = () if prim == Primitive.DONE else ((10.0 + i, 20.0, 0.3), (50.0, 30.0 + i, 5.9))
    return ActionRecord(prim, poses, 0.4 * i if i % 2 else None, "self_supervised" if i % 2 else "annotated",
                        gray, depth, gray[::-1].copy() if after else None, depth[::-1].copy() if after else None,
                        episode_id=f"ep-{i}", extra={"seed": i})


def _same(a: ActionRecord, b: ActionRecord):
    assert (a.primitive, a.reward, a.provenance, a.episode_id, a.extra) == (b.primitive, b.reward, b.provenance,
                                                                           b.episode_id, b.extra)
    assert np.array_equal(a.before_gray, b.before_gray)
    np.testing.assert_allclose(a.before_depth_m, b.before_depth_m, atol=6e-5)
    np.testing.assert_allclose(np.asarray(a.poses).reshape(-1, 3), np.asarray(b.poses).reshape(-1, 3))
    assert (a.after_gray is None) == (b.after_gray is None)


def test_round_trip(tmp_path):
    w = DatasetWriter(tmp_path)
    recs = [_record(0), _record(1, Primitive.PICK_AND_PLACE, after=True), _record(2, Primitive.DONE)]
    assert [w.write(r) for r in recs] == ["000000", "000001", "000002"]
    ds = ActionDataset(tmp_path)
    assert len(ds) == 3
    for a, b in zip(recs, ds):
        _same(a, b)
    assert ds[1].after_depth_m.shape == (H, W)
    assert ds[0].image().shape == (H, W, 2) and ds[0].image()[0, 0, 1] == 0  # invalid depth = far = 0
    assert ds.manifest()["n_actions"] == 3


def test_record_from_action():
    a = Action(Primitive.FLING, PixelPose(10, 20, 5), PixelPose(30, 40, 0), 0.9)
    assert ActionRecord.poses_of(a) == ((10.0, 20.0, math.pi / 2), (30.0, 40.0, 0.0))


def test_crash_during_write_loses_only_the_action_in_flight(tmp_path, monkeypatch):
    w = DatasetWriter(tmp_path)
    w.write(_record(0))
    real_rename = os.rename
    monkeypatch.setattr(dsmod.os, "rename", lambda *a: (_ for _ in ()).throw(KeyboardInterrupt("power cut")))
    with pytest.raises(KeyboardInterrupt):
        w.write(_record(1))
    monkeypatch.setattr(dsmod.os, "rename", real_rename)
    assert list((tmp_path / "actions").glob(".tmp-*"))  # the half-written action is left behind...
    w2 = DatasetWriter(tmp_path)  # ...and cleaned up when collection resumes
    assert not list((tmp_path / "actions").glob(".tmp-*"))
    assert w2.write(_record(2)) == "000001"
    ds = ActionDataset(tmp_path)
    assert len(ds) == 2
    _same(ds[1], _record(2))


def test_crash_between_rename_and_index_append_is_recovered(tmp_path, monkeypatch):
    w = DatasetWriter(tmp_path)
    w.write(_record(0))
    monkeypatch.setattr(DatasetWriter, "_append_index", lambda *a: (_ for _ in ()).throw(SystemExit(1)))
    with pytest.raises(SystemExit):
        w.write(_record(1))
    monkeypatch.undo()
    assert len(ActionDataset(tmp_path)) == 1  # readers see only indexed actions
    w2 = DatasetWriter(tmp_path)
    assert w2.ids == ["000000", "000001"]
    assert w2.write(_record(3)) == "000002"
    assert len(ActionDataset(tmp_path)) == 3


def test_torn_index_line_is_dropped_and_bad_lines_name_the_line(tmp_path):
    w = DatasetWriter(tmp_path)
    w.write(_record(0))
    with open(tmp_path / "index.jsonl", "a") as f:
        f.write('{"id": "0000')  # crash mid-append; that action directory does not exist
    assert DatasetWriter(tmp_path).ids == ["000000"]
    (tmp_path / "index.jsonl").write_text('{"id": "000000"}\nnot json\n{"id": "000000"}\n')
    with pytest.raises(DatasetError, match=r"index.jsonl:2: bad index line"):
        ActionDataset(tmp_path)


def test_open_dataset_errors(tmp_path):
    with pytest.raises(DatasetError, match="neither index.jsonl"):
        open_dataset(tmp_path)
    with pytest.raises(DatasetError, match="not a directory"):
        open_dataset(tmp_path / "nope")


def test_reference_split_is_deterministic():
    ids = [f"2022-01-01-00-00-{i:02d}-000" for i in range(60)]
    share = np.mean([is_train_episode(i) for i in ids])
    assert 0.6 < share < 0.95 and is_train_episode(ids[0]) == is_train_episode(ids[0])


# ---- the authors' layout: <root>/<collection>.db + <root>/<collection>/<episode>/<action>-<scene>-<camera>.png

def _authors_fixture(root):
    """Three usable actions, one needing annotation, one 'move'. Each before frame has a bright square at a pose."""
    con = sqlite3.connect(root / "test.db")
    con.execute("CREATE TABLE actions (id INTEGER PRIMARY KEY, episode_id CHAR(20), action_id INT, data JSON)")
    rows = [
        ("2022-02-14-09-39-29-655", {"type": "fling", "reward": 0.857, "is_self_supervised": 1,
                                     "is_human_annotated": 0, "needs_annotation": 0,
                                     "poses": [{"x": 0.40, "y": 0.30, "theta": 0.5},
                                               {"x": 0.70, "y": 0.60, "theta": -2.0}]}),
        ("2022-01-05-10-14-10-154", {"type": "pick-and-hold", "is_human_annotated": 1, "needs_annotation": 0,
                                     "poses": [{"x": 0.5, "y": 0.5, "theta": 1.0}, {"x": 0.3, "y": 0.2, "theta": 0}]}),
        ("2022-02-04-16-05-11-145", {"type": "done", "is_human_annotated": 1, "needs_annotation": 0, "poses": []}),
        ("2022-02-04-16-05-11-146", {"type": "fling", "needs_annotation": 1, "poses": []}),
        ("2022-02-04-16-05-11-147", {"type": "move", "needs_annotation": 0, "poses": []}),
    ]
    for i, (ep, data) in enumerate(rows):
        con.execute("INSERT INTO actions (id, episode_id, action_id, data) VALUES (?, ?, 0, ?)",
                    (i + 1, ep, json.dumps(data)))
        d = root / "test" / ep
        d.mkdir(parents=True)
        color = np.full((772, 1032, 3), 30, np.uint8)
        depth = np.full((772, 1032, 3), 128, np.uint8)
        for p in data["poses"][:1]:
            x, y = int(p["x"] * 1032), int(p["y"] * 772)
            color[y - 20:y + 21, x - 20:x + 21] = 250
            depth[y - 20:y + 21, x - 20:x + 21] = 200
        for scene in ("before", "after"):
            cv2.imwrite(str(d / f"0-{scene}-color.png"), color)
            cv2.imwrite(str(d / f"0-{scene}-depth.png"), depth)
    con.commit()
    con.close()


def test_authors_reader(tmp_path):
    _authors_fixture(tmp_path)
    ds = open_dataset(tmp_path)
    assert isinstance(ds, AuthorsDataset) and len(ds) == 3  # needs_annotation and 'move' rows skipped
    fling, pnh, done = ds[0], ds[1], ds[2]
    assert (fling.primitive, fling.provenance, fling.reward) == (Primitive.FLING, "self_supervised", 0.857)
    assert (pnh.primitive, pnh.provenance) == (Primitive.PICK_AND_PLACE, "annotated")
    assert done.primitive == Primitive.DONE and done.poses == ()
    assert fling.before_gray.shape == (192, 256) and fling.after_gray is not None
    for rec in (fling, pnh):
        u, v, th = rec.poses[0]
        assert rec.before_gray[int(round(v)), int(round(u))] > 200  # the square sits under the pose
        assert rec.before_gray[5, 5] < 50
        assert rec.before_depth_m[int(round(v)), int(round(u))] == pytest.approx(1.25 - 0.4 * 200 / 255, abs=2e-3)
    assert fling.poses[1][2] == -2.0  # theta is kept in the image convention
    u, v = full_to_net(0.40, 0.30)
    assert net_to_full(u, v) == pytest.approx((0.40, 0.30))
    assert full_to_net(582.0 / 1032, 327.5 / 772) == pytest.approx((127.5, 95.5))  # crop centre -> view centre


def test_authors_reader_errors_name_the_file(tmp_path):
    _authors_fixture(tmp_path)
    os.remove(tmp_path / "test" / "2022-01-05-10-14-10-154" / "0-before-depth.png")
    ds = AuthorsDataset(tmp_path)
    with pytest.raises(DatasetError, match=r"2022-01-05-10-14-10-154/0-before-depth.png: missing image"):
        ds[1]
    with pytest.raises(DatasetError, match="no such database"):
        AuthorsDataset(tmp_path, collection="other")
