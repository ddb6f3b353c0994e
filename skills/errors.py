"""Errors of the skills package. They carry data; messages are built in ``__init__``.

Inside a primitive, an expected failure is a :class:`SkillFailure` with a :class:`~skills.types.Reason`;
:meth:`skills.base.Skill.run` turns it into a failed :class:`~skills.types.SkillResult`, so nothing raises out of
a primitive for an expected failure.
"""

from __future__ import annotations

from skills.types import Reason


class SkillError(Exception):
    """Base of every error raised by ``skills``."""


class SkillFailure(SkillError):
    """An expected failure of a primitive (unreachable pose, IK failure, collision in the plan, lost grasp...)."""

    def __init__(self, reason: Reason, detail: str, **data):
        self.reason, self.detail, self.data = Reason(reason), detail, data
        super().__init__(f"{self.reason.value}: {detail}")


class UnknownSkillError(SkillError, ValueError):
    def __init__(self, name: str, valid):
        self.name, self.valid = name, tuple(valid)
        super().__init__(f"unknown primitive {name!r}; valid choices: {', '.join(self.valid)}")


class BadActionError(SkillError, TypeError):
    """A primitive got an action of the wrong type."""

    def __init__(self, skill: str, expected: type, got: object):
        self.skill, self.expected = skill, expected
        super().__init__(f"{skill} expects a {expected.__name__}, got {type(got).__name__}")
