"""The PyBullet simulation backend: ``make_sim_world(garment="tshirt", seed=0, **params)``.

Keyword params are :class:`SimParams` fields (``dt_s``, ``self_collision``, ...) or garment spec overrides with a
``garment_`` prefix (``garment_elastic_stiffness=60``). Unknown keys raise InvalidParameterError naming the valid ones.
"""

from __future__ import annotations

from dataclasses import fields

from world.errors import InvalidParameterError
from world.garments import GarmentSpec, get_garment
from world.sim.params import SimParams
from world.sim.world import SimWorld

__all__ = ["SimParams", "SimWorld", "make_sim_world"]


def make_sim_world(garment: str = "tshirt", seed: int = 0, *, connect: bool = True, **params) -> SimWorld:
    """A SimWorld for ``garment`` (connected, garment flat unless ``connect=False``). Call ``reset_scene(seed)``
    for the paper's crumpled start."""
    sim_keys = set(SimParams.keys())
    garment_keys = {f"garment_{f.name}" for f in fields(GarmentSpec) if f.name not in ("name", "kind")}
    sim_kw, garment_kw = {}, {}
    for k, v in params.items():
        if k in sim_keys:
            sim_kw[k] = v
        elif k in garment_keys:
            garment_kw[k[len("garment_"):]] = v
        else:
            raise InvalidParameterError(k, v, "valid keys: " + ", ".join(sorted(sim_keys | garment_keys)))
    model = get_garment(garment, **garment_kw)
    world = SimWorld(model, SimParams(**sim_kw).validate(), seed)
    if connect:
        world.connect()
    return world
