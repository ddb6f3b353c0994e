"""Point sampling and correspondence descriptors (facts §1.6-1.7), shared by training and inference.

Descriptor (13 floats with E = 8): [raw logit at (h, row, col), cos(2*pi*h/R), sin(2*pi*h/R), 2*row/H - 1,
2*col/W - 1, embedding(E) at (row, col)].
"""

from __future__ import annotations

import math

import torch


def descriptors(out: torch.Tensor, idx: torch.Tensor, num_rotations: int) -> torch.Tensor:
    """Descriptors of flat indices into one decoder output.

    out: (R + E, H, W) decoder output of one image; idx: (N,) flat indices into (R, H, W). Returns (N, 5 + E).
    Differentiable w.r.t. ``out`` (the logit and embedding are gathered from it).
    """
    _, H, W = out.shape
    R = num_rotations
    h, rem = idx // (H * W), idx % (H * W)
    row, col = rem // W, rem % W
    logit = out[:R].reshape(-1)[idx]
    emb = out[R:].reshape(out.shape[0] - R, -1)[:, rem].T  # (N, E)
    ang = h.to(out.dtype) * (2 * math.pi / R)
    pos = torch.stack([torch.cos(ang), torch.sin(ang), 2 * row.to(out.dtype) / H - 1,
                       2 * col.to(out.dtype) / W - 1], dim=1)
    return torch.cat([logit[:, None], pos, emb], dim=1)


def unravel(idx: torch.Tensor, shape: tuple[int, int, int]) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Flat index -> (h, row, col) on an (R, H, W) grid."""
    _, H, W = shape
    return idx // (H * W), (idx % (H * W)) // W, idx % W


def sample_without_replacement(weights: torch.Tensor, k: int, generator: torch.Generator | None = None
                               ) -> torch.Tensor:
    """Up to ``k`` flat indices drawn without replacement with probability proportional to ``weights`` (>= 0).

    Gumbel-top-k: the k largest of log(w) + Gumbel noise are a draw without replacement. Entries with weight 0 are
    never drawn; if fewer than k entries are positive, all positive entries are returned.
    """
    w = weights.reshape(-1).float()
    n_pos = int((w > 0).sum())
    k = min(k, n_pos)
    if k == 0:
        return torch.empty(0, dtype=torch.long)
    u = torch.rand(w.shape, generator=generator).clamp_(1e-20, 1.0)
    keys = torch.log(w) - torch.log(-torch.log(u))  # -inf where w == 0
    return torch.topk(keys, k).indices


def sample_with_replacement(weights: torch.Tensor, k: int, generator: torch.Generator | None = None
                            ) -> torch.Tensor:
    """(B, k) flat indices per row of ``weights`` (B, ...), with replacement (training)."""
    w = weights.reshape(weights.shape[0], -1).float()
    return torch.multinomial(w, k, replacement=True, generator=generator)
