"""Reachability masks M[arm, h, v, u] (paper "Reachability Calibration"): can ``arm`` grasp at network pixel (u, v)
with image angle theta = 2*pi*h/20?

Per pixel: deproject to the mattress plane (``perception.camera.pixel_to_table``), convert theta to a world yaw
(``image_angle_to_world_yaw``), build the reference's final tilted grasp pose (``poses.grasp_sequence``: tool z down,
yaw flip, 0.25 rad tilt, 18 mm push), and ask: inside the workspace box (x, y), the gripper clear of the body and of
the other arm at home by 5 mm (computed from the pose alone, batched), and PlaCo IK converges (one arm, the other at
home). Collisions of the arm's own links depend on the IK branch and are left to the planner's check at run time.
Instead of all 256x192 pixels, a coarse grid (16 px) is evaluated and cells whose corners disagree are split down
to single pixels (a quadtree boundary search; like the paper's, it assumes no holes/islands smaller than a coarse
cell). Each IK is seeded with a solved neighbour (warm start), else with the home posture.

Masks are cached as .npz keyed by a hash of the URDF, collision pairs, camera calibration and grasp parameters. The
default masks are committed under ``skills/motion/data/`` so a fresh clone needs no rebuild; any other setting is
built into the cache dir (``$SPEEDFOLDING_CACHE``, default ``<repo>/cache``, gitignored).

CLI: ``python -m skills.motion.reachability --out masks.png [--rebuild] [--cache-dir DIR]``.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import logging
import os
import sys
import time
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from perception.camera import N_ROTATIONS, image_angle_to_world_yaw, pixel_to_table, rotation_index_to_angle
from skills.motion.poses import grasp_sequence
from world.types import ARMS, HOME_Q, MATTRESS_TOP_Z_M, NET_H, NET_W, PHOXI_T_WORLD_CAMERA, WORKSPACE_M, \
    arm_slice, network_intrinsics

log = logging.getLogger(__name__)
DATA_DIR = Path(__file__).resolve().parent / "data"
REPO_CACHE = Path(__file__).resolve().parents[2] / "cache"
VERSION = 2  # bump when the mask definition or the IK behind it changes


@dataclass(frozen=True)
class MaskParams:
    z_m: float = MATTRESS_TOP_Z_M  # pick height: the garment plane
    coarse_px: int = 16  # first grid step
    collision_margin_m: float = 0.005
    ik_iters: int = 60
    home_fallback: bool = False  # also retry from home when the neighbour-seeded IK fails (2x slower)


def cache_key(planner, params: MaskParams, K=None, T_world_camera=None) -> str:
    K = K or network_intrinsics()
    T = PHOXI_T_WORLD_CAMERA if T_world_camera is None else T_world_camera
    h = hashlib.sha256()
    h.update(Path(planner.urdf).read_bytes())
    h.update(Path(planner.collisions_path).read_bytes())
    h.update(np.asarray(K.K, float).tobytes() + np.asarray(T, float).tobytes())
    h.update(json.dumps({**asdict(params), "version": VERSION, "size": [NET_W, NET_H, N_ROTATIONS],
                         "workspace": WORKSPACE_M, "home": HOME_Q.tolist()}, sort_keys=True).encode())
    return h.hexdigest()[:16]


class _Evaluator:
    """Reachability of one (arm, angle) at single pixels, with warm-started IK.

    ``prepare`` computes, for a batch of pixels, the grasp poses and the gripper's clearance (no IK needed: the
    gripper's pose is fixed by the TCP pose); ``__call__`` then runs the IK for one pixel.
    """

    def __init__(self, planner, arm: str, theta: float, params: MaskParams, K, T_cam):
        self.mp, self.arm, self.params = planner, arm, params
        self.sl = arm_slice(arm)
        v, u = np.mgrid[0:NET_H, 0:NET_W]
        uv = np.c_[u.ravel(), v.ravel()].astype(float)
        self.xyz = pixel_to_table(uv, K, T_cam, params.z_m).reshape(NET_H, NET_W, 3)
        self.yaw = image_angle_to_world_yaw(uv, theta, K, T_cam, params.z_m).reshape(NET_H, NET_W)
        self.val = np.full((NET_H, NET_W), -1, dtype=np.int8)
        self.pre = np.zeros((NET_H, NET_W), dtype=bool)  # passed workspace + gripper clearance
        self.T = np.zeros((NET_H, NET_W, 4, 4))
        self.sol = np.zeros((NET_H, NET_W, 7))
        self.calls = 0

    def prepare(self, points: list[tuple[int, int]]) -> None:
        pts = [p for p in points if self.val[p] < 0]
        if not pts:
            return
        vv, uu = np.array(pts).T
        T = np.array([grasp_sequence(*self.xyz[v, u], self.yaw[v, u])["grasp"] for v, u in pts])
        ws = WORKSPACE_M
        ok = (T[:, 0, 3] >= ws["x"][0]) & (T[:, 0, 3] <= ws["x"][1]) & (T[:, 1, 3] >= ws["y"][0]) & \
             (T[:, 1, 3] <= ws["y"][1])
        if ok.any():
            ok[ok] = self.mp.collisions.gripper_clearance(self.arm, T[ok], HOME_Q) >= self.params.collision_margin_m
        self.T[vv, uu] = T
        self.pre[vv, uu] = ok
        self.val[vv[~ok], uu[~ok]] = 0

    def __call__(self, v: int, u: int, seeds: list[tuple[int, int]]) -> int:
        if self.val[v, u] >= 0:
            return int(self.val[v, u])
        ik = self.mp.ik_solver
        near = [s for s in seeds if self.val[s] == 1][:1]
        tries = []
        if near:  # a seed 1-2 px (3-6 mm) away converges in 1-3 iterations when the pixel is reachable
            gap = max(abs(near[0][0] - v), abs(near[0][1] - u))
            tries.append((self.sol[near[0]], 8 if gap <= 2 else 15 if gap <= 4 else self.params.ik_iters))
        if self.params.home_fallback or not tries:
            tries.append((None, self.params.ik_iters))
        ok = False
        for qs, iters in tries:
            q0 = HOME_Q.copy()
            if qs is not None:
                q0[self.sl] = qs
            self.calls += 1
            ik.max_iters = iters
            r = ik.solve_raw({self.arm: self.T[v, u]}, q0)
            if ik.converged(r):
                ok = True
                self.sol[v, u] = r.q[self.sl]
                break
        self.val[v, u] = int(ok)
        return int(ok)


def _mask_one(planner, arm: str, h: int, params: MaskParams, K, T_cam) -> tuple[np.ndarray, int]:
    ev = _Evaluator(planner, arm, float(rotation_index_to_angle(h)), params, K, T_cam)
    step = params.coarse_px
    us = sorted(set(list(range(0, NET_W, step)) + [NET_W - 1]))
    vs = sorted(set(list(range(0, NET_H, step)) + [NET_H - 1]))
    ev.prepare([(v, u) for v in vs for u in us])
    prev = None
    for i, v in enumerate(vs):  # snake sweep, each node seeded by the previous one and the node above
        row = us if i % 2 == 0 else us[::-1]
        for j, u in enumerate(row):
            seeds = ([prev] if prev else []) + ([(vs[i - 1], u)] if i else [])
            ev(v, u, seeds)
            prev = (v, u)
    cells = [(vs[i], vs[i + 1], us[j], us[j + 1]) for i in range(len(vs) - 1) for j in range(len(us) - 1)]
    uniform = []
    while cells:
        nxt = []
        for v0, v1, u0, u1 in cells:
            corners = [(v0, u0), (v0, u1), (v1, u0), (v1, u1)]
            vals = {int(ev.val[c]) for c in corners}
            if len(vals) == 1:
                uniform.append((v0, v1, u0, u1, vals.pop()))
                continue
            if v1 - v0 <= 1 and u1 - u0 <= 1:
                continue
            vm, um = (v0 + v1) // 2, (u0 + u1) // 2
            new = [(v0, um), (vm, u0), (vm, um), (vm, u1), (v1, um)]
            ev.prepare(new)
            for p in new:
                ev(*p, corners)
            vsplit = [(v0, vm), (vm, v1)] if v1 - v0 > 1 else [(v0, v1)]
            usplit = [(u0, um), (um, u1)] if u1 - u0 > 1 else [(u0, u1)]
            nxt += [(a, b, c, d) for a, b in vsplit for c, d in usplit]
        cells = nxt
    mask = ev.val == 1
    for v0, v1, u0, u1, val in uniform:
        block = ev.val[v0:v1 + 1, u0:u1 + 1]
        mask[v0:v1 + 1, u0:u1 + 1] |= (block < 0) & bool(val)
    return mask, ev.calls


def build_masks(planner, params: MaskParams = MaskParams(), K=None, T_world_camera=None,
                rotations=range(N_ROTATIONS), arms=ARMS) -> np.ndarray:
    """(2, 20, H, W) bool masks (rows of arms/rotations not asked for stay False)."""
    K = K or network_intrinsics()
    T = PHOXI_T_WORLD_CAMERA if T_world_camera is None else T_world_camera
    out = np.zeros((len(ARMS), N_ROTATIONS, NET_H, NET_W), dtype=bool)
    ik = planner.ik_solver
    iters, ik.max_iters = ik.max_iters, params.ik_iters
    try:
        for a in arms:
            for h in rotations:
                out[ARMS.index(a), h], calls = _mask_one(planner, a, h, params, K, T)
                log.info("mask %s h=%d: %d px, %d IK calls", a, h, out[ARMS.index(a), h].sum(), calls)
    finally:
        ik.max_iters = iters
    return out


def default_cache_dir() -> Path:
    return Path(os.environ.get("SPEEDFOLDING_CACHE", REPO_CACHE))


def load_or_build(planner=None, params: MaskParams = MaskParams(), cache_dir: str | Path | None = None,
                  rebuild: bool = False) -> np.ndarray:
    """The masks for this URDF/calibration/params: committed copy, else cache, else built (~1 min) and cached."""
    from skills.motion.planner import planner_for

    planner = planner or planner_for()
    key = cache_key(planner, params)
    name = f"reachability_{key}.npz"
    candidates = [DATA_DIR / name, Path(cache_dir or default_cache_dir()) / name]
    if not rebuild:
        for path in candidates:
            if path.exists():
                with np.load(path) as f:
                    return np.unpackbits(f["bits"])[: int(np.prod(f["shape"]))].reshape(f["shape"]).astype(bool)
    masks = build_masks(planner, params)
    target = candidates[1]
    target.parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(target, bits=np.packbits(masks.ravel()), shape=np.array(masks.shape), key=key)
    return masks


def render_png(masks: np.ndarray, out: str | Path) -> None:
    """A 5x8 grid of tiles (rows: left h 0-9, left h 10-19, right ...); yellow = left, blue = right."""
    import cv2

    tiles = []
    for a, colour in ((0, (0, 220, 255)), (1, (255, 140, 0))):  # BGR
        for h in range(N_ROTATIONS):
            tile = np.full((NET_H, NET_W, 3), 30, np.uint8)
            tile[masks[a, h]] = colour
            cv2.putText(tile, f"{ARMS[a]} h={h}", (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1)
            tiles.append(cv2.copyMakeBorder(tile, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=(90, 90, 90)))
    rows = [np.hstack(tiles[i:i + 5]) for i in range(0, len(tiles), 5)]
    if not cv2.imwrite(str(out), np.vstack(rows)):
        raise OSError(f"cv2.imwrite failed for {out} (does the directory exist? is the suffix .png?)")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skills.motion.reachability", description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="masks.png", help="PNG to write (default masks.png)")
    ap.add_argument("--rebuild", action="store_true", help="rebuild even if a cached copy exists")
    ap.add_argument("--cache-dir", default=None, help=f"cache directory (default {default_cache_dir()})")
    ap.add_argument("--save-default", action="store_true", help="also write the masks to skills/motion/data/")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.WARNING)
    t0 = time.perf_counter()
    from skills.motion.planner import planner_for

    mp = planner_for()
    masks = load_or_build(mp, cache_dir=args.cache_dir, rebuild=args.rebuild)
    if args.save_default:
        DATA_DIR.mkdir(exist_ok=True)
        key = cache_key(mp, MaskParams())
        np.savez_compressed(DATA_DIR / f"reachability_{key}.npz", bits=np.packbits(masks.ravel()),
                            shape=np.array(masks.shape), key=key)
    try:
        render_png(masks, args.out)
    except OSError as e:
        print(f"error: cannot write {args.out}: {e}", file=sys.stderr)
        return 2
    frac = masks.reshape(2, N_ROTATIONS, -1).mean(axis=2)
    print(f"wrote {args.out} ({time.perf_counter() - t0:.1f} s); reachable fraction per angle:")
    for a, arm in enumerate(ARMS):
        print(f"  {arm:5s} " + " ".join(f"{x:.2f}" for x in frac[a]))
    return 0


if __name__ == "__main__":
    sys.exit(main())
