"""Errors of the executive package. Each carries its data; the message is built in ``__init__``."""

from __future__ import annotations


class ExecutiveError(Exception):
    """Base of every error raised by ``executive``."""


class TreeLoadError(ExecutiveError):
    """One defect in a tree file, located by file and line (1-based)."""

    def __init__(self, path: str, line: int | None, message: str, hint: str = ""):
        self.path, self.line, self.problem, self.hint = str(path), line, message, hint
        where = f"{self.path}:{line}" if line else self.path
        super().__init__(f"{where}: {message}" + (f" ({hint})" if hint else ""))


class TreeValidationError(ExecutiveError):
    """Every defect found in a tree before its first tick."""

    def __init__(self, errors: list[TreeLoadError]):
        self.errors = list(errors)
        n = len(self.errors)
        head = "" if n == 1 else f"{n} problems:\n"
        super().__init__(head + "\n".join(str(e) for e in self.errors))


class ComponentUnavailableError(ExecutiveError):
    """A policy, skill or perception component named by the registry cannot be imported or built."""

    def __init__(self, kind: str, name: str, target: str | None, reason: str, valid: tuple[str, ...] = ()):
        self.kind, self.name, self.target, self.reason, self.valid = kind, name, target, reason, tuple(valid)
        where = f" ({target})" if target else ""
        choices = f"; registered {kind}s: {', '.join(self.valid)}" if self.valid else ""
        super().__init__(f"{kind} {name!r}{where} is not available: {reason}{choices}")


class RecordingError(ExecutiveError):
    """The recording cannot be written (for example rerun-sdk missing)."""

    def __init__(self, path: str, reason: str):
        self.path, self.reason = path, reason
        super().__init__(f"cannot record to {path}: {reason}")
