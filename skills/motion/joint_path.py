"""Collision-free joint-space paths for when every straight path is refused: RRT-Connect (Kuffner & LaValle, 2000)
in the 14-D joint space, then random shortcuts.

Where it is needed: after a one-arm fold the two arms can stand crossed with their links a few millimetres apart
(measured: towel seed 3, yumi_link_5_l 3 mm from yumi_link_4_r); every straight joint line home and every
straight TCP lift or sidestep out of that pose is refused. A configuration is valid when its self-collision
distance clears the check's margin plus ``clearance_m`` (the timed spline through the path's knots deviates a
little from the polyline) and both TCPs lie inside the checker's workspace box; an edge is valid when its samples,
at most ``edge_step_rad`` apart on every joint, are (the caller's ``valid``: ``MotionPlanner.plan_joint_around``). Seeded: the same start, goal and seed give the same path.
The path is timed and limit-checked like every other trajectory (``MotionPlanner.plan_joint_around``).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np


@dataclass(frozen=True)
class PathParams:
    step_rad: float = 0.3  # RRT extension step (joint-space norm)
    edge_step_rad: float = 0.04  # edge samples: at most this apart on every joint
    max_samples: int = 1500  # random samples before giving up
    goal_bias: float = 0.1  # share of samples that are the other tree's root
    shortcut_tries: int = 150
    seed: int = 0


class NoPath(Exception):
    pass


class _Tree:
    def __init__(self, root: np.ndarray):
        self.q = [root]
        self.parent = [-1]

    def nearest(self, q: np.ndarray) -> int:
        return int(np.argmin(np.linalg.norm(np.asarray(self.q) - q, axis=1)))

    def add(self, q: np.ndarray, parent: int) -> int:
        self.q.append(q)
        self.parent.append(parent)
        return len(self.q) - 1

    def branch(self, i: int) -> list[np.ndarray]:
        out = []
        while i >= 0:
            out.append(self.q[i])
            i = self.parent[i]
        return out  # from node i back to the root


def edge_samples(a: np.ndarray, b: np.ndarray, step: float) -> np.ndarray:
    n = max(1, int(np.ceil(np.abs(b - a).max() / step)))
    s = np.linspace(0.0, 1.0, n + 1)[1:, None]
    return a + s * (b - a)


def rrt_connect(q_start: np.ndarray, q_goal: np.ndarray, limits: np.ndarray,
                valid: Callable[[np.ndarray], np.ndarray], params: PathParams = PathParams()) -> list[np.ndarray]:
    """A valid polyline q_start -> q_goal (list of (14,) knots), or :class:`NoPath`. ``valid(Q)`` -> (N,) bool."""
    q_start, q_goal = np.asarray(q_start, float), np.asarray(q_goal, float)
    ok = valid(np.stack([q_start, q_goal]))
    if not ok[0]:
        raise NoPath("the start configuration itself is not valid")
    if not ok[1]:
        raise NoPath("the goal configuration is not valid")

    def edge_ok(a, b):
        return bool(np.all(valid(edge_samples(a, b, params.edge_step_rad))))

    if edge_ok(q_start, q_goal):
        return [q_start, q_goal]
    rng = np.random.default_rng(params.seed)
    lo, hi = limits[:, 0], limits[:, 1]
    trees = (_Tree(q_start), _Tree(q_goal))

    def extend(tree: _Tree, target: np.ndarray) -> tuple[str, int]:
        i = tree.nearest(target)
        q_near = tree.q[i]
        d = target - q_near
        dist = float(np.linalg.norm(d))
        reached = dist <= params.step_rad
        q_new = target if reached else q_near + d * (params.step_rad / dist)
        if not edge_ok(q_near, q_new):
            return "trapped", i
        return ("reached" if reached else "advanced"), tree.add(q_new, i)

    for k in range(params.max_samples):
        a, b = trees if k % 2 == 0 else trees[::-1]
        target = b.q[0] if rng.random() < params.goal_bias else rng.uniform(lo, hi)
        status, i = extend(a, target)
        if status == "trapped":
            continue
        q_new = a.q[i]
        while True:  # connect: grow the other tree toward the new node until it is reached or blocked
            status_b, j = extend(b, q_new)
            if status_b != "advanced":
                break
        if status_b == "reached":
            pa, pb = a.branch(i), b.branch(j)
            path = pa[::-1] + pb[1:] if a is trees[0] else pb[::-1] + pa[1:]
            return shortcut(path, edge_ok, rng, params.shortcut_tries)
    raise NoPath(f"no collision-free joint path in {params.max_samples} samples")


def shortcut(path: list[np.ndarray], edge_ok, rng: np.random.Generator, tries: int) -> list[np.ndarray]:
    """Replace random stretches of the polyline by straight edges where those are valid."""
    path = list(path)
    for _ in range(tries):
        if len(path) <= 2:
            break
        i, j = sorted(rng.choice(len(path), size=2, replace=False))
        if j - i >= 2 and edge_ok(path[i], path[j]):
            path = path[:i + 1] + path[j:]
    return path


def densify(path: list[np.ndarray], max_step_rad: float) -> np.ndarray:
    """(K, 14) knots: the polyline with knots at most ``max_step_rad`` apart on every joint."""
    out = [np.asarray(path[0], float)]
    for a, b in zip(path[:-1], path[1:]):
        out.extend(edge_samples(np.asarray(a, float), np.asarray(b, float), max_step_rad))
    return np.vstack(out)
