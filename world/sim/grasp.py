"""Grasping by soft-body anchors to a kinematic, collision-free gripper body, and the virtual wrist force.

pybullet_cloth.md §4: the gripper is a mass-0 multibody without a collision shape that follows the TCP; closing
anchors the nodes within ``grasp_radius_m`` of the TCP that also lie within ``single_layer_factor * radius`` of the
closest node in the *rest* shape (one cloth layer, never several folds of a pile) -- except, for a grasp that asks
for every layer (a fold's, a move's), in a flat folded stack, where every layer between the fingers is taken;
opening removes the anchors.
§5: the pull on an anchored set is the sum of the spring forces of the mesh edges that cross its boundary.
"""

from __future__ import annotations

import numpy as np
import pybullet as p

from world.sim.cloth import Cloth


def select_grasp_nodes(X: np.ndarray, rest: np.ndarray, tcp: np.ndarray, radius_m: float,
                       layer_factor: float, stack_height_m: float = 0.0) -> np.ndarray:
    """Node indices between the fingertips: within ``radius_m`` of ``tcp`` and in the closest node's layer.

    With ``stack_height_m`` > 0, a garment lying folded flat is grasped through all its layers, as fingers that slide
    under a folded stack pinch every layer: when every candidate node lies less than ``stack_height_m`` above the
    lowest one (a flat stack, not a pile), the other layers' nodes within ``radius_m`` are kept too, each only if it
    lies within half the radius (horizontally) of a node of the closest node's layer (stacked on it, not beside it).
    """
    d = np.linalg.norm(X - tcp, axis=1)
    seed = int(d.argmin())
    if d[seed] > radius_m:
        return np.zeros(0, dtype=np.int64)
    near = d < radius_m
    same_layer = np.linalg.norm(rest - rest[seed], axis=1) < layer_factor * radius_m
    chosen = near & same_layer
    if stack_height_m > 0:
        others = np.nonzero(near & ~same_layer)[0]
        z = X[near, 2]
        if len(others) and float(z.max() - z.min()) < stack_height_m:
            base = X[chosen, :2]
            dxy = np.linalg.norm(X[others, None, :2] - base[None], axis=2).min(axis=1)
            chosen[others[dxy < 0.5 * radius_m]] = True
    return np.nonzero(chosen)[0]


class Gripper:
    """The kinematic body that carries one arm's anchors. ``move_to`` every physics step."""

    def __init__(self, cid: int, pos: np.ndarray, orn=(0.0, 0.0, 0.0, 1.0)):
        self.cid = cid
        self.body = p.createMultiBody(0, -1, -1, list(pos), list(orn), physicsClientId=cid)
        self.pos = np.asarray(pos, dtype=float).copy()
        self.orn = tuple(orn)
        self.nodes = np.zeros(0, dtype=np.int64)
        self._anchors: list[int] = []
        self.closed = False

    @property
    def holding(self) -> bool:
        return len(self._anchors) > 0

    def move_to(self, pos: np.ndarray, orn, dt_s: float) -> None:
        pos = np.asarray(pos, dtype=float)
        vel = (pos - self.pos) / dt_s
        p.resetBasePositionAndOrientation(self.body, pos.tolist(), list(orn), physicsClientId=self.cid)
        p.resetBaseVelocity(self.body, vel.tolist(), [0.0, 0.0, 0.0], physicsClientId=self.cid)
        self.pos, self.orn = pos, tuple(orn)

    def close(self, cloth: Cloth, X: np.ndarray, radius_m: float, layer_factor: float,
              stack_height_m: float = 0.0) -> int:
        """Anchor the nodes between the fingertips; returns how many. Closing over nothing anchors nothing."""
        self.closed = True
        if self.holding:
            return len(self.nodes)
        nodes = select_grasp_nodes(X, cloth.rest_nodes, self.pos, radius_m, layer_factor, stack_height_m)
        if len(nodes):
            cloth.wake()
        self._anchors = [p.createSoftBodyAnchor(cloth.body, int(i), self.body, -1, physicsClientId=self.cid)
                         for i in nodes]
        self.nodes = nodes
        return len(nodes)

    def open(self) -> None:
        for uid in self._anchors:
            p.removeConstraint(uid, physicsClientId=self.cid)
        self._anchors, self.nodes, self.closed = [], np.zeros(0, dtype=np.int64), False


def wrist_force(X: np.ndarray, edges: np.ndarray, rest_len: np.ndarray, nodes: np.ndarray,
                stiffness: float) -> np.ndarray:
    """(3,) pull of the cloth on the anchored ``nodes``: spring forces of the edges leaving the set (N)."""
    if len(nodes) == 0:
        return np.zeros(3)
    m = np.zeros(len(X), dtype=bool)
    m[nodes] = True
    cut = m[edges[:, 0]] ^ m[edges[:, 1]]
    e = edges[cut]
    inside_first = m[e[:, 0]]
    a = np.where(inside_first, e[:, 0], e[:, 1])
    b = np.where(inside_first, e[:, 1], e[:, 0])
    dv = X[b] - X[a]
    L = np.linalg.norm(dv, axis=1)
    f = stiffness * (L - rest_len[cut]) / np.maximum(L, 1e-9)
    return (f[:, None] * dv).sum(axis=0)


def hand_tension(X: np.ndarray, cloth: Cloth, left: Gripper, right: Gripper) -> float:
    """Mean pull (N) along the hand-hand axis while both grippers hold cloth, else 0."""
    if not (left.holding and right.holding):
        return 0.0
    axis = right.pos - left.pos
    n = np.linalg.norm(axis)
    if n < 1e-6:
        return 0.0
    u = axis / n
    k = cloth.model.spec.elastic_stiffness
    f_l = wrist_force(X, cloth.edges, cloth.rest_len, left.nodes, k)
    f_r = wrist_force(X, cloth.edges, cloth.rest_len, right.nodes, k)
    return float(0.5 * (f_l @ u - f_r @ u))
