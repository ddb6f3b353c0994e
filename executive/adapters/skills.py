"""``skills`` primitives behind the executive's Skill port, and the motion backend they need."""

from __future__ import annotations

from typing import Any


class SkillAdapter:
    """Builds the primitive's own action type from the executive's generic action, then runs it.

    The generic action is used as is when it already has the right type, or via ``details["skill_action"]`` when a
    policy supplied a typed action, else through ``action_type.from_generic(action)``. ``details["fallbacks"]``
    (actions of the same primitive) are the next candidates, planned in order when one cannot be planned (nothing
    moved; ``Skill.run_first``). ``details["skill_params"]`` (e.g. a fold instruction's own fold settings) overrides
    fields of the skill's params for that action, under ``explicit`` (an experiment cell's ``skill_params`` for this
    primitive): defaults < the action's settings < the user's explicit choice. The episode context serves as the
    skill's ``SkillContext`` (it has ``robot``, ``motion``, ``rng``, ``world``, ``garment``).
    """

    def __init__(self, skill: Any, explicit: dict | None = None):
        self.skill, self.explicit = skill, dict(explicit or {})
        self.name = getattr(skill, "name", type(skill).__name__)

    def skill_for(self, action: Any) -> Any:
        """The skill with the action's ``details["skill_params"]`` applied (then ``explicit`` again on top)."""
        over = (getattr(action, "details", None) or {}).get("skill_params")
        if not over:
            return self.skill
        import copy

        from skills.params import with_overrides

        skill = copy.copy(self.skill)
        skill.params = with_overrides(with_overrides(self.skill.params, over, f"{self.name} (action's settings)"),
                                      self.explicit, self.name)
        return skill

    def typed_action(self, action: Any) -> Any:
        at = self.skill.action_type
        if isinstance(action, at):
            return action
        typed = (getattr(action, "details", None) or {}).get("skill_action")
        if isinstance(typed, at):
            return typed
        return at.from_generic(action)

    def run(self, action: Any, ctx: Any):
        if getattr(ctx, "motion", None) is None:
            raise RuntimeError(f"skill {self.name!r} needs a motion backend (ctx.motion); none was resolved")
        fallbacks = (getattr(action, "details", None) or {}).get("fallbacks") or ()
        skill = self.skill_for(action)
        if fallbacks:
            return skill.run_first([self.typed_action(a) for a in (action, *fallbacks)], ctx)
        return skill.run(self.typed_action(action), ctx)


def wrap(skill: Any, explicit: dict | None = None) -> Any:
    """Wrap a ``skills.base.Skill`` (it has ``action_type``); anything else already speaks the port. ``explicit``:
    the fields a user set on its params (they win over an action's own settings)."""
    return SkillAdapter(skill, explicit) if hasattr(skill, "action_type") and hasattr(skill, "plan") else skill


def motion_backend(world: Any):
    """``skills.planning.make_motion_backend`` at the world's control rate."""
    from skills.planning import make_motion_backend

    dt = float(getattr(getattr(world, "robot", None), "control_dt_s", 0.004))
    return make_motion_backend(dt_s=dt)
