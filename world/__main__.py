"""``python -m world show --garment tshirt --out scene.png``: the camera's grey and depth views and a side view.

Options: ``--seed N`` (reset seed), ``--flat`` (garment laid flat instead of the dropped reset state),
``--param key=value`` (SimParams fields or ``garment_<spec field>``, repeatable). Bad input: message, exit code 2.
"""

from __future__ import annotations

import argparse
import ast
import sys

import numpy as np

from world.errors import WorldError

SIDE_EYE_M, SIDE_TARGET_M = (1.30, -0.80, 0.62), (0.36, 0.0, 0.16)  # in front of the robot, to its right


def look_at(eye, target, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """T_world_camera of an optical frame (z forward, x right, y down) at ``eye`` looking at ``target``."""
    z = np.asarray(target, float) - np.asarray(eye, float)
    z /= np.linalg.norm(z)
    x = np.cross(z, up)
    x /= np.linalg.norm(x)
    T = np.eye(4)
    T[:3, :3] = np.stack([x, np.cross(z, x), z], axis=1)
    T[:3, 3] = eye
    return T


def _parse_params(items: list[str]) -> dict:
    out = {}
    for it in items:
        if "=" not in it:
            raise WorldError(f"--param {it!r}: expected key=value")
        k, v = it.split("=", 1)
        try:
            out[k] = ast.literal_eval(v)
        except (ValueError, SyntaxError):
            out[k] = v
    return out


def _label(img, text):
    import cv2

    cv2.putText(img, text, (6, 16), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def show(args) -> int:
    import cv2

    from world.render import Renderer
    from world.sim import make_sim_world
    from world.sim.camera import furniture_boxes, render_scene
    from world.types import CameraIntrinsics

    world = make_sim_world(args.garment, seed=args.seed, **_parse_params(args.param))
    try:
        if not args.flat:
            world.reset_scene(args.seed)
        obs = world.camera.capture()
        cov = world.coverage()
        scale = 2
        gray = cv2.resize(obs.gray, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        gray = cv2.cvtColor(gray, cv2.COLOR_GRAY2BGR)
        d = obs.depth_m
        valid = d > 0
        lo, hi = (np.percentile(d[valid], [1, 99]) if valid.any() else (0.9, 1.1))
        dn = np.clip((d - lo) / max(hi - lo, 1e-6), 0, 1)
        depth = cv2.applyColorMap((255 * (1 - dn)).astype(np.uint8), cv2.COLORMAP_VIRIDIS)
        depth[~valid] = 0
        depth = cv2.resize(depth, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
        K_side = CameraIntrinsics(fx=820.0, fy=820.0, cx=511.5, cy=255.5, width=1024, height=512)
        side_view = Renderer(K_side, look_at(SIDE_EYE_M, SIDE_TARGET_M), plane=None)
        side = render_scene(world.scene, side_view, world.camera.robot_geometry(), furniture_boxes())
        side = cv2.cvtColor(side.gray, cv2.COLOR_GRAY2BGR)
        _label(gray, f"grey 256x192  {args.garment}  coverage {cov:.2f}")
        _label(depth, f"depth {lo:.3f}-{hi:.3f} m (near = bright)")
        _label(side, f"side view  t = {world.robot.now():.2f} s robot time")
        img = np.vstack([np.hstack([gray, depth]), side])
        if not cv2.imwrite(args.out, img, [cv2.IMWRITE_PNG_COMPRESSION, 9]):
            print(f"error: could not write {args.out}", file=sys.stderr)
            return 2
        print(f"wrote {args.out}: {args.garment}, seed {args.seed}, coverage {cov:.3f}, "
              f"{world.model.n_nodes} nodes, robot time {world.robot.now():.2f} s")
    finally:
        world.close()
    return 0


def main(argv: list[str] | None = None) -> int:
    from world.garments import garment_names

    ap = argparse.ArgumentParser(prog="python -m world", description="Look at the simulated world.")
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("show", help="write the camera's grey + depth views and a side view to a PNG")
    s.add_argument("--garment", default="tshirt", help=f"one of: {', '.join(garment_names())}")
    s.add_argument("--out", default="scene.png")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--flat", action="store_true", help="lay the garment flat instead of the reset drop")
    s.add_argument("--param", action="append", default=[], metavar="KEY=VALUE")
    args = ap.parse_args(argv)
    try:
        return show(args)
    except (WorldError, TypeError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
