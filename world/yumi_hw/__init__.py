"""The real ABB YuMi backend: arms over EGM, controller and SmartGrippers over RWS (``abb-robot-client``),
recorded or live (PhoXi, optional ``harvesters``) camera frames. See docs/real_robot.md.

    from world.yumi_hw import make_yumi_world
    with make_yumi_world(config_path="my_yumi.yaml") as world:   # connect(); stops the arms on any exception
        world.robot.execute(checked_trajectory)
"""

from world.yumi_hw.calibration import PHOXI_CALIBRATION, Calibration, load_calibration
from world.yumi_hw.config import EXAMPLE_CONFIG, YumiConfig, load_config
from world.yumi_hw.errors import (CameraSourceError, ConfigError, ControllerError, EgmError, OptionalDependencyError,
                                  SceneResetUnsupportedError, YumiHwError)
from world.yumi_hw.world import YumiWorld, make_yumi_world

__all__ = [
    "EXAMPLE_CONFIG", "PHOXI_CALIBRATION", "Calibration", "CameraSourceError", "ConfigError", "ControllerError",
    "EgmError", "OptionalDependencyError", "SceneResetUnsupportedError", "YumiConfig", "YumiHwError", "YumiWorld",
    "load_calibration", "load_config", "make_yumi_world",
]
