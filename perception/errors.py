"""Errors of the perception package. Each carries its data; messages are built in ``__init__``."""

from __future__ import annotations


class PerceptionError(Exception):
    """Base of every error raised by ``perception``."""


class InstructionError(PerceptionError, ValueError):
    """A fold-instruction file that cannot be used: names the file, the key path and what is valid."""

    def __init__(self, path, key: str, problem: str, valid: str = ""):
        self.path, self.key, self.problem, self.valid = str(path), key, problem, valid
        hint = f"; valid: {valid}" if valid else ""
        super().__init__(f"{self.path}: {key}: {problem}{hint}")


class ImageError(PerceptionError, ValueError):
    """An image of the wrong shape/type, or a file that cannot be read."""

    def __init__(self, what: str, problem: str):
        self.what, self.problem = what, problem
        super().__init__(f"{what}: {problem}")
