"""Cameras of the YuMi backend: the authors' recorded frames, and the live PhoXi path with a stand-in harvesters."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import cv2
import numpy as np
import pytest

from world.types import PHOXI_T_WORLD_CAMERA, network_intrinsics
from world.yumi_hw import CameraSourceError, OptionalDependencyError, load_calibration
from world.yumi_hw.camera import PhoXiCamera, RecordedCamera, decode_depth_image
from world.yumi_hw.config import PhoxiConfig

DATASET = Path(__file__).resolve().parent / "data" / "speedfolding"  # copies of the authors' frames
EPISODE = "2022-02-14-09-39-29-655"


def _one_frame_dir(tmp_path, name=EPISODE):
    for kind in ("color", "depth"):
        (tmp_path / f"{name}-before-{kind}.jpeg").write_bytes((DATASET / f"{name}-before-{kind}.jpeg").read_bytes())
    return tmp_path


def test_recorded_frame_becomes_a_network_observation(tmp_path):
    cam = RecordedCamera(_one_frame_dir(tmp_path), load_calibration(), clock=lambda: 12.5)
    cam.connect()
    obs = cam.capture()
    assert obs.gray.shape == (192, 256) and obs.gray.dtype == np.uint8
    assert obs.depth_m.shape == (192, 256) and obs.depth_m.dtype == np.float32
    assert obs.intrinsics == network_intrinsics() and np.array_equal(obs.T_world_camera, PHOXI_T_WORLD_CAMERA)
    assert obs.stamp_s == 12.5
    valid = obs.depth_m[obs.depth_m > 0]
    assert 0.5 < valid.size / obs.depth_m.size and 0.95 < np.median(valid) < 1.06  # mattress ~1 m below the camera
    # one network pixel by hand: crop (rows 0-655, cols 145-1019), decode d = 1.25 - 0.4 v / 255, average the block
    v = cv2.imread(str(tmp_path / f"{EPISODE}-before-depth.jpeg"), cv2.IMREAD_GRAYSCALE)
    r, c = 96, 128
    block = v[int(r * 656 / 192) + 1: int((r + 1) * 656 / 192), 145 + int(c * 875 / 256) + 1: 145 + int((c + 1) * 875 / 256)]
    assert np.all(block >= 3)
    assert abs(obs.depth_m[r, c] - np.mean(1.25 - 0.4 * block / 255.0)) < 0.002
    bright = cv2.imread(str(tmp_path / f"{EPISODE}-before-color.jpeg"), cv2.IMREAD_GRAYSCALE)[:656, 145:1020] > 90
    assert abs((obs.gray > 90).mean() - bright.mean()) < 0.01  # same garment area as the full-res crop
    with pytest.raises(CameraSourceError, match="all 1 recorded frames used"):
        cam.capture()


def test_recorded_camera_lists_the_dataset_in_order_and_loops(tmp_path):
    episodes = ("2022-02-14-09-39-29-655", "2021-12-29-14-36-38-653", "2022-02-04-15-00-19-830")
    dataset = tmp_path / "dataset"
    dataset.mkdir()
    for e in episodes:
        _one_frame_dir(dataset, e)
    cam = RecordedCamera(dataset, load_calibration())
    cam.connect()
    names = [c.name for c, _ in cam.pairs]
    assert len(names) == 3 and names == sorted(names) and all(n.endswith("-color.jpeg") for n in names)
    looping = RecordedCamera(_one_frame_dir(tmp_path), load_calibration(), loop=True)
    looping.connect()
    first, again = looping.capture(), looping.capture()
    assert np.array_equal(first.gray, again.gray)


def test_depth_decoding():
    v = np.array([[0, 2, 3, 255, 128]], dtype=np.uint8)
    d = decode_depth_image(v)
    assert d[0, 0] == 0 and d[0, 1] == 0  # invalid (0) and JPEG noise around it
    assert np.isclose(d[0, 3], 0.85) and np.isclose(d[0, 4], 1.25 - 0.4 * 128 / 255)


def test_missing_folder_and_missing_pairs(tmp_path):
    with pytest.raises(CameraSourceError, match="no <name>-color.jpeg"):
        RecordedCamera(tmp_path, load_calibration()).connect()
    with pytest.raises(CameraSourceError, match="not a folder"):
        RecordedCamera(tmp_path / "nope", load_calibration()).connect()


def test_live_phoxi_without_harvesters_gives_an_install_hint(monkeypatch):
    monkeypatch.setitem(sys.modules, "harvesters", None)
    monkeypatch.setitem(sys.modules, "harvesters.core", None)
    with pytest.raises(OptionalDependencyError, match=r'pip install "harvesters==1\.4\.3"'):
        PhoXiCamera(PhoxiConfig(cti_path="/x.cti"), load_calibration()).connect()


def test_live_phoxi_path_with_a_stand_in_harvesters(monkeypatch, tmp_path):
    """The GenTL buffer -> Observation path (texture gamma, depth mm -> m), with a stand-in for harvesters."""
    H, W = 772, 1032
    texture = np.full((H, W), 400.0, dtype=np.float32)
    texture[300:400, 400:600] = 1600.0
    depth_mm = np.full((H, W), 1000.0, dtype=np.float32)
    depth_mm[:, :300] = 0.0  # full-res cols < 300 = network cols < ~45 invalid
    calls = []

    class Comp:
        def __init__(self, a):
            self.data, self.height, self.width = a.ravel(), a.shape[0], a.shape[1]

    class Buffer:
        payload = types.SimpleNamespace(components=[Comp(texture), Comp(depth_mm)])

        def __enter__(self):
            return self

        def __exit__(self, *a):
            calls.append("released")

    class Acquirer:
        def start(self):
            calls.append("start")

        def fetch(self, timeout):
            calls.append(("fetch", timeout))
            return Buffer()

        def stop(self):
            calls.append("stop")

        def destroy(self):
            calls.append("destroy")

    class Harvester:
        def add_file(self, path):
            calls.append(("cti", path))

        def update(self):
            pass

        def create(self, key):
            calls.append(("create", key))
            return Acquirer()

        def reset(self):
            calls.append("reset")

    core = types.ModuleType("harvesters.core")
    core.Harvester = Harvester
    monkeypatch.setitem(sys.modules, "harvesters", types.ModuleType("harvesters"))
    monkeypatch.setitem(sys.modules, "harvesters.core", core)
    cti = tmp_path / "PhotoneoGenTL.cti"
    cti.write_bytes(b"")
    cam = PhoXiCamera(PhoxiConfig(cti_path=str(cti), fetch_timeout_s=2.0), load_calibration())
    cam.connect()
    obs = cam.capture()
    cam.close()
    assert ("create", {"serial_number": "1703005"}) in calls and ("fetch", 2.0) in calls and "released" in calls
    assert obs.gray.max() == 255 and abs(int(obs.gray[0, 200]) - round(255 * 0.25 ** (1 / 2.2))) <= 1
    assert np.allclose(obs.depth_m[:, 50:], 1.0) and np.all(obs.depth_m[:, :40] == 0)
