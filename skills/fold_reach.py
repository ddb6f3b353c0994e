"""Where a fold line lies on the table, for the arms' fold reach (skills.pixels.FOLD_REACH_BOX_M for side folds,
LONG_FOLD_REACH_BOX_M for long ones): whether a line is a long fold (it runs across the robot, so each hand carries
its pick along x on its own side of the body), where it crosses the garment, and how far the part folded over it
reaches. Used by ``skills.instruction_fold`` and the executive's perception facade."""

from __future__ import annotations

import numpy as np

from skills.pixels import world_centroid


def line_on_table(line, obs) -> np.ndarray:
    """A fold line's end points (network px) on the mattress plane: (2, 2) world (x, y)."""
    from perception.camera import pixel_to_table

    return pixel_to_table(np.array([line.start, line.end], float), obs.intrinsics, obs.T_world_camera)[:, :2]


def is_long_fold(line, obs, max_angle_deg: float = 30.0) -> bool:
    """Whether ``line`` runs across the robot (within ``max_angle_deg`` of world y): folding over it carries each
    pick along x, on its own side of the body."""
    a, b = line_on_table(line, obs)
    d = b - a
    n = float(np.linalg.norm(d))
    return n > 0 and abs(float(d[1])) >= np.cos(np.radians(max_angle_deg)) * n


def line_x_at(line, obs, y_m: float) -> float:
    """World x where ``line`` crosses world y = ``y_m`` (its mean x if it runs along x)."""
    (ax, ay), (bx, by) = line_on_table(line, obs)
    if abs(by - ay) < 1e-9:
        return 0.5 * (ax + bx)
    return float(ax + (y_m - ay) / (by - ay) * (bx - ax))


def long_fold_span(line, seg, obs) -> tuple[float, float] | None:
    """(L, d): the world x where ``line`` crosses the garment's centre, and how far from it the part folded over
    reaches (its farthest outline point); picks and places of the fold span [L - d, L + d]. None: nothing to fold."""
    from perception.camera import pixel_to_table
    from perception.folding import split_mask
    from perception.segmentation import segmentation_from_mask

    if seg.empty:
        return None
    L = line_x_at(line, obs, world_centroid(seg, obs)[1])
    part = segmentation_from_mask(split_mask(seg.mask, line)[1])
    if part.empty:
        return None
    X = pixel_to_table(np.asarray(part.contour, float), obs.intrinsics, obs.T_world_camera)[:, 0]
    return L, float(np.max(np.abs(X - L)))
