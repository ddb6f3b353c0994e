"""Errors of the models package. Each carries its data; the message is built in ``__init__``."""

from __future__ import annotations


class ModelsError(Exception):
    """Base of every error raised by ``models``."""


class ConfigError(ModelsError, ValueError):
    """A bad network/training configuration: names the key to fix and the valid choices."""

    def __init__(self, key: str, value, valid: str):
        self.key, self.value, self.valid = key, value, valid
        super().__init__(f"config key {key!r}: invalid value {value!r}; {valid}")


class CheckpointError(ModelsError):
    """A checkpoint file that cannot be read (missing, truncated, not ours)."""

    def __init__(self, path, reason: str):
        self.path, self.reason = str(path), reason
        super().__init__(f"checkpoint {self.path}: {reason}")


class CheckpointMismatchError(CheckpointError):
    """A readable checkpoint that does not fit the requested network (config or tensor shapes)."""

    def __init__(self, path, what: str, expected, found):
        self.what, self.expected, self.found = what, expected, found
        super().__init__(path, f"mismatch in {what}: expected {expected!r}, found {found!r}")


class DatasetError(ModelsError):
    """A dataset directory or record that cannot be read; names the file (and line, where there is one)."""

    def __init__(self, path, reason: str, line: int | None = None):
        self.path, self.reason, self.line = str(path), reason, line
        where = f"{self.path}:{line}" if line is not None else self.path
        super().__init__(f"dataset {where}: {reason}")


class NoCandidateError(ModelsError):
    """The policy has no action to offer (e.g. every reachable map entry is zero)."""

    def __init__(self, primitive: str, reason: str):
        self.primitive, self.reason = primitive, reason
        super().__init__(f"no candidate for {primitive}: {reason}")
