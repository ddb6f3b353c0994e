"""Plan the 2-second fold skill over a grid of p1 x (rows) and p2 x (columns) for a line along x at each y:

    python results/sim-2026-12-25-s22-2s-alone/probe_2s_grid.py 0.11,0.0 [FIELD=VALUE ...]   (TwoSecondFoldParams)

ok, or the first segment that fails (appr, grsp, lift, over, lay, regr, hang, ...)."""
import sys, time, numpy as np
import pathlib
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2]))
from world.sim import make_sim_world
from skills import SkillContext
from skills.planning import make_motion_backend
from skills.two_second_fold import TwoSecondFold, TwoSecondFoldAction
from skills.geometry import PlanarPose
import dataclasses
from skills.two_second_fold import TwoSecondFoldParams
from world.types import MATTRESS_TOP_Z_M
w = make_sim_world("tshirt", seed=0)
motion = make_motion_backend()
ctx = SkillContext(robot=w.robot, motion=motion, world=w, garment="tshirt")
kw = {k: float(v) for k, v in (a.split('=') for a in sys.argv[2:])}
sk = TwoSecondFold(TwoSecondFoldParams(**kw)) if kw else TwoSecondFold()
z = MATTRESS_TOP_Z_M + 0.005
ys = [float(v) for v in sys.argv[1].split(",")]
for y in ys:
    print("y", y)
    print("p1x\\p2x " + " ".join(f"{x:5.2f}" for x in np.arange(0.16, 0.25, 0.02)))
    for p1x in np.arange(0.56, 0.65, 0.02):
        row = []
        for p2x in np.arange(0.16, 0.25, 0.02):
            a = TwoSecondFoldAction(PlanarPose(p1x, y, np.pi, z), PlanarPose(p2x, y, 0.0, z))
            try:
                plan = sk.plan(a, ctx)
                ok = "ok" if getattr(plan, "ok", True) and not getattr(plan, "error", None) else "x"
            except Exception as e:
                m = str(e)
                ok = {"approach": "appr", "grasp p1": "grsp", "roll pinch": "roll", "lift p1 high": "lift", "over the middle": "over",
                      "lay p1": "lay", "regrasp": "regr", "to hang": "hang", "hang": "hang", "shake": "shak", "put down": "put", "retreat": "retr"}
                ok = next((v for k, v in ok.items() if "2s: " + k in m), m[:5])
            row.append(f"{ok:>5}")
        print(f"{p1x:7.2f} " + " ".join(row), flush=True)
w.close()
