"""The component registry: names -> the real classes in models/, skills/ and perception/, imported lazily.

The executive never imports those packages at module level; ``resolve`` imports ``"module:Class"`` on first use
and builds it (``Class.from_world(world, **kw)`` when the class offers it, else ``Class(**kw)``). Tests and other
code can ``register(kind, name, factory)`` to override or add an entry. Kinds: ``policy``, ``skill``, ``perception``.
"""

from __future__ import annotations

import importlib
from typing import Any, Callable

from executive.errors import ComponentUnavailableError

TARGETS: dict[str, dict[str, str]] = {
    "policy": {
        "heuristic": "executive.adapters.heuristic:HeuristicPolicy",  # DEFAULT: image-only models.heuristic
        "bimama": "executive.adapters.policy:bimama_policy",  # models.policy.BiMaMaPolicy + --checkpoint
        "max_value_map": "executive.adapters.policy:max_value_map_policy",  # models.baselines.MaxValueMapPolicy
        "oracle": "executive.adapters.policy:OraclePolicy",  # GROUND TRUTH (sim/mock): data collection only
    },
    "skill": {
        "fling": "skills.fling:Fling",
        "pick_and_place": "skills.pick_and_place:PickAndPlace",
        "drag": "skills.drag:Drag",
        "fling_to_fold": "skills.fling_to_fold:FlingToFold",
        "move": "skills.move:Move",
        "fold": "skills.fold:Fold",
        "two_second_fold": "skills.two_second_fold:TwoSecondFold",
        "reset": "skills.reset:Reset",
        "home": "skills.home:Home",
    },
    "perception": {
        "default": "executive.adapters.perception:PerceptionFacade",
    },
    "backend": {},  # worlds come from world.backends.make_world unless a backend is registered here (tests)
    "motion": {
        "default": "executive.adapters.skills:motion_backend",  # skills.planning.make_motion_backend
    },
}
_FACTORIES: dict[tuple[str, str], Callable[..., Any]] = {}


def register(kind: str, name: str, factory: Callable[..., Any]) -> None:
    """Add or override ``name`` of ``kind``; ``factory(world=..., **kw)`` builds the component."""
    if kind not in TARGETS:
        raise ValueError(f"unknown component kind {kind!r}; valid: {', '.join(TARGETS)}")
    _FACTORIES[(kind, name)] = factory


def unregister(kind: str, name: str) -> None:
    _FACTORIES.pop((kind, name), None)


def names(kind: str) -> tuple[str, ...]:
    return tuple(sorted(set(TARGETS.get(kind, {})) | {n for k, n in _FACTORIES if k == kind}))


def resolve(kind: str, name: str, world: Any = None, **kw: Any) -> Any:
    """Build component ``name`` of ``kind``; raises :class:`ComponentUnavailableError` with the valid names."""
    if (kind, name) in _FACTORIES:
        try:
            return _FACTORIES[(kind, name)](world=world, **kw)
        except Exception as e:  # a factory's failure is a configuration problem, reported by name
            raise ComponentUnavailableError(kind, name, "registered factory", f"{type(e).__name__}: {e}") from e
    target = TARGETS.get(kind, {}).get(name)
    if target is None:
        raise ComponentUnavailableError(kind, name, None, "unknown name", names(kind))
    module_name, _, cls_name = target.partition(":")
    try:
        cls = getattr(importlib.import_module(module_name), cls_name)
    except (ImportError, AttributeError) as e:
        raise ComponentUnavailableError(kind, name, target, f"{type(e).__name__}: {e}") from e
    try:
        if not isinstance(cls, type):  # a factory function
            return cls(world, **kw)
        if hasattr(cls, "from_world"):
            return cls.from_world(world, **kw)
        return cls(**kw)
    except Exception as e:
        raise ComponentUnavailableError(kind, name, target, f"{type(e).__name__}: {e}") from e
