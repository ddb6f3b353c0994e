"""The backend registry, and the World contract checked on every backend that runs without hardware."""

import numpy as np
import pytest

from world import backends
from world.backends import BackendUnavailableError, backend_names, make_world, register_backend
from world.errors import UnknownNameError
from world.interfaces import World
from world.types import JointTrajectory

OFFLINE = {"mock": {"garment": "towel"}, "sim": {"garment": "towel"}}


def test_registry_lists_the_three_backends():
    assert {"mock", "sim", "yumi"} <= set(backend_names())


def test_unknown_backend_names_the_valid_ones():
    with pytest.raises(UnknownNameError, match=r"unknown world backend 'pybullet'; valid choices: .*mock, sim, yumi"):
        make_world("pybullet")


def test_unavailable_backend_gives_a_clear_error(monkeypatch):
    monkeypatch.setitem(backends._BACKENDS, "broken", None)

    @register_backend("broken")
    def _broken(**params):
        return backends._import("broken", "world.no_such_backend", "make", "pip install something")(**params)

    with pytest.raises(BackendUnavailableError, match=r"'broken' is unavailable: importing world.no_such_backend "
                                                      r"failed \(ModuleNotFoundError.*pip install something"):
        make_world("broken")


def test_mock_parameters_pass_through_and_are_checked():
    w = make_world("mock", garment="tshirt", seed=4, fling_gain=0.5)
    assert w.params.fling_gain == 0.5 and w.garment.model.spec.name == "tshirt"
    with pytest.raises(ValueError, match="valid mock keys"):
        make_world("mock", flingg=1)


def test_yumi_backend_builds_without_connecting():
    from world.yumi_hw import EXAMPLE_CONFIG

    w = make_world("yumi", config_path=EXAMPLE_CONFIG, garment="tshirt", seed=0)
    assert isinstance(w, World)
    with pytest.raises(ValueError, match="yumi backend needs config_path"):
        make_world("yumi", garment="tshirt", seed=0)
    with pytest.raises(NotImplementedError):
        w.reset_scene(0)


@pytest.fixture(params=sorted(OFFLINE))
def world(request):
    try:
        w = make_world(request.param, **OFFLINE[request.param])
    except BackendUnavailableError as e:
        pytest.skip(str(e))
    w.connect()
    yield w
    w.close()


def test_backend_refuses_unchecked_trajectories(world):
    q = world.robot.joint_positions()
    t0 = world.robot.now()
    res = world.robot.execute(JointTrajectory(np.array([0.0, 1.0]), np.stack([q, q]), np.zeros((2, 14))))
    assert (res.ok, res.reason) == (False, "refused")
    assert world.robot.now() == t0 and np.allclose(world.robot.joint_positions(), q)


def test_backend_runs_a_checked_hold_trajectory(world):
    q = world.robot.joint_positions()
    tr = JointTrajectory(np.linspace(0.0, 0.2, 11), np.tile(q, (11, 1)), np.zeros((11, 14)))
    tr = JointTrajectory(tr.t_s, tr.q, tr.qd, checked_fingerprint=tr.fingerprint())
    t0 = world.robot.now()
    res = world.robot.execute(tr)
    assert res.ok and world.robot.now() - t0 == pytest.approx(0.2, abs=0.02)


def test_backend_camera_yields_a_network_view_frame(world):
    obs = world.camera.capture()
    assert obs.gray.shape == (192, 256) and obs.gray.dtype == np.uint8
    assert obs.depth_m.shape == (192, 256) and obs.depth_m.dtype == np.float32
    assert obs.stamp_s == pytest.approx(world.robot.now())
    assert 0.01 < (obs.gray > 90).mean() < 0.6  # a bright garment on a dark mattress
