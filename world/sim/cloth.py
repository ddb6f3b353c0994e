"""The garment as a PyBullet mass-spring soft body in the deformable world, with its watchdog and rest detector."""

from __future__ import annotations

import os
import tempfile

import numpy as np
import pybullet as p

from world.errors import ClothUnstableError
from world.garments import FlatPose, GarmentModel
from world.sim.params import SimParams
from world.types import MATTRESS_TOP_Z_M, TABLE_TOP_Z_M


def write_obj(path: str, vertices: np.ndarray, triangles: np.ndarray) -> None:
    """Wavefront .obj of the mesh; PyBullet keeps the vertex order as the simulation-node order."""
    lines = [f"v {x:.7f} {y:.7f} {z:.7f}" for x, y, z in vertices]
    lines += [f"f {a + 1} {b + 1} {c + 1}" for a, b, c in triangles]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


class Cloth:
    """One soft body in the client ``cid``. Node i is vertex i of ``model`` (rest shape = the flat garment)."""

    def __init__(self, cid: int, model: GarmentModel, params: SimParams, pose: FlatPose):
        self.cid, self.model, self.params, self.pose = cid, model, params, pose
        spec = model.spec
        self.rest_world = model.flat_world(pose, params.collision_margin_m + 0.001)  # (N, 3) initial layout
        fd, path = tempfile.mkstemp(suffix=".obj", prefix="garment_")
        os.close(fd)
        try:
            write_obj(path, self.rest_world, model.triangles)
            self.body = p.loadSoftBody(
                path, basePosition=[0, 0, 0], scale=1.0, mass=spec.mass_kg,
                collisionMargin=params.collision_margin_m, useMassSpring=1, useBendingSprings=1, useNeoHookean=0,
                springElasticStiffness=spec.elastic_stiffness, springDampingStiffness=spec.damping_stiffness,
                springDampingAllDirections=1, springBendingStiffness=spec.bending_stiffness,
                frictionCoeff=spec.friction, useSelfCollision=int(params.self_collision), physicsClientId=cid)
        finally:
            os.unlink(path)
        self.edges = model.edges  # (E, 2)
        V = np.c_[model.vertices_xy, np.zeros(model.n_nodes)]
        self.rest_nodes = V  # (N, 3) rest shape in the garment frame (for single-layer grasp selection)
        self.rest_len = np.linalg.norm(V[self.edges[:, 0]] - V[self.edges[:, 1]], axis=1)  # (E,)
        self._X: np.ndarray | None = None
        self._X_step = -1

    def positions(self, step: int | None = None) -> np.ndarray:
        """(N, 3) world node positions; cached per physics step when ``step`` is given."""
        if step is not None and step == self._X_step and self._X is not None:
            return self._X
        _, pts = p.getMeshData(self.body, -1, flags=p.MESH_DATA_SIMULATION_MESH, physicsClientId=self.cid)
        X = np.asarray(pts, dtype=np.float64)
        if step is not None:
            self._X, self._X_step = X, step
        return X

    def set_positions(self, X: np.ndarray) -> None:
        """Move every node to ``X`` (N, 3) world metres (the simulation mesh; velocities are not kept)."""
        p.resetMeshData(self.body, vertices=np.asarray(X, dtype=float).tolist(), physicsClientId=self.cid)
        self._X, self._X_step = None, -1

    def strain(self, X: np.ndarray) -> np.ndarray:  # (E,) L/L0 - 1
        L = np.linalg.norm(X[self.edges[:, 0]] - X[self.edges[:, 1]], axis=1)
        return L / self.rest_len - 1.0

    def check(self, X: np.ndarray, step: int) -> None:
        """Raise ClothUnstableError on non-finite values, nodes far away or under the table, or torn edges."""
        prm = self.params
        if not np.all(np.isfinite(X)):
            raise ClothUnstableError("non-finite node positions", step)
        ext = np.abs(X).max()
        if ext > prm.max_extent_m:
            raise ClothUnstableError(f"node {ext:.2f} m from the origin (limit {prm.max_extent_m} m)", step)
        zmin = X[:, 2].min()
        if zmin < TABLE_TOP_Z_M - 0.05 or (zmin < MATTRESS_TOP_Z_M - 0.02 and self._over_mattress(X)):
            raise ClothUnstableError(f"node at z={zmin:.3f} m tunnelled through the mattress/table", step)
        from world.sim.scene import MATTRESS_CENTER_XY_M, MATTRESS_HALF_M

        c = X[:, :2].mean(axis=0) - np.asarray(MATTRESS_CENTER_XY_M)
        if abs(c[0]) > MATTRESS_HALF_M[0] or abs(c[1]) > MATTRESS_HALF_M[1]:
            raise ClothUnstableError(f"cloth centroid {X[:, :2].mean(axis=0).round(2)} left the mattress", step)
        s = self.strain(X).max()
        if s > prm.max_strain:
            raise ClothUnstableError(f"edge strain {s:.1f} > {prm.max_strain}", step)

    def _over_mattress(self, X: np.ndarray) -> bool:
        from world.sim.scene import MATTRESS_HALF_M, MATTRESS_CENTER_XY_M

        low = X[:, 2] < MATTRESS_TOP_Z_M - 0.02
        d = np.abs(X[low, :2] - np.asarray(MATTRESS_CENTER_XY_M))
        return bool(np.any((d[:, 0] < MATTRESS_HALF_M[0] - 0.01) & (d[:, 1] < MATTRESS_HALF_M[1] - 0.01)))

    def wake(self) -> None:
        p.changeDynamics(self.body, -1, activationState=p.ACTIVATION_STATE_WAKE_UP, physicsClientId=self.cid)


class RestDetector:
    """Rest = mean node speed < v_mean and max < v_max over ``checks`` consecutive checks (pybullet_cloth.md §3)."""

    def __init__(self, params: SimParams):
        self.params = params
        self.reset()

    def reset(self) -> None:
        self._X_prev: np.ndarray | None = None
        self._t_prev = 0.0
        self.count = 0

    def update(self, X: np.ndarray, t_s: float) -> bool:
        if self._X_prev is not None and t_s > self._t_prev:
            v = np.linalg.norm(X - self._X_prev, axis=1) / (t_s - self._t_prev)
            quiet = v.mean() < self.params.rest_mean_speed_mps and v.max() < self.params.rest_max_speed_mps
            self.count = self.count + 1 if quiet else 0
        self._X_prev, self._t_prev = X.copy(), t_s
        return self.count >= self.params.rest_checks
