"""Errors of the YuMi hardware backend (``world.yumi_hw``). Each carries its data; messages are built in ``__init__``."""

from __future__ import annotations

from world.errors import WorldError


class YumiHwError(WorldError):
    """Base of every error raised by ``world.yumi_hw``."""


class ConfigError(YumiHwError, ValueError):
    """A bad value in the hardware configuration file: names the file, the line and the key to fix."""

    def __init__(self, path: str, key: str, problem: str, line: int | None = None):
        self.path, self.key, self.problem, self.line = str(path), key, problem, line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"{where}: key '{key}': {problem}")


class ControllerError(YumiHwError):
    """An RWS call to the robot controller failed or the controller is in a state we cannot work in."""

    def __init__(self, action: str, detail: str):
        self.action, self.detail = action, detail
        super().__init__(f"controller: {action}: {detail}")


class EgmError(YumiHwError):
    """EGM (the UDP joint stream) could not be set up or lost its peer."""

    def __init__(self, arm: str, detail: str):
        self.arm, self.detail = arm, detail
        super().__init__(f"EGM {arm} arm: {detail}")


class CameraSourceError(YumiHwError):
    """A recorded frame or the live camera could not deliver an image."""

    def __init__(self, source: str, detail: str):
        self.source, self.detail = source, detail
        super().__init__(f"camera {source}: {detail}")


class OptionalDependencyError(YumiHwError, ImportError):
    """An optional package (an extra) is needed for this feature and is not installed."""

    def __init__(self, package: str, feature: str, hint: str):
        self.package, self.feature, self.hint = package, feature, hint
        super().__init__(f"{feature} needs the optional package '{package}', which is not installed; {hint}")


class SceneResetUnsupportedError(YumiHwError, NotImplementedError):
    """The real robot cannot bring the garment into a new random state by itself."""

    def __init__(self):
        super().__init__("the real YuMi cannot reset the scene (reset_scene): crumple and place the garment by hand, "
                         "then continue the episode")
