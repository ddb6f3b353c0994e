"""Errors of the world package. Each carries its data; messages are built in ``__init__``."""

from __future__ import annotations


class WorldError(Exception):
    """Base of every error raised by ``world``."""


class UnknownNameError(WorldError, ValueError):
    """An unknown garment, backend or other named choice."""

    def __init__(self, kind: str, name: str, valid: list[str] | tuple[str, ...]):
        self.kind, self.name, self.valid = kind, name, tuple(valid)
        super().__init__(f"unknown {kind} {name!r}; valid choices: {', '.join(self.valid)}")


class InvalidParameterError(WorldError, ValueError):
    """A parameter outside its valid range."""

    def __init__(self, key: str, value, valid: str):
        self.key, self.value = key, value
        super().__init__(f"invalid {key}={value!r}: {valid}")


class ClothUnstableError(WorldError):
    """The cloth simulation blew up (non-finite values, nodes far outside the workspace, extreme strain)."""

    def __init__(self, reason: str, step: int | None = None):
        self.reason, self.step = reason, step
        where = f" at step {step}" if step is not None else ""
        super().__init__(f"cloth unstable{where}: {reason}")
