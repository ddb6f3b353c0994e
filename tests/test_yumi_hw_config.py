"""YuMi hardware config, calibration, joint conversion and the world factory (no network)."""

from __future__ import annotations

import numpy as np
import pytest

from world.types import HOME_LEFT, PHOXI_FULL, PHOXI_T_WORLD_CAMERA, network_intrinsics
from world.yumi_hw import (EXAMPLE_CONFIG, PHOXI_CALIBRATION, ConfigError, SceneResetUnsupportedError,
                           load_calibration, load_config, make_yumi_world)
from world.yumi_hw.joints import abb_deg_to_phys, phys_to_abb_deg


def test_example_config_loads_with_safe_first_run_values():
    cfg = load_config(EXAMPLE_CONFIG)
    assert cfg.safety.dry_run and cfg.safety.speed_ratio == 0.1
    assert (cfg.egm.ports.left, cfg.egm.ports.right) == (6511, 6512)
    assert (cfg.grippers.hold_force_n, cfg.grippers.max_speed_mm_s) == (20.0, 25.0)
    assert cfg.resolve(cfg.camera.calibration) == PHOXI_CALIBRATION


@pytest.mark.parametrize("text, match", [
    ("type: yumi\ncontroller: {rws_url: http://x}\nsafety: {speed_ratio: 1.5}\n",
     r":3: key 'safety.speed_ratio': 1.5 is out of range: in \(0, 1\]"),
    ("type: yumi\ncontroller: {rws_url: http://x}\nsafety: {dry_run: true}\n",
     r"key 'safety.speed_ratio': missing \(required\)"),
    ("type: yumi\ncontroller:\n  rws_url: http://x\n  taks: [A]\nsafety: {speed_ratio: 0.1}\n",
     r":4: key 'controller.taks': unknown key; valid keys: rws_url, username, .*tasks"),
    ("type: yumi\ncontroller: {rws_url: http://x}\nsafety: {speed_ratio: 0.1}\negm:\n  watchdog_timeout_s: fast\n",
     r":5: key 'egm.watchdog_timeout_s': expected float, got 'fast'"),
    ("type: ur5\ncontroller: {rws_url: http://x}\nsafety: {speed_ratio: 0.1}\n", r"key 'type': 'ur5' .*must be 'yumi'"),
    ("type: yumi\ncontroller: {rws_url: http://x}\nsafety: {speed_ratio: 0.1}\ncamera: {source: kinect}\n",
     r"key 'camera.source': 'kinect' .*one of: recorded, phoxi"),
    ("type: yumi\ncontroller: [1, 2\n", r"key '<syntax>'"),
])
def test_bad_config_names_file_line_and_key(tmp_path, text, match):
    p = tmp_path / "bad.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=match) as e:
        load_config(p)
    assert str(p) in str(e.value)


def test_calibration_file_is_the_reference_phoxi_calibration(tmp_path):
    cal = load_calibration(PHOXI_CALIBRATION)
    assert np.array_equal(cal.T_world_camera, PHOXI_T_WORLD_CAMERA) and cal.full == PHOXI_FULL
    assert cal.network == network_intrinsics()
    bad = tmp_path / "cal.yaml"
    bad.write_text(PHOXI_CALIBRATION.read_text().replace("-0.999855", "-0.5"))
    with pytest.raises(ConfigError, match="key 'T_world_camera': rotation part is not a rotation"):
        load_calibration(bad)


def test_joint_order_and_units_round_trip():
    q = np.array(HOME_LEFT)
    robax, ext = phys_to_abb_deg(q)
    # ABB axes 1..6 = physical 1, 2, 4, 5, 6, 7; axis 7 (physical 3rd) goes as the external axis
    assert np.allclose(robax, np.rad2deg(q[[0, 1, 3, 4, 5, 6]])) and np.allclose(ext, np.rad2deg(q[2]))
    assert np.allclose(abb_deg_to_phys(robax, ext[0]), q)
    assert np.allclose(abb_deg_to_phys([1, 2, 3, 4, 5, 6], 7), np.deg2rad([1, 2, 7, 3, 4, 5, 6]))


def test_world_factory_builds_without_connecting_and_refuses_reset():
    world = make_yumi_world(config_path=EXAMPLE_CONFIG)  # nothing is contacted in construction
    assert world.robot.dry_run and world.ground_truth is None
    with pytest.raises(SceneResetUnsupportedError, match="by hand"):
        world.reset_scene(0)
    with pytest.raises(NotImplementedError):
        world.reset_scene(1)


def test_missing_calibration_file_names_the_config_key(tmp_path):
    p = tmp_path / "c.yaml"
    p.write_text("type: yumi\ncontroller: {rws_url: http://x}\nsafety: {speed_ratio: 0.1}\n"
                 "camera: {recorded_dir: /tmp, calibration: mine.yaml}\n")
    with pytest.raises(ConfigError, match=r"key 'camera.calibration': no file .*mine.yaml"):
        make_yumi_world(config_path=p)


def test_missing_abb_robot_client_gives_an_install_hint(monkeypatch):
    import sys
    from world.yumi_hw import OptionalDependencyError
    from world.yumi_hw._optional import import_abb_robot_client
    monkeypatch.setitem(sys.modules, "abb_robot_client.egm", None)
    with pytest.raises(OptionalDependencyError, match=r'pip install "abb-robot-client==0\.4\.0"'):
        import_abb_robot_client()
