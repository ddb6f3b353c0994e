"""Cloth simulation speed: steps/s and real-time factor per phase, and for a scripted episode per garment.

    python benchmarks/sim_speed.py [--garments tshirt towel] [--self-collision] [--repeats 1]

Phases (raw stepping, freezing off): the cloth flat on the mattress, hanging from one gripper, in a pile.
Episode (defaults, freezing on): reset (grasp, lift, swing, drop, settle), idle arm moves in free space, a two-arm
lift + stretch + swing + lay-down, idle, a two-arm fold, idle; >= 30 s of robot time. The gripper bodies are driven
directly in the cloth phases; idle moves go through SimRobot.execute (joint trajectories, fingerprinted here).
"RTF cloth" = robot time / wall time over the parts that touch the cloth only (reset, lift-swing-lay, fold).
RTF = robot time / CPU seconds of this process: on the shared 2-core machine wall time mostly measures the other
processes (the wall-time figures are printed too). The last line is one JSON object (rtf_<garment> = episode RTF).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import numpy as np

from world.sim import make_sim_world
from world.types import HOME_Q, JointTrajectory

UP = np.array([0.0, 0.0, 1.0])


def phase_rates(garment: str, n_steps: int, **kw) -> dict[str, float]:
    """Steps per wall-second in three phases, physics always stepped (freeze_at_rest off)."""
    w = make_sim_world(garment, freeze_at_rest=False, **kw)
    sc, out = w.scene, {}
    try:
        def rate(fn):  # steps per second of this process's CPU time (the machine is shared) and of wall time
            t, c = time.perf_counter(), time.process_time()
            for _ in range(n_steps):
                fn()
            return n_steps / (time.process_time() - c), n_steps / (time.perf_counter() - t)

        for _ in range(50):
            sc.step()
        out["flat"] = rate(sc.step)
        X = sc.positions()
        corner = X[list(w.model.keypoints.values())[0]]
        sc.grippers["left"].pos = corner.copy()
        sc.close_gripper("left", (corner, (0, 0, 0, 1)))
        sc.drive_grippers({"left": np.array([0.45, 0.0, 0.7])}, 1.0)
        for _ in range(250):
            sc.step()
        out["hanging"] = rate(sc.step)
        sc.open_gripper("left")
        for _ in range(int(1.5 / sc.dt_s)):  # fall and collapse into a pile
            sc.step()
        out["pile"] = rate(sc.step)
        out["dt_s"] = sc.dt_s
        out["nodes"] = w.model.n_nodes
    finally:
        w.close()
    return out


def _joint_move(robot, q_goal, duration_s: float) -> None:
    q0 = robot.joint_positions()
    t = np.arange(0.0, duration_s + 1e-9, robot.control_dt_s)
    s = t / t[-1]
    s = s * s * (3 - 2 * s)
    q = q0 + s[:, None] * (np.asarray(q_goal) - q0)
    tr = JointTrajectory(t, q, np.gradient(q, t, axis=0), label="idle")
    res = robot.execute(JointTrajectory(tr.t_s, tr.q, tr.qd, tr.fingerprint(), "idle"))
    if not res.ok:
        raise RuntimeError(f"idle move failed: {res}")


def _idle(w, duration_s: float, captures: int = 2) -> None:
    """Arm moves away from the cloth (free space) plus camera frames."""
    q_far = HOME_Q + np.r_[0.3, 0.2, 0, -0.2, 0, 0, 0, -0.3, 0.2, 0, -0.2, 0, 0, 0]
    _joint_move(w.robot, q_far, duration_s / 2)
    w.camera.capture()
    _joint_move(w.robot, HOME_Q, duration_s / 2)
    for _ in range(captures - 1):
        w.camera.capture()


def _grasp_two(w, a_pt, b_pt) -> None:
    sc = w.scene
    for arm, pt in (("left", a_pt), ("right", b_pt)):
        above = pt + 0.05 * UP
        sc.grippers[arm].pos = above.copy()
        sc.drive_grippers({arm: pt}, 0.3)
        sc.close_gripper(arm, (pt, (0, 0, 0, 1)))


def episode(garment: str, seed: int = 0, **kw) -> dict[str, float]:
    """Scripted episode; returns robot seconds, wall seconds and per-part wall times."""
    w = make_sim_world(garment, **kw)
    sc, gt, parts = w.scene, w.ground_truth, {}
    t_wall0, t_cpu0, t_rob0 = time.perf_counter(), time.process_time(), w.robot.now()

    def part(name, fn):
        c = time.process_time()
        r0 = w.robot.now()
        fn()
        parts[name] = (round(w.robot.now() - r0, 2), round(time.process_time() - c, 2))

    names = {"tshirt": ("shoulder_left", "shoulder_right", "bottom_left", "sleeve_left"),
             "towel": ("corner_top_left", "corner_top_right", "corner_bottom_left", "corner_top_left")}  # fling, fold
    line = {"tshirt": ("shoulder_left", "shoulder_right", "bottom_left", "bottom_right"),
            "towel": ("corner_top_left", "corner_top_right", "corner_bottom_left", "corner_bottom_right")}
    kind = w.model.spec.kind
    ka, kb, fa, fb = names[kind]
    try:
        part("reset", lambda: w.reset_scene(seed))
        part("idle_1", lambda: _idle(w, 6.0))

        def fling():
            kp = gt.keypoints()
            _grasp_two(w, kp[ka], kp[kb])
            mid = 0.5 * (sc.grippers["left"].pos + sc.grippers["right"].pos)
            y = np.array([0.0, 1.0, 0.0])
            lift = np.array([0.40, mid[1], 0.60])
            sc.drive_grippers({"left": lift + 0.1 * y, "right": lift - 0.1 * y}, 1.0)
            for gap in np.arange(0.22, 0.60, 0.02):  # stretch until taut
                sc.drive_grippers({"left": lift + gap / 2 * y, "right": lift - gap / 2 * y}, 0.04)
                if w.robot.tension() > 0.6:
                    break
            off = {a: sc.grippers[a].pos - lift for a in ("left", "right")}
            fwd = lift + np.array([0.30, 0.0, 0.05])
            sc.drive_grippers({a: fwd + off[a] for a in off}, 0.35)
            back = np.array([0.30, lift[1], 0.08])
            sc.drive_grippers({a: back + off[a] for a in off}, 0.6)
            sc.open_gripper("left")
            sc.open_gripper("right")
            sc.settle()

        part("lift_swing_lay", fling)
        part("idle_2", lambda: _idle(w, 6.0))

        def fold():
            kp = gt.keypoints()
            a0, a1, b0, b1 = (kp[k] for k in line[kind])  # fold line through mid(a0, a1) and mid(b0, b1)
            o, d = 0.5 * (a0 + a1), 0.5 * (b0 + b1) - 0.5 * (a0 + a1)
            d = d[:2] / max(np.linalg.norm(d[:2]), 1e-6)
            _grasp_two(w, kp[fa], kp[fb])

            def mirror(p):
                r = p[:2] - o[:2]
                return np.r_[o[:2] + 2 * (r @ d) * d - r, p[2]]

            start = {a: sc.grippers[a].pos.copy() for a in ("left", "right")}
            goal = {a: mirror(start[a]) for a in start}
            n = 8
            for k in range(1, n + 1):  # half-ellipse arc over the garment
                s = k / n
                sc.drive_grippers({a: start[a] + s * (goal[a] - start[a]) + 0.12 * np.sin(np.pi * s) * UP
                                   for a in goal}, 2.0 / n)
            sc.open_gripper("left")
            sc.open_gripper("right")
            sc.settle()

        part("fold", fold)
        part("idle_3", lambda: _idle(w, 8.0, captures=3))
        while w.robot.now() - t_rob0 < 30.0:
            part(f"idle_{len(parts)}", lambda: _idle(w, 4.0))
        robot_s, wall_s, cpu_s = w.robot.now() - t_rob0, time.perf_counter() - t_wall0, time.process_time() - t_cpu0
        act = [v for k, v in parts.items() if not k.startswith("idle")]
        rtf_active = sum(r for r, _ in act) / max(sum(x for _, x in act), 1e-9)
        return {"robot_s": robot_s, "wall_s": wall_s, "cpu_s": cpu_s, "rtf": robot_s / cpu_s,
                "rtf_wall": robot_s / wall_s, "coverage_end": w.coverage(),
                "rtf_active": rtf_active,
                "sim_steps": sc.sim_steps, "steps": sc.steps, "parts": parts}
    finally:
        w.close()


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--garments", nargs="+", default=["tshirt", "towel"])
    ap.add_argument("--phase-steps", type=int, default=500)
    ap.add_argument("--repeats", type=int, default=1, help="episodes per garment (median reported)")
    ap.add_argument("--skip-phases", action="store_true")
    ap.add_argument("--self-collision", action="store_true", help="self_collision=True (dt 1/1000)")
    args = ap.parse_args(argv)
    kw = {"self_collision": True} if args.self_collision else {}
    figures = {}
    print("RTF = robot time / CPU time of this process (the machine is shared; wall-time RTF in brackets)")
    print(f"{'garment':<14}{'nodes':>6}{'dt':>8}{'flat st/s':>11}{'hang st/s':>11}{'pile st/s':>11}"
          f"{'RTF flat':>13}{'RTF hang':>13}{'RTF pile':>13}")
    for g in [] if args.skip_phases else args.garments:
        r = phase_rates(g, args.phase_steps, **kw)
        dt = r["dt_s"]
        rt = {ph: f"{r[ph][0] * dt:.2f} ({r[ph][1] * dt:.2f})" for ph in ("flat", "hanging", "pile")}
        print(f"{g:<14}{r['nodes']:>6}{dt:>8.4f}{r['flat'][0]:>11.0f}{r['hanging'][0]:>11.0f}{r['pile'][0]:>11.0f}"
              f"{rt['flat']:>13}{rt['hanging']:>13}{rt['pile']:>13}")
        for ph in ("flat", "hanging", "pile"):
            figures[f"rtf_{ph}_{g}"] = round(r[ph][0] * dt, 3)
    print()
    print(f"{'episode':<14}{'robot s':>9}{'cpu s':>8}{'wall s':>8}{'RTF':>7}{'RTF wall':>9}{'RTF cloth':>10}"
          f"{'cov end':>9}  parts (robot s, cpu s)")
    for g in args.garments:
        eps = [episode(g, seed=s, **kw) for s in range(args.repeats)]
        rtfs = [e["rtf"] for e in eps]
        e = eps[int(np.argsort(rtfs)[len(rtfs) // 2])]
        print(f"{g:<14}{e['robot_s']:>9.1f}{e['cpu_s']:>8.1f}{e['wall_s']:>8.1f}{e['rtf']:>7.2f}{e['rtf_wall']:>9.2f}"
              f"{e['rtf_active']:>10.2f}{e['coverage_end']:>9.2f}  {e['parts']}")
        figures[f"rtf_{g}"] = round(float(np.median(rtfs)), 3)
        figures[f"rtf_wall_{g}"] = round(float(np.median([x["rtf_wall"] for x in eps])), 3)
        figures[f"rtf_cloth_parts_{g}"] = round(float(np.median([x["rtf_active"] for x in eps])), 3)
    figures["self_collision"] = bool(args.self_collision)
    figures["load_avg_1min"] = round(os.getloadavg()[0], 2)
    print(json.dumps(figures))


if __name__ == "__main__":
    main()
