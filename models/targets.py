"""Training targets (facts §1.9, §2.2, §2.4): Gaussian value-map targets, the per-type weight table, the reward.

Poses are (u, v, theta): column and row in net px, theta in rad clockwise from image-up.
Deliberate deviation: the angular distance is wrapped to [-pi, pi] (the reference does not wrap, so a pose at
theta ~ 2*pi got no target at bin 0).
"""

from __future__ import annotations

import math

import torch

from models.action import PRIMITIVES, Primitive

SIGMA_PX = 3.0  # spatial sigma of the target Gaussian (net px, ~9 mm)
SIGMA_THETA_RAD = 0.3  # angular sigma (0.1 * SIGMA_PX, as the reference)
HUMAN_REWARD = 0.8  # r_h: fixed reward of human-annotated actions
EPS_WEIGHT = 1e-6

# (w_min, w_max) per sample type (primitive, annotated?) and map group; facts §1.9.
_HALF = (0.5, 0.5)
_OFF = (EPS_WEIGHT, EPS_WEIGHT)
WEIGHT_RANGES: dict[tuple[Primitive, bool], dict[str, tuple[float, float]]] = {
    (Primitive.FLING, True): {"fling": (0.5, 1.0), "f2f": _OFF, "pnp": _HALF},
    (Primitive.FLING, False): {"fling": (0.04, 1.0), "f2f": _OFF, "pnp": _OFF},
    (Primitive.FLING_TO_FOLD, True): {"fling": _OFF, "f2f": (0.5, 1.0), "pnp": _HALF},
    (Primitive.FLING_TO_FOLD, False): {"fling": _OFF, "f2f": (0.04, 1.0), "pnp": _OFF},
    (Primitive.PICK_AND_PLACE, True): {"fling": _HALF, "f2f": (0.5, 1.0), "pnp": (1.0, 1.0)},
    (Primitive.PICK_AND_PLACE, False): {"fling": _OFF, "f2f": (0.04, 1.0), "pnp": (0.04, 1.0)},
    **{(p, h): {"fling": _HALF, "f2f": _HALF, "pnp": _HALF} for p in (Primitive.DRAG, Primitive.DONE)
       for h in (True, False)},
}
MAP_GROUP = {"fling": "fling", "f2f_sleeve": "f2f", "f2f_bottom": "f2f", "pick": "pnp", "place": "pnp"}
# Which GT Gaussian each decoder learns from, per primitive: 1 = pose 1, 2 = pose 2, "mean" = (G1 + G2) / 2.
MAP_SOURCE = {"fling": (Primitive.FLING, "mean"), "f2f_sleeve": (Primitive.FLING_TO_FOLD, 1),
              "f2f_bottom": (Primitive.FLING_TO_FOLD, 2), "pick": (Primitive.PICK_AND_PLACE, 1),
              "place": (Primitive.PICK_AND_PLACE, 2)}
POSED_PRIMITIVES = (Primitive.FLING, Primitive.FLING_TO_FOLD, Primitive.PICK_AND_PLACE)


def training_reward(primitive: Primitive, annotated: bool, reward: float | None, poses_inside: bool) -> float:
    """r_h for annotated posed actions, else max(reward, 0); 0 if a pose left the image (facts §2.2)."""
    if primitive in (Primitive.DONE, Primitive.DRAG):
        return max(reward or 0.0, 0.0) if not annotated else 0.0
    if not poses_inside:
        return 0.0
    return HUMAN_REWARD if annotated else max(reward or 0.0, 0.0)


def gaussian_maps(poses: torch.Tensor, R: int, H: int, W: int, sigma: float = SIGMA_PX,
                  sigma_theta: float = SIGMA_THETA_RAD) -> torch.Tensor:
    """Unscaled Gaussians (B, R, H, W) peaking (=1) at each pose (B, 3) = (u, v, theta)."""
    u, v, th = (poses[:, i].float()[:, None] for i in range(3))
    cols = torch.arange(W, dtype=torch.float32)[None]
    rows = torch.arange(H, dtype=torch.float32)[None]
    bins = torch.arange(R, dtype=torch.float32)[None] * (2 * math.pi / R)
    d_ang = torch.remainder(bins - th + math.pi, 2 * math.pi) - math.pi
    g_col = torch.exp(-(cols - u) ** 2 / (2 * sigma ** 2))  # (B, W)
    g_row = torch.exp(-(rows - v) ** 2 / (2 * sigma ** 2))  # (B, H)
    g_ang = torch.exp(-d_ang ** 2 / (2 * sigma_theta ** 2))  # (B, R)
    return g_ang[:, :, None, None] * g_row[:, None, :, None] * g_col[:, None, None, :]


def gt_heatmaps(primitive: torch.Tensor, poses: torch.Tensor, R: int, H: int, W: int
                ) -> tuple[torch.Tensor, torch.Tensor]:
    """Unscaled pose-1 and pose-2 Gaussians (B, R, H, W); zero for primitives without poses."""
    posed = torch.tensor([PRIMITIVES[int(i)] in POSED_PRIMITIVES for i in primitive], dtype=torch.float32)
    g1 = gaussian_maps(poses[:, 0], R, H, W) * posed[:, None, None, None]
    g2 = gaussian_maps(poses[:, 1], R, H, W) * posed[:, None, None, None]
    return g1, g2


def map_targets(primitive: torch.Tensor, annotated: torch.Tensor, reward: torch.Tensor, g1: torch.Tensor,
                g2: torch.Tensor) -> dict[str, tuple[torch.Tensor, torch.Tensor]]:
    """Per decoder: (target = reward x heat, weight = w_min + heat (w_max - w_min), normalised by its batch mean)."""
    prims = [PRIMITIVES[int(i)] for i in primitive]
    out = {}
    for name, (owner, src) in MAP_SOURCE.items():
        heat = (g1 + g2) / 2 if src == "mean" else (g1 if src == 1 else g2)
        own = torch.tensor([p == owner for p in prims], dtype=torch.float32)[:, None, None, None]
        heat = heat * own
        ranges = torch.tensor([WEIGHT_RANGES[(p, bool(a))][MAP_GROUP[name]] for p, a in zip(prims, annotated)],
                              dtype=torch.float32)  # (B, 2)
        w_min, w_max = ranges[:, 0, None, None, None], ranges[:, 1, None, None, None]
        weight = w_min + heat * (w_max - w_min)
        out[name] = (reward.float()[:, None, None, None] * heat, weight / weight.mean())
    return out


REWARD_GAIN = 64.0  # reference collection reward gain


def coverage_reward(area_before: float, area_after: float) -> float:
    """The reference's collection reward tanh(64 a_b (a_a - a_b)) (facts §2.2), ``a`` = garment area as a fraction
    of the full 1032x772 frame (multiply a network-view fraction by 875*656 / (1032*772) = 0.72 first). It may be
    negative; :func:`training_reward` clips it at 0."""
    return math.tanh(REWARD_GAIN * area_before * (area_after - area_before))
