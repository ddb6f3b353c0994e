"""``python -m skills run PRIMITIVE --garment tshirt --seed 0 --out strip.png``: run one primitive in the simulator.

Poses come from the ground-truth oracle (skills/oracle.py). The garment starts crumpled (the paper's reset) for
fling, fling_to_fold and reset, flat otherwise (moved away from the robot for move). Writes a before/after strip
(camera grey view, grasp poses drawn in the before image) and prints the SkillResult. Bad input: one message,
exit code 2.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

import numpy as np

CRUMPLED = ("fling", "fling_to_fold", "reset")
PRIMITIVES = ("fling", "fling_to_fold", "pick_and_place", "drag", "fold", "move", "two_second_fold", "reset", "home")


def setup_scene(world, primitive: str, seed: int) -> None:
    from world.garments import FlatPose

    if primitive in CRUMPLED:
        world.reset_scene(seed)
    elif primitive == "move":
        world.lay_flat(FlatPose(x_m=0.53, y_m=0.10))
    elif primitive in ("fold", "pick_and_place", "two_second_fold"):
        from skills.oracle import FOLD_FLAT_POSE_X_M, TWO_SECOND_FLAT_POSE_X_M

        x_m = FOLD_FLAT_POSE_X_M.get(world.model.spec.kind, 0.42)
        world.lay_flat(FlatPose(x_m=TWO_SECOND_FLAT_POSE_X_M if primitive == "two_second_fold" else x_m))
    else:
        world.lay_flat()


def oracle_actions(world, primitive: str, rng, fold_index: int = 0) -> list:
    """Candidate actions, best first (Skill.run_first executes the first that plans)."""
    from skills import oracle
    from skills.home import HomeAction

    if primitive == "home":
        return [HomeAction()]
    return oracle.candidates(world, primitive, fold_index, rng)


def _poses(action) -> list:
    from skills.geometry import PlanarPose

    return [v for v in vars(action).values() if isinstance(v, PlanarPose)] if action is not None else []


def _panel(world, gray: np.ndarray, label: str, poses=()) -> np.ndarray:
    import cv2

    from perception.camera import world_to_pixel

    img = cv2.cvtColor(cv2.resize(gray, None, fx=2, fy=2, interpolation=cv2.INTER_NEAREST), cv2.COLOR_GRAY2BGR)
    K, T = world.camera.K, world.camera.T_world_camera
    for k, p in enumerate(poses):
        a = world_to_pixel(np.array([[p.x, p.y, p.z]]), K, T)[0] * 2
        b = world_to_pixel(np.array([[p.x + 0.04 * np.cos(p.yaw), p.y + 0.04 * np.sin(p.yaw), p.z]]), K, T)[0] * 2
        col = [(0, 0, 255), (255, 0, 0), (0, 200, 0), (0, 200, 255)][k % 4]
        cv2.circle(img, tuple(int(round(c)) for c in a), 5, col, 2)
        cv2.arrowedLine(img, tuple(int(round(c)) for c in a), tuple(int(round(c)) for c in b), col, 2, tipLength=0.3)
    cv2.putText(img, label, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1, cv2.LINE_AA)
    return img


def run_instruction(args) -> int:
    """``fold --instruction NAME``: the whole instruction from the flat garment where the world lays it."""
    import cv2

    from skills import SkillContext
    from skills.instruction_fold import fold_instruction
    from skills.oracle import coverage
    from skills.planning import make_motion_backend
    from world.sim import make_sim_world

    world = make_sim_world(args.garment, seed=args.seed, self_collision=args.self_collision)
    ctx = SkillContext(robot=world.robot, motion=make_motion_backend(), rng=np.random.default_rng(args.seed),
                       world=world, garment=args.garment)
    world.lay_flat()
    cov0 = coverage(world)
    w0 = time.perf_counter()
    rep = fold_instruction(ctx, args.instruction)
    wall = time.perf_counter() - w0
    cov1 = coverage(world)
    panels = [_panel(world, g, f"{'flat' if k == 0 else f'after line {k}'}: {a} px")
              for k, (g, a) in enumerate(zip(rep.frames, rep.area_px))]
    cv2.imwrite(args.out, np.hstack(panels))
    status = "ok" if rep.ok else "FAILED"
    print(f"fold instruction {rep.instruction} (alternative {rep.alternative}) on {args.garment}: {status}")
    for ln in rep.lines:
        r = ln.result
        moves = ", ".join(f"move {m.status} {m.robot_time_s:.1f} s" for m in ln.moves) or "no move"
        print(f"  line {ln.index}: {'ok' if ln.ok else 'FAILED ' + ln.message[:160]}; {moves}; "
              + (f"fold candidate {r.details.get('candidate')} {r.robot_time_s:.1f} s" if r else "no fold")
              + "".join(f"; then single-arm {e.status} {e.reason.value} {e.robot_time_s:.1f} s" for e in ln.extra))
    a0 = rep.area_px[0]
    print("  mask area / flat: " + " -> ".join(f"{a / a0:.2f}" for a in rep.area_px)
          + f"; coverage {cov0:.3f} -> {cov1:.3f}; robot {rep.robot_time_s:.1f} s, wall {wall:.0f} s; strip {args.out}")
    print(json.dumps({"primitive": "fold", "instruction": rep.instruction, "ok": rep.ok,
                      "lines_ok": sum(ln.ok for ln in rep.lines), "area_ratio": [round(a / a0, 3) for a in rep.area_px],
                      "robot_s": round(rep.robot_time_s, 2), "wall_s": round(wall, 1)}))
    world.close()
    return 0 if rep.ok else 1


def run(args) -> int:
    import cv2

    if args.instruction:
        return run_instruction(args)

    from skills import SkillContext, make_skill
    from skills.home import Home, HomeAction
    from skills.oracle import coverage
    from skills.planning import make_motion_backend
    from world.sim import make_sim_world

    world = make_sim_world(args.garment, seed=args.seed, self_collision=args.self_collision)
    rng = np.random.default_rng(args.seed)
    ctx = SkillContext(robot=world.robot, motion=make_motion_backend(), rng=rng, world=world, garment=args.garment)
    setup_scene(world, args.primitive, args.seed)
    cov0 = coverage(world)
    obs0 = world.camera.capture()
    actions = oracle_actions(world, args.primitive, rng, args.fold_index)
    skill = make_skill(args.primitive)
    w0 = time.perf_counter()
    res = skill.run_first(actions, ctx)
    action = actions[res.details.get("candidate", 0)] if actions else None
    wall = time.perf_counter() - w0
    home = Home().run(HomeAction(), ctx) if args.primitive != "home" else None
    if home is not None and not home.ok:
        print(f"  (home afterwards failed: {home.reason.value} {home.message[:120]})")
    cov1 = coverage(world)
    obs1 = world.camera.capture()
    status = "ok" if res.ok else f"FAILED {res.reason.value}"
    strip = np.hstack([_panel(world, obs0.gray, f"before: coverage {cov0:.2f}", _poses(action)),
                       _panel(world, obs1.gray, f"after {args.primitive} ({status}): coverage {cov1:.2f}")])
    cv2.imwrite(args.out, strip)
    print(f"{args.primitive} on {args.garment} seed {args.seed}: {status} {res.message}")
    print("  robot time per phase: " + ", ".join(f"{k} {v:.2f} s" for k, v in res.phase_s.items())
          + f" (total {res.robot_time_s:.2f} s); wall {wall:.1f} s")
    print(f"  coverage {cov0:.3f} -> {cov1:.3f}; holding {res.holding}; strip {args.out}")
    for k, why in enumerate(res.details.get("rejected", [])):
        print(f"  candidate {k} rejected: {why[:160]}")
    print(json.dumps({"primitive": args.primitive, "ok": res.ok, "reason": res.reason.value,
                      "robot_s": round(res.robot_time_s, 3), "wall_s": round(wall, 2),
                      "coverage_before": round(cov0, 4), "coverage_after": round(cov1, 4)}))
    world.close()
    return 0 if res.ok else 1


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m skills", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="run one primitive in the simulator with oracle poses")
    r.add_argument("primitive", help=f"one of: {', '.join(PRIMITIVES)}")
    r.add_argument("--garment", default="tshirt")
    r.add_argument("--seed", type=int, default=0)
    r.add_argument("--fold-index", type=int, default=0, help="fold: which oracle folding line")
    r.add_argument("--instruction", default="",
                   help="fold: run this whole instruction (e.g. tshirt) with perception in the loop")
    r.add_argument("--self-collision", action="store_true",
                   help="cloth self-collision (dt 1/1000, slower): folded layers rest on each other")
    r.add_argument("--out", default="strip.png")
    args = ap.parse_args(argv)
    if args.primitive not in PRIMITIVES:
        print(f"error: unknown primitive {args.primitive!r}; valid choices: {', '.join(PRIMITIVES)}", file=sys.stderr)
        return 2
    from world.garments import garment_names

    if args.garment not in garment_names():
        print(f"error: unknown garment {args.garment!r}; valid choices: {', '.join(garment_names())}",
              file=sys.stderr)
        return 2
    if args.instruction and args.primitive != "fold":
        print("error: --instruction only applies to fold", file=sys.stderr)
        return 2
    return run(args)


if __name__ == "__main__":
    sys.exit(main())
