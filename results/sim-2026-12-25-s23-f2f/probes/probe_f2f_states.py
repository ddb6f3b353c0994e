"""The heuristic's fling-to-fold on saved states, per sleeve raise: the keypoints' errors after its fold against the
instruction's first line.  python probe_f2f_states.py RAISE STATE.npz...  (one JSON line per state)
With --oracle F instead of RAISE: ground-truth grasps, the sleeve F of the way from the cuff to the shoulder (the
reference's 5 cm raise).

Run from the repository root at commit 952efa9 (the cuff-only runs at c95e091 with F2F_SLEEVE_GRASPS = {"cuff":
(0.0, False)}). From commit 23a97e8 on the heuristic proposes no fling-to-fold on a shirt it calls smoothed, and every
saved state here is one, so the script then reports "no f2f" throughout."""
import sys, os, json, types, numpy as np
sys.path.insert(0, ".")
from skills import SkillContext, make_skill
from skills.home import Home, HomeAction
from skills.fling_to_fold import FlingToFoldAction, FlingToFoldParams
from skills.planning import make_motion_backend
from skills.oracle import coverage
from world.sim import make_sim_world
from executive.adapters.heuristic import HeuristicPolicy
from executive.adapters.perception import PerceptionFacade
from executive.bench.fold_success import fold_target, partial_fold_errors
from executive.bench.episode import load_handover
target = fold_target("tshirt", "trees/instructions/tshirt.yaml")
oracle = sys.argv[1] == "--oracle"
if oracle:
    sys.argv.pop(1)
raise_ = 0.05 if oracle else float(sys.argv[1])
f = float(sys.argv[1]) if oracle else None

world = make_sim_world("tshirt", seed=0)
for st in sys.argv[2:]:
    world.lay_nodes(load_handover(st)["nodes"])
    ctx = SkillContext(robot=world.robot, motion=make_motion_backend(), rng=np.random.default_rng(0), world=world, garment="tshirt")
    pctx = types.SimpleNamespace(garment="tshirt", perception=PerceptionFacade(world, garment="tshirt"))
    pol = HeuristicPolicy(world, garment="tshirt"); pol.bind(pctx)

    obs = world.camera.capture()
    if oracle:
        from skills.oracle import grasp_at, _inward
        kp = world.ground_truth.keypoints()
        acts = [FlingToFoldAction(grasp_at((1 - f) * kp[f"sleeve_{s}"] + f * kp[f"shoulder_{s}"], _inward(world, kp[f"sleeve_{s}"])),
                                  grasp_at(kp[f"bottom_{s}"], _inward(world, kp[f"bottom_{s}"]))) for s in ("left", "right")]
    else:
        a = pol.act(obs, pctx, offer=("fling_to_fold",))
        if a.primitive != "fling_to_fold":
            print(st, "no f2f:", a.primitive, flush=True); continue
        acts = [FlingToFoldAction.from_generic(x) for x in (a, *a.alternatives)]
    res = make_skill("fling_to_fold", params=FlingToFoldParams(sleeve_raise_m=raise_)).run_first(acts, ctx)
    Home().run(HomeAction(), ctx)
    nodes = world.ground_truth.node_positions()
    errs = {alt: partial_fold_errors(target, alt, 1, nodes) for alt in (0, 1)}
    alt = min(errs, key=lambda k: max(errs[k].values())); e = errs[alt]
    k = max(e, key=e.get)
    print(json.dumps({"state": st.split("/")[-1], "raise": raise_, "oracle_f": f, "ok": res.ok, "reason": res.reason.value, "cand": res.details.get("candidate"),
                      "cov": round(coverage(world), 3), "worst": k, "worst_cm": round(e[k] * 100, 1), "zmax": round(float(nodes[:, 2].max()), 3),
                      "errs": {x: round(v * 100, 1) for x, v in e.items()}}), flush=True)
