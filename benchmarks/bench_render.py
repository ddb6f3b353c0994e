"""Render timings of world/render.py for the 256x192 overhead view.

    python benchmarks/bench_render.py [--repeats 50]

Scenes: a 400-node / 722-triangle crumpled cloth alone, with the YuMi as 20 capsules (joint chain of the URDF at
the home pose and at a pose reaching over the cloth), the mock's crumpled t-shirt, the simulation's flat t-shirt
with the URDF collision primitives the sim camera draws, and the empty mattress. Prints a
table of wall min / median / p90 and median CPU milliseconds and, last, one JSON line. ``numpy_ns_per_elem`` (a 100k-element multiply) says
how busy the shared machine was.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from world.render import Capsule, Renderer, TriMesh
from world.types import HOME_Q, JOINT_NAMES, MATTRESS_TOP_Z_M

LINK_RADII_M = (0.06, 0.06, 0.05, 0.05, 0.045, 0.04, 0.035)  # joint 1->2, 2->7, 7->3, 3->4, 4->5, 5->6, 6->fingers


def cloth(n: int = 20, seed: int = 0) -> TriMesh:
    rng = np.random.default_rng(seed)
    xs, ys = np.meshgrid(np.linspace(0.25, 0.55, n), np.linspace(-0.15, 0.20, n))
    z = MATTRESS_TOP_Z_M + 0.004 + 0.03 * np.abs(np.sin(xs * rng.uniform(20, 40)) * np.cos(ys * rng.uniform(20, 40)))
    nodes = np.c_[xs.ravel(), ys.ravel(), z.ravel()]
    i, j = np.meshgrid(np.arange(n - 1), np.arange(n - 1))
    a = (j * n + i).ravel()
    return TriMesh(nodes, np.vstack([np.c_[a, a + 1, a + n], np.c_[a + 1, a + n + 1, a + n]]))


def robot_capsules(q: np.ndarray) -> list[Capsule]:
    """The YuMi's joint chain (pinocchio on world/yumi/yumi.urdf) as 20 capsules: 2 x (7 links + 2 fingers) + body."""
    import pinocchio as pin

    from world.yumi import URDF_PATH

    model = pin.buildModelFromUrdf(str(URDF_PATH))
    data = model.createData()
    q_full = pin.neutral(model)
    q_full[[model.idx_qs[model.getJointId(n)] for n in JOINT_NAMES]] = q
    pin.framesForwardKinematics(model, data, q_full)
    caps = [Capsule(np.array([0.0, 0.0, 0.1]), np.array([0.0, 0.0, 0.45]), 0.12),
            Capsule(np.array([0.0, -0.1, 0.45]), np.array([0.0, 0.1, 0.45]), 0.08)]
    for s in ("l", "r"):
        chain = [data.oMi[model.getJointId(f"yumi_joint_{k}_{s}")].translation for k in (1, 2, 7, 3, 4, 5, 6)]
        fingers = [data.oMi[model.getJointId(f"gripper_{s}_joint{m}")].translation for m in ("", "_m")]
        chain.append((fingers[0] + fingers[1]) / 2)
        caps += [Capsule(a, b, r) for a, b, r in zip(chain[:-1], chain[1:], LINK_RADII_M)]
        tcp = data.oMf[model.getFrameId("left_tcp" if s == "l" else "right_tcp")].translation
        caps += [Capsule(f, f + (tcp - chain[-1]), 0.008) for f in fingers]
    return caps


def timeit(fn, repeats: int) -> tuple[float, float, float, float]:
    """Wall min, median, p90 and the median process CPU time, in milliseconds. On a shared machine the CPU time and
    the minimum are the least disturbed by other processes."""
    fn()
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return tuple(float(x) * 1e3 for x in (np.min(wall), np.median(wall), np.percentile(wall, 90), np.median(cpu)))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=50)
    args = ap.parse_args()
    r = Renderer()
    c = cloth()
    reach = HOME_Q.copy()
    reach[[1, 8]] += 0.5  # shoulders forward: the forearms over the cloth
    reach[[4, 11]] -= 0.6
    home_caps, reach_caps = robot_capsules(HOME_Q), robot_capsules(reach)
    from world.mock import make_mock_world

    mock = make_mock_world("tshirt", fk=lambda q: {}, home_q=np.zeros(14))
    mock.garment.crumple(np.random.default_rng(3))
    shirt = TriMesh(mock.garment.nodes(), mock.garment.model.triangles)
    scenes = {
        "empty mattress": lambda: r.render(),
        "cloth 400 nodes": lambda: r.render([c]),
        "cloth + robot home (20 capsules)": lambda: r.render([c], home_caps),
        "cloth + robot reaching (20 capsules)": lambda: r.render([c], reach_caps),
        f"mock t-shirt ({len(shirt.nodes)} nodes)": lambda: r.render([shirt]),
    }
    try:  # the simulation's own scene: its cloth mesh and the URDF collision primitives at home
        from world.backends import make_world

        sim = make_world("sim", garment="tshirt")
        sim.connect()
        sim.camera.frame()
        sim_caps, sim_boxes = sim.camera._robot.shapes()
        sim_cloth = TriMesh(sim.camera.scene.positions(), sim.camera.scene.model.triangles)
        sim.close()
        name = f"sim t-shirt + YuMi ({len(sim_caps)} spheres, {len(sim_boxes)} boxes)"
        scenes[name] = lambda: r.render([sim_cloth], sim_caps, sim_boxes)
    except Exception as e:  # noqa: BLE001  the benchmark still runs without PyBullet
        print(f"(sim scene skipped: {type(e).__name__}: {e})")
    x = np.random.default_rng(0).random(100_000)
    t0 = time.perf_counter()
    for _ in range(200):
        x * x
    ns_per_elem = (time.perf_counter() - t0) / 200 / len(x) * 1e9
    out = {"numpy_ns_per_elem": round(ns_per_elem, 3)}
    print(f"{'scene':46s} {'min ms':>7s} {'median ms':>10s} {'p90 ms':>7s} {'cpu ms':>7s} {'robot px':>9s}")
    for name, fn in scenes.items():
        lo, med, p90, cpu = timeit(fn, args.repeats)
        robot_px = int((fn().ids == 2).sum())
        print(f"{name:46s} {lo:7.2f} {med:10.2f} {p90:7.2f} {cpu:7.2f} {robot_px:9d}")
        out[name] = {"min_ms": round(lo, 3), "median_ms": round(med, 3), "cpu_median_ms": round(cpu, 3)}
    print(f"(numpy 100k multiply: {ns_per_elem:.2f} ns/element; machine shared)")
    print(json.dumps(out))


if __name__ == "__main__":
    main()
