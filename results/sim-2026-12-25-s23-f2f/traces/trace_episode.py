"""Run a tree for one trial (a saved state, or "" and a seed: the seed's crumpled reset); the camera image after every
action (taken at the next home) and the keypoints against the lines folded so far (a fling-to-fold counts as the first;
a second pass of a line is counted as the next line, so read the labels with the action list).
  python trace_episode.py STATE OUTPREFIX [TREE] [SEED]"""
import sys, numpy as np, cv2
sys.path.insert(0, ".")
from executive.bench.episode import Trial, run_trial
from executive.bench.fold_success import fold_target, partial_fold_errors
from executive import metrics as M
import executive.bench.episode as E
state, out = sys.argv[1], sys.argv[2]
seed = int(sys.argv[4]) if len(sys.argv) > 4 else 0
tree = sys.argv[3] if len(sys.argv) > 3 else "trees/fling_to_fold.yaml"
W = {}
orig_world = E._world
def mk(*a, **k):
    w = orig_world(*a, **k); W["w"] = w; return w
E._world = mk
target = fold_target("tshirt", "trees/instructions/tshirt.yaml")
frames, pending, nlines = [], [None], [0]
def snap(label):
    w = W["w"]
    obs = w.camera.capture()
    img = cv2.cvtColor(cv2.resize(obs.gray, None, fx=2, fy=2), cv2.COLOR_GRAY2BGR)
    nodes = w.ground_truth.node_positions()
    txt = label
    if nlines[0]:
        errs = [partial_fold_errors(target, a, nlines[0], nodes) for a in range(len(target.lines_px))]
        e = min(errs, key=lambda d: max(d.values()))
        k = max(e, key=e.get)
        txt += f" L{nlines[0]} worst {k} {e[k]*100:.1f}cm"
        print(label, "after", nlines[0], "lines:", {a: round(b * 100, 1) for a, b in e.items()}, "zmax %.3f" % nodes[:, 2].max())
    cv2.putText(img, txt, (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 255, 255), 1)
    frames.append(img)
orig = M.EpisodeMetrics.add_action
def add(self, rec):
    orig(self, rec)
    if rec.primitive == "home":
        if pending[0]: snap(pending[0]); pending[0] = None
    else:
        if rec.status == "ok" and rec.primitive == "fling_to_fold": nlines[0] = 1
        if rec.status == "ok" and rec.primitive == "fold": nlines[0] = min(nlines[0] + 1, 3)
        pending[0] = f"{len(frames)} {rec.primitive} {rec.status}"
M.EpisodeMetrics.add_action = add
t = Trial(cell="probe", seed=seed, index=0, garment="tshirt", policy="heuristic", tree=tree, start_state=state, backend="sim")
r = run_trial(t)
if pending[0]: snap(pending[0])
print(r["status"], r.get("failure"), {k: r["fold_rule"].get(k) for k in ("iou", "keypoint_err_max_m", "height_max_m", "reasons")})
rows = [np.hstack(frames[i:i + 3] + [np.zeros_like(frames[0])] * (3 - len(frames[i:i + 3]))) for i in range(0, len(frames), 3)]
cv2.imwrite(out + ".png", np.vstack(rows))
