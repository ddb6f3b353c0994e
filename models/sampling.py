"""Point sampling and correspondence descriptors (facts §1.6-1.7), shared by training and inference.

Descriptor (13 floats with E = 8): [raw logit at (h, row, col), cos(2*pi*h/R), sin(2*pi*h/R), 2*row/H - 1,
2*col/W - 1, embedding(E) at (row, col)].
"""

from __future__ import annotations

import math

import numpy as np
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


def sample_without_replacement(weights, k: int, rng: np.random.Generator, copy: bool = True) -> np.ndarray:
    """Up to ``k`` distinct flat indices, drawn one after another with probability proportional to ``weights``
    among the entries not drawn yet (what ``np.random.choice(replace=False, p=w/sum(w))`` does).

    Entries with weight 0 are never drawn; if fewer than k are positive, all positive entries are returned.
    Method (exact, and several times cheaper than a Gumbel top-k over a 1M-entry map): draw with replacement by a
    two-level inverse CDF (row sums, then the chosen rows) and keep first occurrences -- the next *new* index is
    then proportional to w over the undrawn entries; drawn entries get weight 0 and more rounds follow if needed.
    ``copy=False`` lets it zero drawn entries of ``weights`` in place (a float32 temporary of the caller).
    """
    w = np.asarray(weights)
    B = w.shape[-1] if w.ndim > 1 else 1
    w = (np.array(w, dtype=np.float32) if copy or w.dtype != np.float32 else w).reshape(-1, B)
    row = w.sum(axis=1).astype(np.float64)  # float32 pairwise sums of <= W entries: exact enough, 2x faster
    # more than k positive rows means more than k positive entries: the full count (a pass over the whole map)
    # is needed only for sparse maps
    if np.count_nonzero(row) <= k and int(np.count_nonzero(w)) <= k:
        return rng.permutation(np.flatnonzero(w.reshape(-1) > 0))
    chosen: list[np.ndarray] = []
    n = 0
    for _ in range(_MAX_ROUNDS):
        crow = np.cumsum(row)
        need = k - n
        u = rng.random(max(4 * need, 256)) * crow[-1]
        r = np.minimum(np.searchsorted(crow, u, side="right"), len(row) - 1)
        resid = u - (crow[r] - row[r])
        j = np.minimum((np.cumsum(w[r], axis=1, dtype=np.float64) <= resid[:, None]).sum(axis=1), B - 1)
        draws = r * B + j
        uniq, first = np.unique(draws, return_index=True)
        uniq = uniq[np.argsort(first)]
        uniq = uniq[w.reshape(-1)[uniq] > 0][:need]
        chosen.append(uniq)
        n += len(uniq)
        w.reshape(-1)[uniq] = 0.0
        rows = np.unique(uniq // B)
        row[rows] = w[rows].sum(axis=1)
        if n == k:
            break
    else:  # a very peaked map: finish exactly with the exponential race (top-k of w / Exp(1))
        flat = w.reshape(-1)
        keys = np.where(flat > 0, flat / rng.exponential(size=len(flat)), -1.0)
        chosen.append(np.argpartition(-keys, k - n)[:k - n])
    return np.concatenate(chosen)


_MAX_ROUNDS = 6


def sample_with_replacement(weights: torch.Tensor, k: int, generator: torch.Generator | None = None
                            ) -> torch.Tensor:
    """(B, k) flat indices per row of ``weights`` (B, ...), with replacement (training)."""
    w = weights.reshape(weights.shape[0], -1).float()
    return torch.multinomial(w, k, replacement=True, generator=generator)
