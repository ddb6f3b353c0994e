"""Motion primitives (one file each) on top of the motion layer (``skills.motion``).

``SKILLS`` maps each primitive's name to its class; ``make_skill(name)`` builds one with its default params.
See docs/skills.md.
"""

from __future__ import annotations

from skills.base import Skill, SkillContext
from skills.drag import Drag, DragAction, DragParams
from skills.errors import SkillError, SkillFailure, UnknownSkillError
from skills.fling import Fling, FlingAction, FlingParams
from skills.fling_to_fold import FlingToFold, FlingToFoldAction, FlingToFoldParams
from skills.fold import Fold, FoldAction, FoldParams
from skills.geometry import PlanarPose
from skills.home import Home, HomeAction, HomeParams
from skills.move import Move, MoveAction, MoveParams
from skills.pick_and_place import PickAndPlace, PickAndPlaceAction, PickAndPlaceParams
from skills.reset import Reset, ResetAction, ResetParams
from skills.two_second_fold import TwoSecondFold, TwoSecondFoldAction, TwoSecondFoldParams
from skills.types import MotionPlan, Reason, SkillResult

SKILLS: dict[str, type[Skill]] = {c.name: c for c in (
    Fling, FlingToFold, PickAndPlace, Drag, Fold, Move, TwoSecondFold, Reset, Home)}


def make_skill(name: str, params=None) -> Skill:
    if name not in SKILLS:
        raise UnknownSkillError(name, sorted(SKILLS))
    return SKILLS[name](params)


__all__ = [
    "SKILLS", "make_skill", "Skill", "SkillContext", "SkillResult", "MotionPlan", "Reason", "PlanarPose",
    "SkillError", "SkillFailure", "UnknownSkillError",
    "Fling", "FlingAction", "FlingParams", "FlingToFold", "FlingToFoldAction", "FlingToFoldParams",
    "PickAndPlace", "PickAndPlaceAction", "PickAndPlaceParams", "Drag", "DragAction", "DragParams",
    "Fold", "FoldAction", "FoldParams", "Move", "MoveAction", "MoveParams",
    "TwoSecondFold", "TwoSecondFoldAction", "TwoSecondFoldParams", "Reset", "ResetAction", "ResetParams",
    "Home", "HomeAction", "HomeParams",
]
