"""A small cloth grid behind the GroundTruth interface, for annotator tests without the simulator."""

from __future__ import annotations

import numpy as np

from world.interfaces import GroundTruth


class GridTruth(GroundTruth):
    """A 0.30 x 0.40 m cloth grid on the mattress; ``deform`` maps flat nodes to current ones.

    With ``corner_keypoints`` the far corners are named shoulders and the near ones bottom corners (shirt-like).
    """

    def __init__(self, deform=lambda p: p, n: int = 11, corner_keypoints: bool = False):
        x, y = np.meshgrid(np.linspace(0.25, 0.55, n), np.linspace(-0.15, 0.25, n), indexing="ij")
        self.flat = np.stack([x.ravel(), y.ravel(), np.full(n * n, 0.04)], axis=1)
        self.cur = deform(self.flat.copy())
        idx = np.arange(n * n).reshape(n, n)
        a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, 1:].ravel()
        self.tri = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)])
        self.kp = ({"shoulder_left": idx[-1, -1], "shoulder_right": idx[-1, 0], "bottom_left": idx[0, -1],
                    "bottom_right": idx[0, 0]} if corner_keypoints else {})

    def node_positions(self):
        return self.cur

    def flat_node_positions(self):
        return self.flat

    def keypoints(self):
        return {k: self.cur[i] for k, i in self.kp.items()}

    def triangles(self):
        return self.tri
