"""SimWorld: robot + camera + ground truth over one PyBullet scene, and the paper's reset (grasp, lift, drop)."""

from __future__ import annotations

import logging

import numpy as np

from world import render
from world.errors import ClothUnstableError, InvalidParameterError
from world.garments import FlatPose, GarmentModel
from world.interfaces import World
from world.sim.camera import SimCamera
from world.sim.ground_truth import SimGroundTruth
from world.sim.params import SimParams
from world.sim.robot import SimRobot
from world.sim.scene import Scene
from world.types import ARMS, HOME_Q, NET_H, NET_W

log = logging.getLogger(__name__)
RESET_ATTEMPTS = 3


class SimWorld(World):
    """The PyBullet backend. ``connect()`` starts the physics client and lays the garment flat."""

    def __init__(self, model: GarmentModel, params: SimParams, seed: int = 0):
        self.model, self.params, self.seed = model, params, seed
        self.scene = Scene(model, params)
        self.robot = SimRobot(self.scene)
        self.camera = SimCamera(self.scene)
        self.ground_truth = SimGroundTruth(self.scene)

    def connect(self) -> None:
        """Start the physics client with the garment flat (no-op when already connected)."""
        if self.scene.cid is None:
            self.scene.build(FlatPose())

    def close(self) -> None:
        self.scene.disconnect()

    def __enter__(self) -> "SimWorld":
        self.connect()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def lay_flat(self, pose: FlatPose = FlatPose()) -> None:
        """Rebuild the scene with the garment flat at ``pose`` (the template pose by default)."""
        self.scene.build(pose)

    def lay_nodes(self, nodes: np.ndarray) -> None:
        """Rebuild the scene (robot home, nothing held) with the garment's nodes at ``nodes`` (N, 3) world metres --
        a state saved from another run, e.g. an episode's hand-over to the fold (``python -m executive bench
        --save-handover``) -- then let it settle. The nodes' velocities start at zero."""
        X = np.asarray(nodes, dtype=float)
        n = self.model.n_nodes
        if X.shape != (n, 3) or not np.all(np.isfinite(X)):
            raise InvalidParameterError("nodes", f"array of shape {X.shape}",
                                        f"finite (N, 3) positions with N = {n}, the {self.model.spec.name}'s nodes")
        self.scene.build(FlatPose())
        self.scene.cloth.set_positions(X)
        self.scene.unfreeze()
        self.scene.settle()

    def coverage(self) -> float:
        return self.ground_truth.coverage(self.camera)

    def reset_scene(self, seed: int | None = None) -> None:
        """Paper reset (speedfolding_code_facts.md §4.9): flat garment, grasp at a random point of its camera mask
        (centroid + U[-30, 30) px), lift to a random release pose 0.40-0.45 m high, drop, settle. Same seed, same
        bit-identical state. Retries with a derived seed if the cloth goes unstable. ``seed=None``: the world's
        seed (``make_sim_world(seed=...)``)."""
        seed = self.seed if seed is None else seed
        for attempt in range(RESET_ATTEMPTS):
            try:
                self._reset_once(np.random.default_rng([seed, attempt]))
                return
            except ClothUnstableError as e:
                log.warning("reset seed %d attempt %d: %s", seed, attempt, e)
                last = e
        raise last

    def _reset_once(self, rng: np.random.Generator) -> None:
        prm, sc = self.params, self.scene
        pose = FlatPose()
        if prm.reset_random_pose:
            pose = FlatPose(x_m=pose.x_m + rng.uniform(-0.03, 0.03), y_m=pose.y_m + rng.uniform(-0.05, 0.05),
                            yaw_rad=rng.uniform(-0.3, 0.3))
        sc.build(pose)
        # pick pixel: mask centroid + integer offsets in [-30, 30) px (network image; reference uses the same)
        frame = self.camera.frame()
        mask = frame.ids == render.ID_CLOTH
        vs, us = np.nonzero(mask)
        cu, cv = us.mean(), vs.mean()
        X = sc.positions()
        for _ in range(50):
            u = int(np.clip(cu + rng.integers(-30, 30), 0, NET_W - 1))
            v = int(np.clip(cv + rng.integers(-30, 30), 0, NET_H - 1))
            if mask[v, u]:
                break
        K, T = self.camera.K, self.camera.T_world_camera
        z = float(frame.depth_m[v, u])
        target = T[:3, :3] @ np.array([(u - K.cx) / K.fx * z, (v - K.cy) / K.fy * z, z]) + T[:3, 3]
        arm = "right" if target[1] < 0 else "left"
        start = X[np.linalg.norm(X - target, axis=1).argmin()].copy()
        orn = (0.0, 0.0, 0.0, 1.0)
        sc.step({arm: (start, orn)})
        sc.close_gripper(arm, (start, orn))
        # reference release pose x ~ U(0.35, 0.45); shifted +5 cm so the pile lands mid-view (view centre x = 0.445)
        release = np.array([rng.uniform(0.40, 0.50), rng.uniform(-0.1, 0.1), rng.uniform(*prm.reset_drop_height_m)])
        ang = rng.choice([0.5 * np.pi, -0.5 * np.pi]) + rng.uniform(-0.5, 0.5)  # along the view's long side (y)
        sweep = 0.5 * prm.reset_sweep_m * np.array([np.cos(ang), np.sin(ang), 0.0])
        sc.drive_grippers({arm: release - 2 * sweep}, prm.reset_lift_s, orn)
        sc.drive_grippers({arm: release - 2 * sweep}, prm.reset_hold_s, orn)
        # swing across the release pose, accelerating, and let go at full speed: the cloth lays itself out
        n = max(1, int(round(prm.reset_sweep_s / sc.dt_s)))
        for k in range(1, n + 1):
            sc.step({arm: (release - 2 * sweep + 2 * sweep * (k / n) ** 2, orn)})
        sc.open_gripper(arm)
        sc.settle()
        if self.coverage() < 0.1:  # seen with self_collision: the pile skated out of the camera's view
            raise ClothUnstableError(f"reset left the garment out of view (coverage {self.coverage():.3f})", sc.steps)
        for a in ARMS:  # the arms stayed home (the reset drives the gripper bodies directly)
            sc.grippers[a].move_to(*sc.tcp_pose(a), sc.dt_s)
        sc.set_q(HOME_Q)
