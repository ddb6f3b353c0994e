"""One registry of world backends: ``make_world("mock" | "sim" | "yumi", **params) -> World`` (not connected).

Each backend registers a factory with :func:`register_backend`; factories import their package lazily, so asking for
the mock never imports PyBullet or the robot clients. The caller connects: ``world = make_world("sim",
garment="towel"); world.connect()``. Parameters go to the backend's own factory, which validates them:

- ``mock``: :func:`world.mock.make_mock_world` (``garment``, ``seed``, ``fk``, ``home_q``, MockParams fields)
- ``sim``: :func:`world.sim.make_sim_world` (``garment``, ``seed``, SimParams fields, ``garment_<spec field>``)
- ``yumi``: :func:`world.yumi_hw.make_yumi_world` (``config_path`` or ``config``; ``garment``/``seed`` ignored)
"""

from __future__ import annotations

import importlib
from typing import Callable

from world.errors import InvalidParameterError, UnknownNameError, WorldError
from world.interfaces import World

_BACKENDS: dict[str, Callable[..., World]] = {}


class BackendUnavailableError(WorldError):
    """A registered backend whose package cannot be imported (missing module or optional dependency)."""

    def __init__(self, name: str, module: str, cause: str, hint: str = ""):
        self.name, self.module, self.cause = name, module, cause
        super().__init__(f"world backend {name!r} is unavailable: importing {module} failed ({cause})"
                         + (f"; {hint}" if hint else ""))


def register_backend(name: str) -> Callable[[Callable[..., World]], Callable[..., World]]:
    """Decorator: register ``factory(**params) -> World`` under ``name`` (a later registration replaces it)."""

    def deco(factory: Callable[..., World]) -> Callable[..., World]:
        _BACKENDS[name] = factory
        return factory

    return deco


def backend_names() -> tuple[str, ...]:
    return tuple(sorted(_BACKENDS))


def make_world(backend: str, **params) -> World:
    """Build (not connect) the world ``backend``; unknown names raise UnknownNameError listing the valid ones."""
    factory = _BACKENDS.get(backend)
    if factory is None:
        raise UnknownNameError("world backend", backend, backend_names())
    return factory(**params)


def _import(name: str, module: str, attr: str, hint: str):
    try:
        return getattr(importlib.import_module(module), attr)
    except ImportError as e:  # ModuleNotFoundError included; an AttributeError is a bug and propagates
        raise BackendUnavailableError(name, module, f"{type(e).__name__}: {e}", hint) from e


@register_backend("mock")
def _mock(**params) -> World:
    return _import("mock", "world.mock", "make_mock_world", "")(**params)


@register_backend("sim")
def _sim(**params) -> World:
    params.setdefault("connect", False)
    return _import("sim", "world.sim", "make_sim_world", "install pybullet==3.2.7 (pyproject)")(**params)


@register_backend("yumi")
def _yumi(garment: str | None = None, seed: int | None = None, **params) -> World:
    """``garment`` and ``seed`` (what a CLI passes to every backend) mean nothing on hardware and are dropped."""
    if "config_path" not in params and "config" not in params:
        raise InvalidParameterError("config_path", None, "the yumi backend needs config_path=<yaml> "
                                    "(example: world/yumi_hw/yumi_example.yaml)")
    return _import("yumi", "world.yumi_hw", "make_yumi_world",
                   "the hardware backend needs its optional clients, see docs/real_robot.md")(**params)
