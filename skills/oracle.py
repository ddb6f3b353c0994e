"""Simulation-only oracle poses for each primitive, from ground truth (cloth nodes, keypoints, the camera's mask).

Used by ``python -m skills run``, the benchmark and the simulator tests -- never by a policy. Every function
returns the typed action of its primitive in world coordinates (yaw = push-in direction).
"""

from __future__ import annotations

import numpy as np

from skills.drag import DragAction
from skills.fling import FlingAction
from skills.fling_to_fold import FlingToFoldAction
from skills.fold import FoldAction
from skills.geometry import PlanarPose
from skills.grasp import GraspParams
from skills.move import MoveAction
from skills.pick_and_place import PickAndPlaceAction
from skills.reset import ResetAction
from skills.two_second_fold import TwoSecondFoldAction
from world.types import MATTRESS_TOP_Z_M

MOVE_TARGET_XY = (0.41, -0.01)  # reference move heuristic's "centre before the robot" (derived)
SINGLE_ARM_FOLD_M = 0.2  # fold picks closer than this (on one side of the garment) go to one arm at their middle
FOLD_FLAT_POSE_X_M = {"towel": 0.42, "tshirt": 0.39}  # flat start for folds: far picks within the tilted
# grasp's reach (x <= 0.58 m; the shirt's sleeve tips stick out beside the shoulders)
TWO_SECOND_FLAT_POSE_X_M = 0.37  # the 0.5 m shirt's shoulder (0.62) and hem (0.12) both near the reach band


def cloth_mask(world) -> np.ndarray:
    """(H, W) bool: cloth pixels of the overhead camera without the robot drawn (sim only)."""
    from world import render
    from world.sim.camera import render_scene

    cam = world.camera
    return render_scene(world.scene, cam.renderer, None).ids == render.ID_CLOTH


def coverage(world) -> float:
    """Seen cloth area / flat template area, robot not drawn (the paper's coverage)."""
    cam = world.camera
    tmpl = world.scene.model.template_mask(cam.K, cam.T_world_camera, world.scene.cloth.pose)
    return float(cloth_mask(world).sum() / max(1, tmpl.sum()))


def mask_centre_xy(world) -> np.ndarray:
    """(2,) world centre of the cloth mask: mean of its pixels projected onto the mattress plane."""
    from perception.camera import pixel_to_table

    v, u = np.nonzero(cloth_mask(world))
    p = pixel_to_table(np.stack([u, v], axis=1).astype(float), world.camera.K, world.camera.T_world_camera)
    return p[:, :2].mean(axis=0)


def _nodes(world) -> np.ndarray:
    return world.ground_truth.node_positions()


REACH_BOX_M = ((0.20, 0.58), (-0.32, 0.32))  # (x, y) where both arms reach with the tilted grasp (measured)


def _reachable(X: np.ndarray) -> np.ndarray:
    (x0, x1), (y0, y1) = REACH_BOX_M
    return (X[:, 0] > x0) & (X[:, 0] < x1) & (X[:, 1] > y0) & (X[:, 1] < y1)


def grasp_at(point: np.ndarray, push_dir_xy: np.ndarray, g: GraspParams = GraspParams()) -> PlanarPose:
    """A pose whose push-in ends at ``point``: start the push ``push_in_m`` before it."""
    d = np.asarray(push_dir_xy, dtype=float)
    d = d / max(np.linalg.norm(d), 1e-9)
    xy = np.asarray(point[:2]) - g.push_in_m * d
    return PlanarPose(float(xy[0]), float(xy[1]), float(np.arctan2(d[1], d[0])), float(max(point[2], MATTRESS_TOP_Z_M)))


def _inward(world, p: np.ndarray) -> np.ndarray:
    c = _nodes(world)[:, :2].mean(axis=0)
    return c - p[:2]


FLING_KEYPOINTS = {  # candidate pairs, best first (the towel's short-edge corners fling best: pybullet_cloth.md)
    "tshirt": (("shoulder_left", "shoulder_right"), ("bottom_left", "bottom_right"), ("sleeve_left", "sleeve_right"),
               ("shoulder_left", "bottom_left"), ("shoulder_right", "bottom_right")),
    "towel": (("corner_bottom_left", "corner_top_left"), ("corner_bottom_right", "corner_top_right"),
              ("corner_top_left", "corner_top_right"), ("corner_bottom_left", "corner_bottom_right")),
}
F2F_KEYPOINTS = (("sleeve_left", "bottom_left"), ("sleeve_right", "bottom_right"))


def _kind(world) -> str:
    return world.scene.model.spec.kind


def fling_at(world, a: str, b: str) -> FlingAction:
    """A fling grasping the named keypoints ``a`` and ``b``, each pushed in along the cloth's inward direction."""
    kp = world.ground_truth.keypoints()
    return FlingAction(*(grasp_at(kp[k], _inward(world, kp[k])) for k in (a, b)))


def fling_candidates(world) -> list[FlingAction]:
    """Keypoint pairs (best first) inside the workspace; run them with ``Skill.run_first``."""
    kp = world.ground_truth.keypoints()
    return [fling_at(world, a, b) for a, b in FLING_KEYPOINTS[_kind(world)]
            if all(0.14 < kp[k][0] < 0.66 and abs(kp[k][1]) < 0.48 for k in (a, b))]


def fling(world) -> FlingAction:
    c = fling_candidates(world)
    return c[0] if c else fling_at(world, *FLING_KEYPOINTS[_kind(world)][0])


def fling_to_fold_candidates(world) -> list[FlingToFoldAction]:
    kp = world.ground_truth.keypoints()
    return [FlingToFoldAction(*(grasp_at(kp[k], _inward(world, kp[k])) for k in pair)) for pair in F2F_KEYPOINTS]


def fling_to_fold(world) -> FlingToFoldAction:
    return fling_to_fold_candidates(world)[0]


def fold_line(world, index: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(point, unit direction, unit normal toward the moving side) of the index-th oracle fold line.

    Towel: the far half onto the near half, twice (the second fold carries the crease, i.e. both layers, and
    quarters the area; a left-onto-right second fold would need the left arm at y < -0.2 m, beyond its reach). T-shirt: left third, right third, then the far half toward the robot.
    """
    X = _nodes(world)[:, :2]
    c = mask_centre_xy(world)
    lo, hi = X.min(axis=0), X.max(axis=0)
    if _kind(world) == "towel":
        lines = [(c, np.array([0.0, 1.0]), np.array([1.0, 0.0]))]
    else:
        w = hi[1] - lo[1]
        body = 0.39 * w / max(w, 1e-9)
        lines = [(np.array([c[0], c[1] + body / 6]), np.array([1.0, 0.0]), np.array([0.0, 1.0])),
                 (np.array([c[0], c[1] - body / 6]), np.array([1.0, 0.0]), np.array([0.0, -1.0])),
                 (c, np.array([0.0, 1.0]), np.array([1.0, 0.0]))]
    p, d, n = lines[index % len(lines)]
    return p, d, n


def fold(world, index: int = 0) -> FoldAction:
    """Bimanual fold: the two moving-side nodes farthest from the line near its two ends, mirrored across it."""
    X = _nodes(world)
    p, d, n = fold_line(world, index)
    rel = X[:, :2] - p
    dist, along = rel @ n, rel @ d
    side = (dist > 0.0) & _reachable(X)
    picks = []
    mid = np.median(along[side])
    for half in (along > mid, along <= mid):
        m = side & half
        # the farthest point of that half, nudged toward the extreme end along the line
        score = dist[m] + 0.5 * np.abs(along[m] - mid)
        i = np.flatnonzero(m)[np.argmax(score)]
        picks.append(X[i])
    poses = []
    for q in picks:
        pick = grasp_at(q, -n)
        mirrored = q[:2] - 2 * ((q[:2] - p) @ n) * n
        poses.append((pick, PlanarPose(float(mirrored[0]), float(mirrored[1]), pick.yaw, MATTRESS_TOP_Z_M)))
    (a, pa), (b, pb) = poses
    if np.linalg.norm(a.xy - b.xy) < SINGLE_ARM_FOLD_M:  # both arms side by side would collide: one arm, middle
        m = 0.5 * (picks[0] + picks[1])
        pick = grasp_at(m, -n)
        mirrored = m[:2] - 2 * ((m[:2] - p) @ n) * n
        return FoldAction(pick, PlanarPose(float(mirrored[0]), float(mirrored[1]), pick.yaw, MATTRESS_TOP_Z_M),
                          fold_index=index)
    return FoldAction(a, pa, b, pb, fold_index=index)


def move(world, target_xy=MOVE_TARGET_XY) -> MoveAction:
    """Grasp two nodes on the half facing the target (pushing back toward the centre) and shift by target - centre."""
    X = _nodes(world)
    c = mask_centre_xy(world)
    shift = np.asarray(target_xy, dtype=float) - c
    u = shift / max(np.linalg.norm(shift), 1e-9) if np.linalg.norm(shift) > 1e-3 else np.array([-1.0, 0.0])
    n = np.array([-u[1], u[0]])
    rel = X[:, :2] - c
    a, b = rel @ u, rel @ n
    half = 0.3 * (b.max() - b.min())  # the two picks sit +- 30 % of the lateral extent from the centre line
    picks = []
    for s in (1.0, -1.0):
        band = np.abs(b - s * half) < 0.03
        idx = np.flatnonzero(band)
        # on the half facing the target, halfway to its edge (the edge itself can end beside the robot's body)
        picks.append(X[idx[np.argmin(np.abs(a[idx] - 0.5 * a[idx].max()))]])
    p1, p2 = (grasp_at(q, -u) for q in picks)
    return MoveAction(p1, p2, (float(shift[0]), float(shift[1])))


def drag_candidates(world) -> list[DragAction]:
    """Grasp near the two corners of one side and drag away from the centre: the near side (toward the robot)
    first, then the far, left and right sides."""
    X = _nodes(world)
    c = mask_centre_xy(world)
    rel = X[:, :2] - c
    ok = _reachable(X)
    out = []
    for axis, sgn in ((0, -1.0), (0, 1.0), (1, 1.0), (1, -1.0)):
        other = 1 - axis
        score = [np.where(ok, sgn * rel[:, axis] + s * 0.8 * rel[:, other], -np.inf) for s in (1.0, -1.0)]
        picks = [X[int(np.argmax(sc))] for sc in score]
        p1, p2 = (grasp_at(q, c - q[:2]) for q in picks)
        out.append(DragAction(p1, p2, (float(c[0]), float(c[1]))))
    return out


def drag(world) -> DragAction:
    return drag_candidates(world)[0]


def pick_and_place(world, offset_m: float = 0.10) -> PickAndPlaceAction:
    """Fold the garment's far-left corner (towel) or left sleeve (t-shirt) inward by ``offset_m``; no hold
    (the hold heuristic puts none behind a corner folded inward)."""
    kp = world.ground_truth.keypoints()
    name = "corner_top_left" if _kind(world) == "towel" else "sleeve_left"
    q = kp[name]
    inward = _inward(world, q)
    inward /= np.linalg.norm(inward)
    pick = grasp_at(q, inward)
    place_xy = q[:2] + offset_m * inward
    return PickAndPlaceAction(pick, PlanarPose(float(place_xy[0]), float(place_xy[1]), pick.yaw, MATTRESS_TOP_Z_M))


def two_second_fold(world) -> TwoSecondFoldAction:
    """The classic line at a third of the body width: p1 at the shoulder end (far), p2 at the hem (near)."""
    X = _nodes(world)
    c = mask_centre_xy(world)
    y = c[1] - 0.39 / 6
    near_line = np.abs(X[:, 1] - y) < 0.02
    xs = X[near_line]
    far, near = xs[np.argmax(xs[:, 0])], xs[np.argmin(xs[:, 0])]
    return TwoSecondFoldAction(PlanarPose(float(far[0]) - 0.035, float(y), np.pi, float(far[2])),
                               PlanarPose(float(near[0]) + 0.08, float(y), 0.0, float(near[2])))


def reset(world, rng: np.random.Generator) -> ResetAction:
    """A node near the mask centre (+- 3 cm), grasped from straight above."""
    X = _nodes(world)
    c = mask_centre_xy(world) + rng.uniform(-0.03, 0.03, 2)
    q = X[int(np.argmin(np.linalg.norm(X[:, :2] - c, axis=1)))]
    return ResetAction(PlanarPose(float(q[0]), float(q[1]), float(rng.uniform(-np.pi, np.pi)), float(q[2])))


def candidates(world, primitive: str, index: int = 0, rng: np.random.Generator | None = None) -> list:
    """Oracle actions for ``primitive``, best first (one for the heuristic primitives)."""
    if primitive == "fling":
        return fling_candidates(world)
    if primitive == "fling_to_fold":
        return fling_to_fold_candidates(world)
    if primitive == "fold":
        return [fold(world, index)]
    if primitive == "drag":
        return drag_candidates(world)
    if primitive == "reset":
        return [reset(world, rng if rng is not None else np.random.default_rng(index))]
    return [ORACLES[primitive](world)]


ORACLES = {"fling": fling, "fling_to_fold": fling_to_fold, "fold": fold, "move": move, "drag": drag,
           "pick_and_place": pick_and_place, "two_second_fold": two_second_fold}
