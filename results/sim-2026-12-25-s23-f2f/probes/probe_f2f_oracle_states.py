"""Oracle F2F on saved states: sleeve grasp moved from the cuff toward the shoulder by F. probe4.py F STATE..."""
import sys, json, numpy as np
sys.path.insert(0, ".")
from skills import SkillContext, make_skill
from skills.home import Home, HomeAction
from skills.fling_to_fold import FlingToFoldAction
from skills.planning import make_motion_backend
from skills.oracle import coverage, grasp_at, _inward
from world.sim import make_sim_world
from executive.bench.fold_success import fold_target, partial_fold_errors
from executive.bench.episode import load_handover
target = fold_target("tshirt", "trees/instructions/tshirt.yaml")
f = float(sys.argv[1])
world = make_sim_world("tshirt", seed=0)
for st in sys.argv[2:]:
    world.lay_nodes(load_handover(st)["nodes"])
    ctx = SkillContext(robot=world.robot, motion=make_motion_backend(), rng=np.random.default_rng(0), world=world, garment="tshirt")
    kp = world.ground_truth.keypoints()
    acts = []
    for side in ("left", "right"):
        s = (1 - f) * kp[f"sleeve_{side}"] + f * kp[f"shoulder_{side}"]
        c = kp[f"bottom_{side}"]
        acts.append(FlingToFoldAction(grasp_at(s, _inward(world, kp[f"sleeve_{side}"])), grasp_at(c, _inward(world, c))))
    res = make_skill("fling_to_fold").run_first(acts, ctx)
    Home().run(HomeAction(), ctx)
    nodes = world.ground_truth.node_positions()
    errs = {alt: partial_fold_errors(target, alt, 1, nodes) for alt in (0, 1)}
    alt = min(errs, key=lambda k: max(errs[k].values())); e = errs[alt]
    k = max(e, key=e.get)
    print(json.dumps({"state": st.split("/")[-1], "raise": f, "ok": res.ok, "reason": res.reason.value, "cand": res.details.get("candidate"),
                      "cov": round(coverage(world), 3), "worst": k, "worst_cm": round(e[k] * 100, 1), "zmax": round(float(nodes[:, 2].max()), 3),
                      "errs": {x: round(v * 100, 1) for x, v in e.items()}}), flush=True)
