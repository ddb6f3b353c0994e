"""Overriding a primitive's frozen params dataclass from plain data (an experiment file's ``skill_params``).

``with_overrides(FoldParams(), {"approach_height_step_m": 0.0, "grasp": {"push_in_m": 0.02}}, "fold")`` returns a
new params object; nested dataclass fields take a mapping, tuple fields a list. Every mistake -- an unknown field,
a value of the wrong kind -- raises :class:`BadParamsError` naming the dotted key and what would be valid.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from typing import Any

from skills.errors import SkillError


class BadParamsError(SkillError, ValueError):
    def __init__(self, key: str, problem: str):
        self.key, self.problem = key, problem
        super().__init__(f"{key}: {problem}")


def _kind(v: Any) -> str:
    """What a value is, for the override check ('' when anything goes: a None default)."""
    if isinstance(v, bool):
        return "true or false"
    if isinstance(v, int):
        return "an integer"
    if isinstance(v, float):
        return "a number"
    if isinstance(v, (tuple, list)):
        return "a list"
    if isinstance(v, str):
        return "a string"
    return ""


def check_zone(path: str, value: Any) -> None:
    """A ``*zone_m`` field's value: a blend radius in metres, >= 0 and finite (BadParamsError naming ``path``)."""
    if isinstance(value, bool) or not (isinstance(value, (int, float)) and 0 <= value < float("inf")):
        raise BadParamsError(path, f"a blend radius takes a distance >= 0 in metres (0: stop at every waypoint), "
                                   f"got {value!r}")


def with_overrides(params: Any, overrides: Mapping, where: str) -> Any:
    """``params`` (a dataclass instance) with the fields in ``overrides`` replaced; ``where`` names it in errors."""
    if not dataclasses.is_dataclass(params):
        raise BadParamsError(where, f"{type(params).__name__} has no fields to override")
    if not isinstance(overrides, Mapping):
        raise BadParamsError(where, f"expected a mapping of {type(params).__name__} fields, got {overrides!r}")
    names = {f.name for f in dataclasses.fields(params)}
    kw = {}
    for key, value in overrides.items():
        path = f"{where}.{key}"
        if key not in names:
            raise BadParamsError(path, f"no such field of {type(params).__name__}; valid: {', '.join(sorted(names))}")
        default = getattr(params, key)
        if dataclasses.is_dataclass(default):
            kw[key] = with_overrides(default, value, path)
            continue
        expected, got = _kind(default), _kind(value)
        if value is not None and expected and got != expected and not (expected, got) == ("a number", "an integer"):
            raise BadParamsError(path, f"takes {expected} (default {default!r}), got {value!r}")
        if default is None and value is not None and not got:
            raise BadParamsError(path, f"takes a number, a list, a string or true/false, got {value!r}")
        if key.endswith("zone_m"):
            check_zone(path, value)
        kw[key] = tuple(value) if isinstance(value, list) else value
    return dataclasses.replace(params, **kw)
