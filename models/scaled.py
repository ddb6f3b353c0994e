"""Run a network policy at its config's input size on full-size (256x192) observations.

The shipped CPU checkpoint is trained at 128x96 (a quarter of the pixels: ~4x cheaper to train on 2 shared cores).
:class:`ResizedPolicy` resizes the prepared input (INTER_AREA, as the training set does), samples reachability
masks at the small pixels' centres, and maps every candidate pose back to full-size pixels (pixel-centre
convention). When the sizes already agree it is a pass-through.
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from models.action import Action, PixelPose
from models.policy import Policy, Proposal, preprocess


class ResizedPolicy(Policy):
    def __init__(self, inner: Policy, height: int, width: int):
        self.inner, self.height, self.width = inner, height, width
        self.name = getattr(inner, "name", "policy")

    def propose(self, obs, reach=None, *, primitive=None) -> Proposal:
        x = preprocess(obs)[0].numpy()  # (2, H, W)
        H, W = x.shape[1:]
        h, w = self.height, self.width
        if (H, W) == (h, w):
            return self.inner.propose(x, reach, primitive=primitive)
        small = cv2.resize(np.ascontiguousarray(x.transpose(1, 2, 0)), (w, h), interpolation=cv2.INTER_AREA)
        small = np.ascontiguousarray(small.transpose(2, 0, 1))
        sx, sy = W / w, H / h
        if reach is not None:
            reach = np.asarray(reach)
            rows = np.clip(np.floor((np.arange(h) + 0.5) * sy).astype(int), 0, H - 1)
            cols = np.clip(np.floor((np.arange(w) + 0.5) * sx).astype(int), 0, W - 1)
            reach = reach[..., rows, :][..., cols]
        prop = self.inner.propose(small, reach, primitive=primitive)

        def up(p: PixelPose) -> PixelPose:
            return PixelPose(int(np.clip(round((p.u + 0.5) * sx - 0.5), 0, W - 1)),
                             int(np.clip(round((p.v + 0.5) * sy - 0.5), 0, H - 1)), p.h)

        def scaled(a: Action) -> Action:
            return a if a.pose1 is None else replace(a, pose1=up(a.pose1), pose2=up(a.pose2))

        return Proposal(prop.primitive, prop.primitive_probs, (scaled(a) for a in prop.candidates),
                        prop.n_candidates, prop.info)


def at_network_size(policy: Policy, net) -> Policy:
    """Wrap ``policy`` when ``net`` was configured for a smaller input than the 256x192 view."""
    from world.types import NET_H, NET_W

    cfg = net.cfg
    if (cfg.image_height, cfg.image_width) == (NET_H, NET_W):
        return policy
    return ResizedPolicy(policy, cfg.image_height, cfg.image_width)
