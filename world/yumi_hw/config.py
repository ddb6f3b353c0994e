"""The hardware configuration: one typed YAML file, validated on load; errors name file, line and key.

Shipped example: ``world/yumi_hw/yumi_example.yaml`` (see docs/real_robot.md). Relative paths inside the file
(calibration, recorded frames) are resolved against the file's own folder.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass, field
from pathlib import Path

import yaml

from world.yumi_hw.errors import ConfigError

PACKAGE_DIR = Path(__file__).resolve().parent
EXAMPLE_CONFIG = PACKAGE_DIR / "yumi_example.yaml"
REQUIRED = dataclasses.MISSING


def _f(default=REQUIRED, check=None, why: str = ""):
    """A config field; ``check`` is (predicate, text of the valid range); ``why`` is the one-line reason."""
    kw = {} if default is REQUIRED else ({"default_factory": default} if callable(default) else {"default": default})
    return field(metadata={"check": check, "why": why}, **kw)


_POS = (lambda v: v > 0, "> 0")
_PORT = (lambda v: 0 <= v <= 65535, "0..65535 (0 = any free port, for tests)")
_RATIO = (lambda v: 0 < v <= 1, "in (0, 1]")


@dataclass(frozen=True)
class ArmPair:
    left: str
    right: str


@dataclass(frozen=True)
class PortPair:
    left: int = _f(6511, _PORT, "UDP port the controller's left-arm EGM device sends to")
    right: int = _f(6512, _PORT, "UDP port the controller's right-arm EGM device sends to")


@dataclass(frozen=True)
class ControllerConfig:
    rws_url: str = _f(why="http://<controller WAN address>[:port]; RobotStudio: http://127.0.0.1")
    username: str = _f("Default User", why="RWS user (RobotWare 6 default)")
    password: str = _f("robotics", why="RWS password (RobotWare 6 default)")
    http_timeout_s: float = _f(2.0, _POS, "every RWS call gives up after this; the package itself has no timeout")
    tasks: ArmPair = _f(lambda: ArmPair("T_ROB_L", "T_ROB_R"), why="RAPID motion tasks that host EGM and grippers")
    mechunits: ArmPair = _f(lambda: ArmPair("ROB_L", "ROB_R"), why="mechanical units for RWS joint reads")
    egm_start_signal: str = _f("EGM_START_JOINT", why="digital input whose rising edge starts EGM joint mode")
    egm_stop_signal: str = _f("EGM_STOP", why="digital input whose rising edge stops EGM")
    start_rapid: bool = _f(True, why="start the RAPID tasks on connect if they are not running")
    stop_rapid_on_close: bool = _f(True, why="stop RAPID when the backend closes (leaves the robot idle)")


@dataclass(frozen=True)
class EgmConfig:
    bind_host: str = _f("0.0.0.0", why="local address the EGM sockets listen on")
    ports: PortPair = _f(PortPair, why="one EGM channel (UDP port) per arm")
    period_s: float = _f(0.004, _POS, "EGM sample period of the controller (250 Hz)")
    watchdog_timeout_s: float = _f(0.1, _POS, "stop when an arm's feedback is missing this long")
    start_timeout_s: float = _f(3.0, _POS, "first feedback must arrive this soon after the start signal")
    max_feedback_lag_s: float = _f(0.2, _POS, "stop when the controller clock falls this far behind ours")
    max_tracking_error_rad: float = _f(0.2, _POS, "stop when measured and commanded joints differ more")
    settle_tolerance_rad: float = _f(0.0005, _POS, "end: arrived within this (Robot contract: 1e-3 rad)")
    settle_timeout_s: float = _f(1.0, _POS, "end of a trajectory: give the arms this long to arrive")
    send_speed_ref: bool = _f(True, why="send joint speeds as EGM speed references (feed-forward)")


@dataclass(frozen=True)
class GripperConfig:
    hold_force_n: float = _f(20.0, (lambda v: 0 < v <= 20, "in (0, 20] N"), "reference: SGSettings hold force")
    max_speed_mm_s: float = _f(25.0, (lambda v: 0 < v <= 25, "in (0, 25] mm/s"), "reference: SGSettings speed")
    physical_limit_mm: float = _f(25.0, (lambda v: 0 < v <= 25, "in (0, 25] mm"), "reference travel limit")
    open_position_mm: float = _f(25.0, (lambda v: 0 <= v <= 25, "in [0, 25] mm"), "opening = move to this")
    held_min_position_mm: float = _f(0.5, (lambda v: v >= 0, ">= 0"), "closed above this = something is held")
    settle_timeout_s: float = _f(3.0, _POS, "a gripper command must settle within this")
    settle_s: float = _f(0.2, _POS, "position unchanged this long = settled")
    poll_s: float = _f(0.05, _POS, "position polling period while settling")
    command_symbol: str = _f("TRobSG/command_input", why="RAPID num in each arm task: gripper command")
    target_symbol: str = _f("TRobSG/target_position_input", why="RAPID num: target position [mm]")
    settings_symbol: str = _f("TRobSG/settings", why="RAPID record [max_speed, hold_force, physical_limit]; '' = skip")
    run_signal: str = _f("RUN_SG_ROUTINE", why="digital input whose rising edge runs the gripper command")
    position_signals: ArmPair = _f(lambda: ArmPair("hand_ActualPosition_L", "hand_ActualPosition_R"),
                                   why="analog signals with the finger position")
    position_mm_per_unit: float = _f(0.1, _POS, "scale of the position signal (0.1 mm units)")
    initialize_on_connect: bool = _f(True, why="send the settings and an initialize command on connect")


@dataclass(frozen=True)
class PhoxiConfig:
    cti_path: str = _f("", why="GenTL producer (.cti) of the PhoXi driver")
    serial: str = _f("1703005", why="camera serial (the reference's camera)")
    texture_component: int = _f(0, (lambda v: v >= 0, ">= 0"), "index of the intensity image in the buffer")
    depth_component: int = _f(1, (lambda v: v >= 0, ">= 0"), "index of the depth map in the buffer")
    depth_m_per_unit: float = _f(0.001, _POS, "the driver gives depth in mm")
    fetch_timeout_s: float = _f(5.0, _POS, "one capture must arrive within this")


@dataclass(frozen=True)
class CameraConfig:
    source: str = _f("recorded", (lambda v: v in ("recorded", "phoxi"), "one of: recorded, phoxi"),
                     "recorded frames or the live PhoXi")
    calibration: str = _f("phoxi_calibration.yaml", why="T_world_camera + intrinsics file")
    recorded_dir: str = _f("", why="folder with <name>-color.jpeg / <name>-depth.jpeg pairs")
    loop: bool = _f(False, why="recorded: start again after the last frame")
    phoxi: PhoxiConfig = _f(PhoxiConfig, why="live camera settings")


@dataclass(frozen=True)
class SafetyConfig:
    speed_ratio: float = _f(check=_RATIO, why="REQUIRED: 1.0 = planned speed; use 0.1 for first runs")
    dry_run: bool = _f(False, why="connect and read state, move nothing")


@dataclass(frozen=True)
class YumiConfig:
    type: str = _f(check=(lambda v: v == "yumi", "must be 'yumi'"), why="backend type")
    controller: ControllerConfig = _f(why="RWS")
    safety: SafetyConfig = _f(why="speed ratio and dry run")
    egm: EgmConfig = _f(EgmConfig, why="joint streaming")
    grippers: GripperConfig = _f(GripperConfig, why="SmartGrippers")
    camera: CameraConfig = _f(CameraConfig, why="overhead RGB-D")
    source_path: str = field(default="", metadata={"internal": True})

    def resolve(self, relative: str) -> Path:
        """A path from the file, relative to the file's folder."""
        p = Path(relative).expanduser()
        return p if p.is_absolute() else Path(self.source_path).resolve().parent / p


def _lines(text: str) -> dict[tuple[str, ...], int]:
    """Key path -> 1-based line, from the YAML node tree."""
    out: dict[tuple[str, ...], int] = {}

    def walk(node, prefix):
        if isinstance(node, yaml.MappingNode):
            for k, v in node.value:
                key = prefix + (str(k.value),)
                out[key] = k.start_mark.line + 1
                walk(v, key)

    walk(yaml.compose(text), ())
    return out


def _build(cls, data, prefix: tuple[str, ...], ctx):
    path, lines = ctx
    name = ".".join(prefix) or "<top level>"
    if not isinstance(data, dict):
        raise ConfigError(path, name, f"expected a mapping, got {type(data).__name__}", lines.get(prefix))
    hints = typing.get_type_hints(cls)
    fields = {f.name: f for f in dataclasses.fields(cls) if not f.metadata.get("internal")}
    for k in data:
        if k not in fields:
            raise ConfigError(path, ".".join(prefix + (str(k),)), f"unknown key; valid keys: {', '.join(fields)}",
                              lines.get(prefix + (str(k),)))
    kwargs = {}
    for fname, f in fields.items():
        key = prefix + (fname,)
        if fname not in data:
            if f.default is REQUIRED and f.default_factory is REQUIRED:
                raise ConfigError(path, ".".join(key), f"missing (required): {f.metadata['why']}", lines.get(prefix))
            continue
        kwargs[fname] = _value(hints[fname], data[fname], key, ctx, f.metadata.get("check"))
    return cls(**kwargs)


def _value(tp, v, key, ctx, check):
    path, lines = ctx
    name, line = ".".join(key), ctx[1].get(key)
    if dataclasses.is_dataclass(tp):
        return _build(tp, v, key, ctx)
    if typing.get_origin(tp) is tuple:
        if not isinstance(v, list) or not all(isinstance(x, str) for x in v) or not v:
            raise ConfigError(path, name, "expected a non-empty list of strings", line)
        return tuple(v)
    ok = {float: isinstance(v, (int, float)) and not isinstance(v, bool), int: isinstance(v, int) and not
          isinstance(v, bool), bool: isinstance(v, bool), str: isinstance(v, str)}[tp]
    if not ok:
        raise ConfigError(path, name, f"expected {tp.__name__}, got {v!r}", line)
    v = tp(v)
    if check is not None and not check[0](v):
        raise ConfigError(path, name, f"{v!r} is out of range: {check[1]}", line)
    return v


def load_config(path: str | Path) -> YumiConfig:
    """Read and validate a hardware config file. Raises :class:`ConfigError` naming file, line and key."""
    path = Path(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise ConfigError(path, "<file>", f"cannot read: {e.strerror}") from None
    try:
        data = yaml.safe_load(text)
        lines = _lines(text)
    except yaml.YAMLError as e:
        mark = getattr(e, "problem_mark", None)
        raise ConfigError(path, "<syntax>", str(getattr(e, "problem", e)), mark.line + 1 if mark else None) from None
    cfg = _build(YumiConfig, data if data is not None else {}, (), (str(path), lines))
    return dataclasses.replace(cfg, source_path=str(path))
