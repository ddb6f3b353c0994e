"""The turn before folding (not in the paper): a garment lying deeper in world x than our arms' fold reach band (a
smoothed towel along x) is turned about its centre to lie across the robot, with the same two-arm ``Move`` as any
move (``MoveAction.turn_rad``). Its parameters are ``skills.instruction_fold.InstructionFoldParams``' ``turn_*``
fields; ``skills.instruction_fold`` runs it before the first line, the trees' ``PlanTurnForFolding`` likewise.
"""

from __future__ import annotations

import numpy as np

from skills.geometry import PlanarPose
from skills.move import MoveAction


def plan_turn(seg, obs, params=None) -> tuple[list[MoveAction], str]:
    """The turns that make the garment shallowest in world x before folding: ([the short way round, the other
    sense], '') or ([], why no turn). From the mask alone (its pixels on the mattress plane; a real robot does the
    same with its camera): the turn angle is searched in 2 deg steps (a principal axis is ill-defined for a t-shirt,
    whose sleeves and body span about the same), the hands hold the axis that ends up along y. ``params``: an
    ``InstructionFoldParams`` (None: its defaults)."""
    import cv2

    from perception.camera import pixel_to_table
    from skills.instruction_fold import InstructionFoldParams
    from skills.pixels import FOLD_REACH_BOX_M

    params = InstructionFoldParams() if params is None else params
    vs, us = np.nonzero(seg.mask)
    if len(us) < 50:
        return [], f"mask too small to turn ({len(us)} px)"
    P = pixel_to_table(np.stack([us, vs], axis=1).astype(float), obs.intrinsics, obs.T_world_camera)[:, :2]
    c = P.mean(axis=0)
    d = P - c
    band = FOLD_REACH_BOX_M[0][1] - FOLD_REACH_BOX_M[0][0]
    depth = float(np.ptp(d[:, 0]))
    if depth <= band:
        return [], f"the garment lies {depth:.2f} m deep in x, inside the fold reach band ({band:.2f} m)"
    angles = np.radians(np.arange(-88.0, 92.0, 2.0))  # (-pi/2, pi/2]
    hull = cv2.convexHull(d.astype(np.float32)).reshape(-1, 2).astype(float)  # the extents are the hull's
    depths = np.ptp(np.cos(angles)[:, None] * hull[None, :, 0] - np.sin(angles)[:, None] * hull[None, :, 1], axis=1)
    k = int(np.argmin(depths + 1e-6 * np.abs(angles)))  # the smallest turn among equals
    turn, after = float(angles[k]), float(depths[k])
    if depth - after < params.turn_min_gain_m:
        return [], (f"a {np.degrees(turn):.0f} deg turn would make the garment only {depth - after:.2f} m shallower "
                    f"({depth:.2f} -> {after:.2f} m)")
    axis = np.array([np.sin(turn), np.cos(turn)])  # the direction the turn lays along world y
    proj = d @ axis
    off = params.turn_grasp_ratio * float(np.ptp(proj))
    mid = c + axis * 0.5 * (proj.max() + proj.min())
    picks = []
    for s_ in (-1.0, 1.0):  # the mask point nearest mid + s * off * axis (the hands must pinch cloth)
        j = int(np.argmin(np.linalg.norm(P - (mid + s_ * off * axis), axis=1)))
        picks.append(PlanarPose(float(P[j, 0]), float(P[j, 1]), np.pi))
    shift = tuple(0.0 if goal is None else float(np.clip(goal - c[k], -0.1, 0.1))
                  for k, goal in enumerate((params.turn_centre_x_m, params.centre_y_m)))
    other = turn - np.sign(turn) * np.pi  # turn != 0 here: a zero turn gains nothing
    return [MoveAction(picks[0], picks[1], shift, t, (float(c[0]), float(c[1]))) for t in (turn, other)], ""
