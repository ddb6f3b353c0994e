"""The executive's ports: what it needs from policies, skills and perception, and the episode context.

Everything here is structural (``typing.Protocol``): ``models/`` and ``skills/`` must not import ``executive``
(ARCHITECTURE.md), so a policy may return *any* object with the attributes of :class:`ActionLike` and a skill *any*
object with those of :class:`SkillResultLike`; :func:`as_skill_result` normalises it. :class:`Action` and
:class:`SkillResult` are the concrete types the executive itself builds (and that tests use).
"""

from __future__ import annotations

import threading
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Iterator, Mapping, Protocol, runtime_checkable

import numpy as np

if TYPE_CHECKING:
    from executive.metrics import EpisodeMetrics
    from executive.recording import Recorder
    from world.interfaces import World
    from world.types import Observation

# Primitive names: the learned ones, the heuristic ones, and the scene-level ones.
PRIMITIVES = ("fling", "pick_and_place", "drag", "fling_to_fold", "move", "fold", "two_second_fold",
              "reset", "home")
SMOOTHED = "sufficiently_smoothed"  # the policy's "done" answer (the primitive classifier's argmax)
# Skill outcomes (SkillResult.status).
OK, GRASP_FAILED, UNREACHABLE, COLLISION, CLOTH_UNSTABLE, CANCELLED, ERROR = (
    "ok", "grasp_failed", "unreachable", "collision", "cloth_unstable", "cancelled", "error")
OUTCOMES = (OK, GRASP_FAILED, UNREACHABLE, COLLISION, CLOTH_UNSTABLE, CANCELLED, ERROR)


@runtime_checkable
class ActionLike(Protocol):
    """What a policy returns: at least ``primitive`` (str or str enum) and ``score``; the skill that runs it
    reads the poses (``pose_1``/``pose_2`` or whatever its action type needs). Optional ``alternatives``: the
    next-best candidates, best first."""

    primitive: Any
    score: float


@dataclass(frozen=True)
class Action:
    """A chosen primitive with its two planar grasp poses.

    ``alternatives`` are the next-best candidates, best first (the tree tries them on IK/collision failures);
    ``pixel_poses`` ((u, v, rotation_index) x 2, network image) and ``value_maps`` ((C, H, W) float) are for the
    recording only.
    """

    primitive: str
    pose_1: tuple[float, float, float] | None = None
    pose_2: tuple[float, float, float] | None = None
    score: float = 0.0
    pixel_poses: tuple | None = None
    value_maps: np.ndarray | None = None
    alternatives: tuple = ()
    details: dict = field(default_factory=dict)


@runtime_checkable
class SkillResultLike(Protocol):
    status: str


@dataclass(frozen=True)
class SkillResult:
    """What one primitive run reports. Times are robot time (the world's clock)."""

    status: str  # one of OUTCOMES
    reason: str = ""
    holding: tuple[bool, bool] = (False, False)  # (left, right) at the end
    phase_times_s: dict = field(default_factory=dict)  # phase name -> robot seconds
    trajectories: tuple = ()  # world.types.JointTrajectory or (N, 3) TCP polylines, for the recording
    details: dict = field(default_factory=dict)
    primitive: str = ""  # set by the executive: the primitive that produced this result

    @property
    def ok(self) -> bool:
        return self.status == OK

    @property
    def robot_time_s(self) -> float:
        return float(sum(self.phase_times_s.values()))


_REASON_TO_STATUS = {"": OK, "ik_failed": UNREACHABLE, "unreachable": UNREACHABLE, "collision": COLLISION,
                     "grasp_failed": GRASP_FAILED, "cloth_unstable": CLOTH_UNSTABLE, "cancelled": CANCELLED}


def as_skill_result(obj: Any) -> SkillResult:
    """Normalise a skill's result into :class:`SkillResult`.

    Accepts this module's SkillResult, ``skills.types.SkillResult`` (``ok``, ``reason`` enum, ``message``,
    ``phase_s``, ``holding`` dict, ``plan``), any object with ``.status`` in :data:`OUTCOMES`, or a bool.
    """
    if isinstance(obj, SkillResult):
        return obj
    if hasattr(obj, "ok") and hasattr(obj, "phase_s"):  # skills.types.SkillResult
        reason = str(getattr(getattr(obj, "reason", ""), "value", getattr(obj, "reason", "")) or "")
        status = OK if obj.ok else _REASON_TO_STATUS.get(reason, ERROR)
        holding = getattr(obj, "holding", {}) or {}
        plan = getattr(obj, "plan", None)
        trajs = tuple(s.traj for s in getattr(plan, "trajectories", ())) if plan is not None else ()
        return SkillResult(status, " ".join(x for x in (reason, str(getattr(obj, "message", ""))) if x),
                           (bool(holding.get("left", False)), bool(holding.get("right", False))),
                           dict(obj.phase_s), trajs, dict(getattr(obj, "details", {}) or {}))
    if isinstance(obj, bool):
        return SkillResult(OK if obj else ERROR, "" if obj else "skill returned False")
    if not isinstance(obj, SkillResultLike):
        return SkillResult(ERROR, f"skill returned {type(obj).__name__}, not a result with .status")
    status = str(obj.status)
    return SkillResult(
        status if status in OUTCOMES else ERROR,
        str(getattr(obj, "reason", "") or ("" if status in OUTCOMES else f"unknown status {status!r}")),
        tuple(getattr(obj, "holding", (False, False))),
        dict(getattr(obj, "phase_times_s", {}) or {}),
        tuple(getattr(obj, "trajectories", ()) or ()),
        dict(getattr(obj, "details", {}) or {}),
    )


class Policy(Protocol):
    """Chooses the next action. Answers ``Action(primitive="sufficiently_smoothed")`` when the garment is smooth."""

    def act(self, observation: Observation, ctx: EpisodeContext) -> ActionLike: ...


class Skill(Protocol):
    """One primitive. ``run`` blocks while the world executes; the executive runs it in a worker thread.

    Optional: ``steps(action, ctx)``, a generator that yields a progress string after each world step and returns
    the result; the executive then advances it one step per tick (deterministic, no thread). Both must check
    ``ctx.cancelled()`` between phases and return ``SkillResult("cancelled")`` promptly once it is set.
    """

    def run(self, action: ActionLike, ctx: EpisodeContext) -> SkillResultLike: ...


class Registration(Protocol):
    """A fold instruction registered onto the current garment mask."""

    fold_lines: list  # the folding lines, in order, in whatever form perception's fold_action accepts


class Perception(Protocol):
    """Image-side helpers the leaves call (one facade over ``perception/``)."""

    def segment(self, observation: Observation) -> np.ndarray:  # (H, W) bool garment mask
        ...

    def coverage(self, mask: np.ndarray, observation: Observation) -> float:  # [0, 1] of the flat garment area
        ...

    def too_far(self, mask: np.ndarray, observation: Observation) -> bool: ...

    def move_closer_action(self, mask: np.ndarray, observation: Observation) -> ActionLike:  # primitive "move"
        ...

    def register_instruction(self, mask: np.ndarray, observation: Observation, instruction: str) -> Registration:
        ...

    def fold_action(self, registration: Registration, index: int, mask: np.ndarray,
                    observation: Observation) -> ActionLike:  # primitive "fold"
        ...

    def too_far_for_folding(self, mask: np.ndarray, observation: Observation) -> bool: ...

    def move_for_folding_action(self, mask: np.ndarray, observation: Observation, registration: Any = None,
                                index: int | None = None) -> ActionLike:
        ...  # primitive "move" before line ``index``; details["shift_px"]: the garment's planned image shift

    def turn_for_folding_action(self, mask: np.ndarray, observation: Observation) -> ActionLike:
        ...  # primitive "move" (details["turn_rad"], ["centre_xy"]) laying the garment across the robot; ValueError if none

    def side_move_for_fold_action(self, registration: Registration, index: int, mask: np.ndarray,
                                  observation: Observation) -> ActionLike:
        ...  # primitive "move" (details["shift_px"]) bringing a side fold toward the middle; ValueError if none needed

    def long_fold_move_action(self, registration: Registration, index: int, mask: np.ndarray,
                              observation: Observation) -> ActionLike:
        ...  # primitive "move" (details["shift_px"]) so that a long fold fits its band; ValueError if none needed

    def shift_for_fold_action(self, fold_action: ActionLike, mask: np.ndarray, observation: Observation) -> ActionLike:
        ...  # primitive "move" (details["shift_px"]) that brings an unplannable fold within reach; ValueError if none

    def shift_fold_lines(self, registration: Registration, index: int, shift_px) -> Registration: ...

    def fold_part_area(self, registration: Registration, index: int, mask: np.ndarray,
                       observation: Observation) -> int:  # garment pixels still on the fold side of line index
        ...


@dataclass
class EpisodeContext:
    """The collaborators of one episode, handed to every behaviour through ``tree.setup(context=ctx)``."""

    world: World
    policy: Policy | None
    skills: Mapping[str, Skill]
    perception: Perception | None
    recorder: Recorder
    rng: np.random.Generator
    metrics: EpisodeMetrics
    seed: int = 0
    garment: str = ""
    motion: Any = None  # skills' MotionBackend (skills.planning); lets a skill use this object as its SkillContext
    cancel_event: threading.Event = field(default_factory=threading.Event)
    pending: set = field(default_factory=set)  # futures of skills running in worker threads (the runner waits)

    @property
    def robot(self):
        return self.world.robot

    def now(self) -> float:
        """Robot time (s) from the world's clock."""
        return float(self.world.robot.now())

    def cancelled(self) -> bool:
        return self.cancel_event.is_set()

    def skill(self, primitive: str) -> Skill:
        from executive.errors import ComponentUnavailableError

        try:
            return self.skills[primitive]
        except KeyError:
            raise ComponentUnavailableError("skill", primitive, None, "not in this episode's skills",
                                            tuple(sorted(self.skills))) from None


def iterate_steps(skill: Any, action: ActionLike, ctx: EpisodeContext) -> Iterator[str] | None:
    """The skill's per-tick generator if it offers one, else None."""
    steps = getattr(skill, "steps", None)
    return steps(action, ctx) if callable(steps) else None
