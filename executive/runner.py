"""Run episodes: build the context, tick the tree until it ends, collect metrics.

The tick loop never sleeps on a fixed period: after a tick that left a skill running in a worker thread it waits
on that worker (``poll_s`` at most), so robot time, not wall time, sets the pace.
"""

from __future__ import annotations

import concurrent.futures
import logging
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np
import py_trees
from py_trees.common import Status

from executive import components
from executive.build import build_tree
from executive.errors import ComponentUnavailableError, ExecutiveError
from executive.metrics import EpisodeMetrics
from executive.ports import EpisodeContext
from executive.recording import Recorder
from executive.spec import TreeSpec

log = logging.getLogger(__name__)


class LazySkills(Mapping):
    """primitive -> skill, each resolved through :mod:`executive.components` on first use."""

    def __init__(self, world: Any, overrides: Mapping | None = None):
        self.world, self.cache = world, dict(overrides or {})

    def __getitem__(self, primitive: str):
        if primitive not in self.cache:
            from executive.adapters.skills import wrap

            self.cache[primitive] = wrap(components.resolve("skill", primitive, world=self.world))
        return self.cache[primitive]

    def __iter__(self):
        return iter(components.names("skill"))

    def __len__(self) -> int:
        return len(components.names("skill"))


@dataclass
class RunConfig:
    episodes: int = 1
    seed: int = 0
    garment: str = "tshirt"
    max_ticks: int = 20000
    poll_s: float = 0.05  # longest wait on a worker thread between ticks (wall)
    reset_before_episode: bool = True
    progress: Callable[[str], None] | None = None
    events: Callable[[str], None] | None = None  # one line per finished primitive (CLI: stderr unless --quiet)
    params: dict = field(default_factory=dict)
    # called with the episode's context when its fold phase begins (EpisodeMetrics.begin_folding), before the
    # fold moves anything: e.g. the bench's --save-handover keeps the cloth's state there
    on_fold_start: Callable[[EpisodeContext], None] | None = None


def failure_reason(root: py_trees.behaviour.Behaviour) -> str:
    """The feedback of the deepest FAILURE on the path that failed last."""
    node, reason = root, root.feedback_message
    while node.children:
        failed = [c for c in node.children if c.status == Status.FAILURE]
        if not failed:
            break
        node = failed[-1]
        reason = node.feedback_message or reason
    return f"{node.name}: {reason}" if reason else node.name


def run_episode(tree_spec: TreeSpec, ctx: EpisodeContext, cfg: RunConfig) -> EpisodeMetrics:
    py_trees.blackboard.Blackboard.clear()
    root = build_tree(tree_spec)
    tree = py_trees.trees.BehaviourTree(root)
    snapshot = py_trees.visitors.SnapshotVisitor()
    tree.add_visitor(snapshot)
    # the recording hooks in as tick handlers: time stamps before a tick, statuses/blackboard/state after it
    tree.add_pre_tick_handler(lambda t: ctx.recorder.set_tick(t.count, ctx.now()))
    tree.add_post_tick_handler(lambda t: ctx.recorder.log_tree(t, snapshot))
    ctx.recorder.bind(ctx)
    for part in (ctx.policy, ctx.perception):
        if hasattr(part, "bind"):
            part.bind(ctx)
    tree.setup(timeout=py_trees.common.Duration.INFINITE, context=ctx)
    m = ctx.metrics
    m.start_s = ctx.now()
    if cfg.on_fold_start is not None:
        m.on_fold_start = lambda: cfg.on_fold_start(ctx)
    n_seen = 0
    try:
        for tick in range(cfg.max_ticks):
            tree.tick()
            m.ticks = tick + 1
            if cfg.events is not None and len(m.actions) > n_seen:
                for a in m.actions[n_seen:]:
                    name = f"{a.primitive} ({a.label})" if a.label else a.primitive
                    cfg.events(f"  t={a.start_s - m.start_s:7.1f} s  {name:<15} {a.status:<12} "
                               f"{a.robot_time_s:5.1f} s  coverage before {m.coverage[-1] if m.coverage else float('nan'):.2f}"
                               + (f"  {a.reason[:110]}" if a.reason else ""))
                n_seen = len(m.actions)
            if cfg.progress is not None:
                tip = tree.tip()
                cfg.progress(f"tick {tick + 1:5d}  robot {ctx.now() - m.start_s:7.1f} s  actions "
                             f"{m.smoothing_actions:2d}  {tip.name if tip else ''}: "
                             f"{(tip.feedback_message if tip else '')[:50]}")
            if root.status in (Status.SUCCESS, Status.FAILURE):
                break
            if ctx.pending:
                concurrent.futures.wait(list(ctx.pending), timeout=cfg.poll_s)
        else:
            root.stop(Status.INVALID)
            m.failure = f"stopped after {cfg.max_ticks} ticks"
    finally:
        m.end_s = ctx.now()
        tree.shutdown()
    m.status = root.status.value if root.status != Status.INVALID else "STOPPED"
    if root.status == Status.FAILURE and not m.failure:
        m.failure = failure_reason(root)
    return m


def make_context(world, policy, skills, perception, recorder: Recorder | None, seed: int, episode: int,
                 garment: str, tree_name: str, motion=None) -> EpisodeContext:
    metrics = EpisodeMetrics(episode=episode, seed=seed, garment=garment, tree=tree_name)
    return EpisodeContext(world=world, policy=policy, skills=skills, perception=perception,
                          recorder=recorder or Recorder(), rng=np.random.default_rng(seed), metrics=metrics,
                          seed=seed, garment=garment, motion=motion)


def open_world(backend: str, garment: str, seed: int, config_path: str | None = None):
    """Build and connect the world. ``config_path`` goes to ``make_world`` (the yumi backend's configuration)."""
    if backend in components.names("backend"):
        world = components.resolve("backend", backend, garment=garment, seed=seed)
        world.connect()
        return world
    try:
        from world.backends import make_world
    except ImportError as e:
        raise ComponentUnavailableError("backend", backend, "world.backends:make_world", str(e)) from None
    kw = {"config_path": config_path} if config_path else {}
    try:
        world = make_world(backend, garment=garment, seed=seed, **kw)
    except (ValueError, KeyError) as e:
        raise ExecutiveError(f"cannot open world backend {backend!r}: {e}") from None
    try:
        world.connect()
    except Exception as e:  # no robot / no simulator: one clear line, nothing left half-open
        try:
            world.close()
        except Exception:
            pass
        raise ExecutiveError(f"cannot connect to world backend {backend!r}: {type(e).__name__}: {e}") from None
    return world


def run_episodes(tree_spec: TreeSpec, world, policy, perception, cfg: RunConfig, recorder: Recorder | None = None,
                 skills: Mapping | None = None, motion=None) -> list[EpisodeMetrics]:
    skills = skills if skills is not None else LazySkills(world)
    out = []
    for i in range(cfg.episodes):
        seed = cfg.seed + i
        t0 = world.robot.now()
        if cfg.reset_before_episode:
            try:
                world.reset_scene(seed)
            except NotImplementedError:
                log.info("backend cannot reset the scene; episode %d starts from the current state", i)
        ctx = make_context(world, policy, skills, perception, recorder, seed, i, cfg.garment, tree_spec.name, motion)
        t1 = world.robot.now()
        # the simulator rebuilds its scene on reset and the new scene's clock starts at 0: then all of it is the reset
        ctx.metrics.reset_s = t1 - t0 if t1 >= t0 else t1
        out.append(run_episode(tree_spec, ctx, cfg))
    return out
