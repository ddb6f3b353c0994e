"""The one place optional packages of the hardware backend are imported, each with an install hint."""

from __future__ import annotations

from world.yumi_hw.errors import OptionalDependencyError

HARVESTERS_PIN = "harvesters==1.4.3"
ABB_ROBOT_CLIENT_PIN = "abb-robot-client==0.4.0"


def import_abb_robot_client():
    """``(EGM, RWS)`` from abb-robot-client: the EGM (UDP/protobuf) and RWS (HTTP) clients of the backend."""
    try:
        from abb_robot_client.egm import EGM
        from abb_robot_client.rws import RWS
    except ImportError:
        raise OptionalDependencyError(
            "abb-robot-client", "the YuMi hardware backend (world.yumi_hw)",
            f'install it with `pip install "{ABB_ROBOT_CLIENT_PIN}"` (docs/real_robot.md)') from None
    return EGM, RWS


def import_harvester():
    """``harvesters.core.Harvester`` (GenICam/GenTL), for the live PhoXi camera."""
    try:
        from harvesters.core import Harvester
    except ImportError:
        raise OptionalDependencyError(
            "harvesters", "the live PhoXi camera (camera.source: phoxi)",
            f'install it with `pip install "{HARVESTERS_PIN}"`, install Photoneo PhoXi Control (it provides the '
            "GenTL producer .cti) and set camera.phoxi.cti_path; or use camera.source: recorded") from None
    return Harvester
