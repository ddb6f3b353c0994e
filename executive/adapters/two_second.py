"""Where the 2-second fold's ends may lie for our arms: the x band, the inward move of a line longer than it, the
x-only shift into it (used by the perception facade, which plans the 2-second fold's action)."""

from __future__ import annotations

import numpy as np

# The 2-second fold's lay-down (p2) and grasp (p1) must lie in this world-x band (m): the skill plans for a line on
# the robot's left (y 0.11 m) with p2 at x 0.20-0.24 and p1 at 0.56-0.62 (14 of 15 probed pairs; nearer the body
# the lay-down self-collides, beyond 0.62 the grasp does not reach; results/sim-2026-12-25-s22-2s-alone).
TWO_SECOND_X_M = (0.20, 0.62)
# The simulated shirt's 2s line spans 0.47-0.53 m in x from shoulder to hem, longer than that band, so no shift could
# bring both ends into it and the fold never ran (0 of 23 saved shirts, twenty-second session). Then p1 and p2 move
# inward along the line, just enough for the band less this margin: p1 at most TWO_SECOND_P1_INSET_MAX_M (still the
# shoulder; skills.oracle grasps 3.5 cm inside), p2 the rest, up to TWO_SECOND_INSET_MAX_M in all (the shoulder is
# laid that far above the hem; the oracle lays it 8 cm above).
TWO_SECOND_BAND_MARGIN_M = 0.01
TWO_SECOND_P1_INSET_MAX_M = 0.035
TWO_SECOND_INSET_MAX_M = 0.13


def x_of(pose) -> float:
    return float(pose.x if hasattr(pose, "x") else pose[0])


def two_second_insets(p1_xy, p2_xy) -> tuple[float, float] | None:
    """Distances (m) to move p1 and p2 inward along their line so that their x extent fits ``TWO_SECOND_X_M`` less
    the margin: (0, 0) when it fits already, None when more than ``TWO_SECOND_INSET_MAX_M`` would be needed."""
    d = np.asarray(p2_xy, float) - np.asarray(p1_xy, float)
    length = float(np.linalg.norm(d))
    ux = abs(d[0]) / length if length > 1e-9 else 0.0
    excess = abs(d[0]) - (TWO_SECOND_X_M[1] - TWO_SECOND_X_M[0] - TWO_SECOND_BAND_MARGIN_M)
    if excess <= 0.0:
        return 0.0, 0.0
    total = excess / ux
    if total > TWO_SECOND_INSET_MAX_M + 1e-9:
        return None
    first = min(total, TWO_SECOND_P1_INSET_MAX_M)
    return first, total - first


def two_second_shift(action) -> float:
    """World-x shift (m, rounded up to 5 mm) that brings the 2-second fold's p1 and p2 into ``TWO_SECOND_X_M``; 0
    when they are in it, or when no shift fits both."""
    xs = [x_of(q) for q in (action.pose_1, action.pose_2)]
    lo, hi = TWO_SECOND_X_M
    need = lo - min(xs) if min(xs) < lo else (hi - max(xs) if max(xs) > hi else 0.0)
    if need == 0.0 or not (lo <= min(xs) + need and max(xs) + need <= hi):
        return 0.0
    return float(np.sign(need) * np.ceil(abs(need) / 0.005 - 1e-9) * 0.005)
