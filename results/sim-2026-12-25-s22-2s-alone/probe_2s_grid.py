"""Plan the 2-second fold skill (planning only, no cloth moved) for lines along world x: p1 at P1X, p2 at P2X, at y.

    python results/sim-2026-12-25-s22-2s-alone/probe_2s_grid.py --y 0.11,0.0 [--p1 0.52,0.64] [--p2 0.20,0.30] \
        [--param FIELD=VALUE ...]                      # a grid per y, rows p1 x, columns p2 x, 2 cm steps
    python results/sim-2026-12-25-s22-2s-alone/probe_2s_grid.py --point 0.56,0.20,0.11 ...   # single lines, in full

Each cell: ok, or the first segment that fails (appr, grsp, roll, lift, over, lay, regr, hang, shak, put, retr);
``--param`` sets a ``skills.two_second_fold.TwoSecondFoldParams`` field.
"""
import argparse
import pathlib
import sys

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2]))
from skills import SkillContext  # noqa: E402
from skills.geometry import PlanarPose  # noqa: E402
from skills.planning import make_motion_backend  # noqa: E402
from skills.two_second_fold import TwoSecondFold, TwoSecondFoldAction, TwoSecondFoldParams  # noqa: E402
from world.sim import make_sim_world  # noqa: E402
from world.types import MATTRESS_TOP_Z_M  # noqa: E402

SEGMENTS = {"approach": "appr", "grasp p1": "grsp", "roll pinch": "roll", "lift p1 high": "lift",
            "over the middle": "over", "lay p1": "lay", "regrasp": "regr", "to hang": "hang", "hang": "hang",
            "shake": "shak", "put down": "put", "retreat": "retr"}


def floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--y", type=floats, default=[])
    ap.add_argument("--p1", type=floats, default=[0.52, 0.64], help="LO,HI of p1 x (m)")
    ap.add_argument("--p2", type=floats, default=[0.20, 0.30], help="LO,HI of p2 x (m)")
    ap.add_argument("--point", type=floats, action="append", default=[], metavar="P1X,P2X,Y")
    ap.add_argument("--param", action="append", default=[], metavar="FIELD=VALUE")
    a = ap.parse_args()
    skill = TwoSecondFold(TwoSecondFoldParams(**{k: float(v) for k, v in (kv.split("=") for kv in a.param)}))
    world = make_sim_world("tshirt", seed=0)
    ctx = SkillContext(robot=world.robot, motion=make_motion_backend(), world=world, garment="tshirt")
    z = MATTRESS_TOP_Z_M + 0.005

    def plan(p1x: float, p2x: float, y: float) -> str:
        try:
            skill.plan(TwoSecondFoldAction(PlanarPose(p1x, y, np.pi, z), PlanarPose(p2x, y, 0.0, z)), ctx)
            return "ok"
        except Exception as e:  # a refusal names its segment
            return f"{type(e).__name__}: {e}"

    try:
        for p1x, p2x, y in a.point:
            print(f"{p1x},{p2x},{y}", plan(p1x, p2x, y)[:300], flush=True)
        cols = np.arange(a.p2[0], a.p2[1] + 1e-9, 0.02)
        for y in a.y:
            print(f"y {y}\np1x\\p2x " + " ".join(f"{x:5.2f}" for x in cols))
            for p1x in np.arange(a.p1[0], a.p1[1] + 1e-9, 0.02):
                cells = []
                for p2x in cols:
                    m = plan(p1x, p2x, y)
                    cells.append("ok" if m == "ok" else next((v for k, v in SEGMENTS.items() if "2s: " + k in m), m[:5]))
                print(f"{p1x:7.2f} " + " ".join(f"{c:>5}" for c in cells), flush=True)
    finally:
        world.close()


if __name__ == "__main__":
    main()
