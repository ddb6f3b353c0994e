"""Adapters from the project's real packages to the executive's ports (``executive.ports``).

- :mod:`.policy`: ``models`` policies (pixel poses, a Proposal of candidates) -> ``Policy.act(obs, ctx)``, and a
  ground-truth oracle policy over ``skills.oracle`` for the simulator and the mock.
- :mod:`.skills`: ``skills`` primitives (typed actions, ``SkillContext``) -> ``Skill.run(action, ctx)``.
- :mod:`.perception`: ``perception`` functions -> the ``Perception`` facade the leaves call.
Everything is imported lazily by :mod:`executive.components`.
"""
