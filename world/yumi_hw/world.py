"""The YuMi hardware world: :class:`YumiRobot` + a camera, built from one config file."""

from __future__ import annotations

import logging
from pathlib import Path

from world.interfaces import Camera, World
from world.yumi_hw.calibration import PHOXI_CALIBRATION, load_calibration
from world.yumi_hw.camera import PhoXiCamera, RecordedCamera
from world.yumi_hw.config import YumiConfig, load_config
from world.yumi_hw.errors import ConfigError, SceneResetUnsupportedError
from world.yumi_hw.robot import YumiRobot

log = logging.getLogger(__name__)


class YumiWorld(World):
    """Robot + camera. Use as a context manager: leaving the block by an exception stops the arms first."""

    ground_truth = None

    def __init__(self, cfg: YumiConfig, robot: YumiRobot, camera: Camera):
        self.cfg, self.robot, self.camera = cfg, robot, camera

    def connect(self) -> None:
        self.robot.connect()
        try:
            self.camera.connect()
        except BaseException:
            self.robot.disconnect()
            raise

    def close(self) -> None:
        try:
            closer = getattr(self.camera, "close", None)
            if closer is not None:
                closer()
        finally:
            self.robot.disconnect()

    def reset_scene(self, seed: int) -> None:
        raise SceneResetUnsupportedError()

    def __enter__(self) -> "YumiWorld":
        self.connect()
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None and self.robot._connected and not self.robot.dry_run:
            self.robot.emergency_stop(f"{exc_type.__name__} left the world's context")
        self.close()


def make_camera(cfg: YumiConfig, clock) -> Camera:
    cal_path = cfg.resolve(cfg.camera.calibration)
    if not cal_path.is_file():
        raise ConfigError(cfg.source_path, "camera.calibration", f"no file {cal_path} (relative paths start at the "
                          f"config file's folder; the reference PhoXi calibration is {PHOXI_CALIBRATION})")
    calib = load_calibration(cal_path)
    if cfg.camera.source == "phoxi":
        return PhoXiCamera(cfg.camera.phoxi, calib, clock)
    if not cfg.camera.recorded_dir:
        raise ConfigError(cfg.source_path, "camera.recorded_dir", "needed for camera.source: recorded")
    return RecordedCamera(cfg.resolve(cfg.camera.recorded_dir), calib, clock, cfg.camera.loop)


def make_yumi_world(config_path: str | Path | None = None, *, config: YumiConfig | None = None) -> YumiWorld:
    """Build (not connect) the YuMi world from a config file (or an already loaded config)."""
    if (config_path is None) == (config is None):
        raise TypeError("make_yumi_world: give exactly one of config_path=... or config=...")
    cfg = config if config is not None else load_config(config_path)
    robot = YumiRobot(cfg)
    return YumiWorld(cfg, robot, make_camera(cfg, robot.now))
