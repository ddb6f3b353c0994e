"""The one place optional packages of the hardware backend are imported, each with an install hint."""

from __future__ import annotations

from world.yumi_hw.errors import OptionalDependencyError

HARVESTERS_PIN = "harvesters==1.4.3"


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
