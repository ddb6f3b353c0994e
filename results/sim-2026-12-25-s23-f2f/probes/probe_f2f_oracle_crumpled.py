"""F2F from crumpled seeds with oracle grasps: which sleeve point / raise folds the side best. probe2.py SEEDS VARIANT..."""
import sys, numpy as np
sys.path.insert(0, ".")
from skills import SkillContext, make_skill
from skills.home import Home, HomeAction
from skills.oracle import coverage, grasp_at, _inward
from skills.fling_to_fold import FlingToFoldAction, FlingToFoldParams
from skills.planning import make_motion_backend
from world.sim import make_sim_world
from executive.bench.fold_success import fold_target, partial_fold_errors
target = fold_target("tshirt", "trees/instructions/tshirt.yaml")
seeds = [int(s) for s in sys.argv[1].split(",")]
for var in sys.argv[2:]:
    sleeve_kp, raise_ = var.split(":")
    for seed in seeds:
        world = make_sim_world("tshirt", seed=seed)
        ctx = SkillContext(robot=world.robot, motion=make_motion_backend(), rng=np.random.default_rng(seed), world=world, garment="tshirt")
        world.reset_scene(seed)
        kp = world.ground_truth.keypoints()
        acts = []
        for side in ("left", "right"):
            a, b = f"{sleeve_kp}_{side}", f"bottom_{side}"
            acts.append(FlingToFoldAction(*(grasp_at(kp[k], _inward(world, kp[k])) for k in (a, b))))
        skill = make_skill("fling_to_fold", params=FlingToFoldParams(sleeve_raise_m=float(raise_)))
        res = skill.run_first(acts, ctx)
        Home().run(HomeAction(), ctx)
        nodes = world.ground_truth.node_positions()
        side = res.details.get("candidate", 0)
        e = partial_fold_errors(target, side, 1, nodes)  # alternative 0 folds the left side first, 1 the right
        k = max(e, key=e.get)
        print(var, seed, res.ok, "side", side, "cov %.2f" % coverage(world), "worst %s %.1f" % (k, e[k] * 100), {a: round(v * 100, 1) for a, v in e.items()}, "z %.3f" % nodes[:, 2].max(), flush=True)
        world.close()
