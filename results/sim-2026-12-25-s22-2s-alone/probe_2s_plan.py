"""Plan the 2-second fold skill for each P1X,P2X,Y (a line along x at y) and print ok or the failure."""
import sys, numpy as np
import pathlib
sys.path.insert(0, str(pathlib.Path(__file__).resolve().parents[2]))
from world.sim import make_sim_world
from skills import SkillContext
from skills.planning import make_motion_backend
from skills.two_second_fold import TwoSecondFold, TwoSecondFoldAction
from skills.geometry import PlanarPose
from world.types import MATTRESS_TOP_Z_M
w = make_sim_world("tshirt", seed=0)
ctx = SkillContext(robot=w.robot, motion=make_motion_backend(), world=w, garment="tshirt")
z = MATTRESS_TOP_Z_M + 0.005
for args in sys.argv[1:]:
    p1x, p2x, y = map(float, args.split(","))
    try:
        TwoSecondFold().plan(TwoSecondFoldAction(PlanarPose(p1x, y, np.pi, z), PlanarPose(p2x, y, 0.0, z)), ctx)
        print(args, "ok")
    except Exception as e:
        print(args, type(e).__name__, str(e)[:300])
