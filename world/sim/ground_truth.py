"""Simulation-only truth (node positions, keypoints, the flat reference). Never used by a policy."""

from __future__ import annotations

import numpy as np

from world.interfaces import GroundTruth
from world.sim.scene import Scene


class SimGroundTruth(GroundTruth):
    def __init__(self, scene: Scene):
        self.scene = scene

    def node_positions(self) -> np.ndarray:  # (N, 3)
        return self.scene.positions().copy()

    def flat_node_positions(self) -> np.ndarray:  # (N, 3) the flat layout the garment was loaded in
        return self.scene.cloth.rest_world.copy()

    def keypoints(self) -> dict[str, np.ndarray]:
        X = self.scene.positions()
        return {k: X[i].copy() for k, i in self.scene.model.keypoints.items()}

    def triangles(self) -> np.ndarray:  # (F, 3)
        return self.scene.model.triangles.copy()

    def coverage(self, camera) -> float:
        """Cloth pixels seen by ``camera`` (robot not drawn) / pixels of the flat template (pybullet_cloth.md §7)."""
        from world import render
        from world.sim.camera import render_scene

        f = render_scene(self.scene, camera.renderer, None)
        tmpl = self.scene.model.template_mask(camera.K, camera.T_world_camera, self.scene.cloth.pose)
        return float((f.ids == render.ID_CLOTH).sum() / max(1, tmpl.sum()))
