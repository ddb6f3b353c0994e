"""After the fold and the judge's 3 s settle, does the towel still move? The cloth is unfrozen (the simulator
freezes it once its mean node speed < 1 cm/s and max < 10 cm/s for 3 checks) and left 30 s more; prints the
highest node (cm above the mattress) and the largest node speed (mm/s) over each interval.

    python results/settle-probe-s22/settle_probe.py "results/handover-states-towel-jitter/*.npz" 0 5
"""
import sys, glob, json, pathlib, numpy as np
ROOT = pathlib.Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT)); sys.path.insert(0, str(ROOT / "benchmarks"))
import flat_fold as ff
import executive.bench.episode as ep
from world.types import MATTRESS_TOP_Z_M

orig = ep.judge
log = []
def judge(world, perception, garment, instruction, motion=None):
    v, png = orig(world, perception, garment, instruction, motion)
    gt = world.ground_truth
    import dataclasses
    sc = world.robot.scene
    sc.params = dataclasses.replace(sc.params, freeze_at_rest=False)
    sc.unfreeze()
    trace = []
    prev = gt.node_positions()
    t = 3.0
    for extra in (1, 2, 4, 8, 15):
        world.robot.wait(extra)
        now = gt.node_positions()
        t += extra
        trace.append((t, round(float(now[:, 2].max() - MATTRESS_TOP_Z_M) * 100, 2),
                      round(float(np.linalg.norm(now - prev, axis=1).max() / extra) * 1000, 3)))
        prev = now
    log.append({"success": v.get("success"), "h3": round(v.get("height_max_m", 0) * 100, 2), "trace": trace,
                "reasons": v.get("reasons")})
    print(json.dumps(log[-1]), flush=True)
    return v, png
ep.judge = judge
files = sorted(glob.glob(sys.argv[1]))[int(sys.argv[2]):int(sys.argv[3])]
starts = [ff.load_state(pathlib.Path(f), None) for f in files]
from skills.planning import make_motion_backend; motion = make_motion_backend()
settings = ff.fold_settings("towel", {}, {})
for label, g, pose, nodes in starts:
    ff.run_one(g, pose, settings, motion, None, False, nodes, None)
