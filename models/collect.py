"""Simulated data collection: seeded scenes, labelled by a sim annotator that stands in for the paper's people.

``python -m models.collect --garment tshirt --scenes N --seed S --out DIR`` writes N scenes into a crash-safe
:class:`~models.dataset.DatasetWriter` directory (rerun the same command after an interruption: committed
scene steps are skipped, the rest is regenerated bit-identically). Scene ``i`` of seed ``S`` is one of
(``SCENE_MIX``, by ``i mod 20``):

- ``crumpled`` (8/20): the paper's reset (grasp, lift, drop) -> usually a fling label;
- ``flat`` (3/20): the garment laid flat at a random pose -> sufficiently smoothed;
- ``folded`` (4/20): flat, then an edge point carried over the garment and dropped -> usually pick-and-place;
- ``chain`` (5/20): a reset, then up to ``--steps`` annotated actions executed with the real skills, one record
  per step (flatter scenes after a fling; before/after images stored).

The annotator (:class:`SimAnnotator`, ground truth only, never used by a policy): smoothness s = |signed
projected mesh area| / flat area; s >= 0.9 sufficiently smoothed (flat, single-layered, face up or down); s < 0.6
fling at the first visible, reachable named pair (t-shirt shoulders, hem corners, sleeves), else the visible
reachable pair farthest apart on the flat layout; otherwise pick-and-place of the most misplaced visible node to its
rigidly fitted flat place. The full rule table is in docs/training.md.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from models.action import Action, PixelPose, Primitive
from models.annotator import GroundTruthOracle, annotation_record, rigid_align_xy, smoothness as signed_smoothness
from perception.camera import angle_to_rotation_index, world_to_pixel
from world.types import Observation

FLING_PAIRS = {
    "tshirt": (("shoulder_left", "shoulder_right"), ("bottom_left", "bottom_right"), ("sleeve_left", "sleeve_right")),
    "towel": (("corner_bottom_left", "corner_top_left"), ("corner_bottom_right", "corner_top_right"),
              ("corner_top_left", "corner_top_right"), ("corner_bottom_left", "corner_bottom_right")),
}
SCENE_MIX = ("crumpled",) * 8 + ("flat",) * 3 + ("folded",) * 4 + ("chain",) * 5  # by scene index mod 20
ARM_INDEX = {"left": 0, "right": 1}


@dataclass(frozen=True)
class SimAnnotatorParams:
    done_above: float = 0.9
    fling_below: float = 0.6
    visible_tol_m: float = 0.015
    edge_px: float = 3.0  # grasp pixel this far before the point, against the push-in direction
    min_misplaced_m: float = 0.02  # pick-and-place only for a node at least this far from its place
    pnp_candidates: int = 15
    min_fling_gap_px: float = 30.0  # fling grasps at least this far apart (~9 cm), or the arms collide


class SimAnnotator(GroundTruthOracle):
    """Labels like a person would, from ground truth; ``reach`` (2, R, H, W) keeps the labels executable."""

    def __init__(self, garment_kind: str = "tshirt", reach: np.ndarray | None = None,
                 params: SimAnnotatorParams = SimAnnotatorParams()):
        self.kind, self.reach, self.p = garment_kind, reach, params

    def annotate(self, obs: Observation, truth) -> Action | None:
        if truth is None:
            return None
        s = smoothness(truth)
        if s >= self.p.done_above:
            return Action(Primitive.DONE, None, None, 1.0)
        nodes = truth.node_positions()
        px = world_to_pixel(nodes, obs.intrinsics, obs.T_world_camera)
        vis = self.visible(nodes, px, obs)
        if not vis.any():
            return None
        centre = px[vis].mean(axis=0)
        if s >= self.p.fling_below:
            a = self._pick_and_place(obs, truth, nodes, px, vis, s)
            if a is not None:
                return a
        return self._fling(obs, truth, px, vis, centre, s)

    def visible(self, nodes: np.ndarray, px: np.ndarray, obs: Observation) -> np.ndarray:
        H, W = obs.depth_m.shape
        T = np.linalg.inv(obs.T_world_camera)
        z = (nodes @ T[:3, :3].T + T[:3, 3])[:, 2]
        u, v = np.rint(px[:, 0]).astype(int), np.rint(px[:, 1]).astype(int)
        inside = (u >= 0) & (u < W) & (v >= 0) & (v < H)
        d = np.zeros(len(nodes))
        d[inside] = obs.depth_m[v[inside], u[inside]]
        return inside & (d > 0) & (z <= d + self.p.visible_tol_m)

    def pose(self, p: np.ndarray, push: np.ndarray, arm: str | None, obs: Observation) -> PixelPose | None:
        """Pixel pose pushing along ``push`` whose push ends at ``p``; None if outside the image or unreachable."""
        d = np.asarray(push, float) / max(float(np.linalg.norm(push)), 1e-9)
        q = np.asarray(p, float) - self.p.edge_px * d
        u, v = int(round(q[0])), int(round(q[1]))
        H, W = obs.intrinsics.height, obs.intrinsics.width
        if not (0 <= u < W and 0 <= v < H):
            return None
        h = int(angle_to_rotation_index(math.atan2(d[0], -d[1])))
        if arm is not None and self.reach is not None:
            m = self.reach[ARM_INDEX[arm]]
            if not (m[h % m.shape[0], v, u] if m.ndim == 3 else m[v, u]):
                return None
        return PixelPose(u, v, h)

    def _fling_pair(self, a: np.ndarray, b: np.ndarray, centre, obs) -> tuple[PixelPose, PixelPose] | None:
        if a[0] > b[0]:
            a, b = b, a
        if np.linalg.norm(np.asarray(a) - b) < self.p.min_fling_gap_px:
            return None
        p1, p2 = self.pose(a, centre - a, "left", obs), self.pose(b, centre - b, "right", obs)
        return (p1, p2) if p1 is not None and p2 is not None else None

    def _fling(self, obs, truth, px, vis, centre, s) -> Action | None:
        kp = truth.keypoints()
        ids = {n: int(np.argmin(np.linalg.norm(truth.node_positions() - kp[n], axis=1))) for n in kp}
        for a, b in FLING_PAIRS.get(self.kind, ()):
            if a in ids and b in ids and vis[ids[a]] and vis[ids[b]]:
                pair = self._fling_pair(px[ids[a]], px[ids[b]], centre, obs)
                if pair:
                    return Action(Primitive.FLING, *pair, 1.0 - s, ("left", "right"))
        # fallback: the visible reachable pair farthest apart on the flat layout
        flat = truth.flat_node_positions()[:, :2]
        idx = np.flatnonzero(vis)
        left = [i for i in idx if self.pose(px[i], centre - px[i], "left", obs) is not None]
        right = [i for i in idx if self.pose(px[i], centre - px[i], "right", obs) is not None]
        if not left or not right:
            return None
        L, R = np.array(left), np.array(right)
        dist = np.linalg.norm(flat[L][:, None] - flat[R][None], axis=2)
        gap = np.linalg.norm(px[L][:, None] - px[R][None], axis=2)
        dist[(px[L][:, None, 0] > px[R][None, :, 0]) | (gap < self.p.min_fling_gap_px)] = -1.0  # left arm: image left
        i, j = np.unravel_index(int(np.argmax(dist)), dist.shape)
        if dist[i, j] <= 0:
            return None
        pair = self._fling_pair(px[L[i]], px[R[j]], centre, obs)
        return Action(Primitive.FLING, *pair, 1.0 - s, ("left", "right")) if pair else None

    def _pick_and_place(self, obs, truth, nodes, px, vis, s) -> Action | None:
        flat = truth.flat_node_positions()
        flat_xy = flat[:, :2] * (1.0 if signed_smoothness(truth) >= 0 else np.array([-1.0, 1.0]))  # face down: mirror
        target = rigid_align_xy(flat_xy, nodes[:, :2])
        err = np.linalg.norm(nodes[:, :2] - target, axis=1)
        order = [int(k) for k in np.argsort(-err) if vis[k] and err[k] >= self.p.min_misplaced_m]
        for k in order[: self.p.pnp_candidates]:
            tgt = world_to_pixel(np.array([[*target[k], flat[k, 2]]]), obs.intrinsics, obs.T_world_camera)[0]
            push = tgt - px[k]
            arms = ("left", "right") if px[k][0] <= tgt[0] else ("right", "left")
            pick = self.pose(px[k], push, arms[0], obs)
            place = self.pose(tgt + self.p.edge_px * push / max(np.linalg.norm(push), 1e-9), push, arms[1], obs)
            if pick is not None and place is not None:
                return Action(Primitive.PICK_AND_PLACE, pick, place, 1.0 - s, arms)
        return None


def smoothness(truth) -> float:  # |signed area| / flat area: 1 = flat and single-layered, face up or down
    return abs(signed_smoothness(truth))


# -- scenes ---------------------------------------------------------------------------------------------------
def scene_kind(i: int, mix: tuple[str, ...] = SCENE_MIX) -> str:
    return mix[i % len(mix)]


def parse_mix(text: str) -> tuple[str, ...]:
    """``crumpled=12,folded=4,flat=1,chain=3`` -> the scene-kind cycle (kinds in that order)."""
    kinds, out = ("crumpled", "flat", "folded", "chain"), []
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, _, n = part.partition("=")
        if name not in kinds or not n.isdigit():
            raise ValueError(f"--mix: bad entry {part!r}; expected KIND=COUNT with KIND one of {', '.join(kinds)}")
        out += [name] * int(n)
    if not out:
        raise ValueError("--mix: no scenes (all counts are 0)")
    return tuple(out)


def random_flat_pose(rng: np.random.Generator):
    from world.garments import FlatPose

    base = FlatPose()
    return FlatPose(x_m=base.x_m + rng.uniform(-0.04, 0.04), y_m=base.y_m + rng.uniform(-0.06, 0.06),
                    yaw_rad=rng.uniform(-0.35, 0.35))


def fold_over(world, rng: np.random.Generator, kind: str) -> None:
    """Flat garment, then one edge point carried 20-60 % of the way to the centre (over the cloth) and dropped."""
    from world.types import HOME_Q

    sc = world.scene
    world.lay_flat(random_flat_pose(rng))
    X = sc.positions()
    names = [n for pair in FLING_PAIRS.get(kind, ()) for n in pair]
    kp = world.ground_truth.keypoints()
    start = kp[names[int(rng.integers(len(names)))]] if names and rng.random() < 0.7 else X[int(rng.integers(len(X)))]
    c = X.mean(axis=0)
    goal = start + rng.uniform(0.6, 1.4) * (c - start) * rng.uniform(0.6, 1.0)
    orn, arm = (0.0, 0.0, 0.0, 1.0), "left" if start[1] >= 0 else "right"
    start = np.asarray(start, float).copy()
    sc.step({arm: (start, orn)})
    if sc.close_gripper(arm, (start, orn)):
        lift = 0.5 * (start + goal) + np.array([0.0, 0.0, 0.08 + 0.3 * np.linalg.norm(goal[:2] - start[:2])])
        sc.drive_grippers({arm: lift}, 0.5, orn)
        sc.drive_grippers({arm: goal + np.array([0.0, 0.0, 0.02])}, 0.5, orn)
        sc.open_gripper(arm)
    sc.settle()
    for a in ("left", "right"):
        sc.grippers[a].move_to(*sc.tcp_pose(a), sc.dt_s)
    sc.set_q(HOME_Q)


class Collector:
    """Generates and labels scenes into a DatasetWriter; ``run`` skips (scene, step) pairs already committed."""

    def __init__(self, garment: str, seed: int, out: str | Path, steps: int = 1, log=print,
                 mix: tuple[str, ...] = SCENE_MIX):
        from models.dataset import DatasetWriter
        from skills.motion.reachability import load_or_build
        from world.sim import make_sim_world

        self.garment, self.seed, self.steps, self.log, self.mix = garment, seed, steps, log, mix
        self.kind = "towel" if garment.startswith("towel") else "tshirt"
        self.writer = DatasetWriter(out)
        self.done = committed_steps(Path(out))
        self.annotator = SimAnnotator(self.kind, load_or_build())
        self.world = make_sim_world(garment, seed=seed)
        self.stats = {"records": 0, "skipped": 0, "unlabelled": 0, "skill_failures": 0}

    def episode_id(self, i: int) -> str:
        return f"{self.garment}-s{self.seed}-{i:05d}"

    def run(self, n_scenes: int) -> dict:
        t0 = time.time()
        for i in range(n_scenes):
            ts = time.time()
            n = self.scene(i)
            self.log(f"scene {i + 1}/{n_scenes} {scene_kind(i, self.mix)}: {n} ({time.time() - ts:.1f} s)", flush=True)
        self.stats["wall_s"] = round(time.time() - t0, 1)
        self.stats["total_records"] = len(self.writer.ids)
        return self.stats

    def scene(self, i: int) -> str:
        kind, ep = scene_kind(i, self.mix), self.episode_id(i)
        want = range(self.steps + 1 if kind == "chain" else 1)
        if (ep, "ended") in self.done or all((ep, k) in self.done for k in want):
            self.stats["skipped"] += 1
            return "already collected"
        rng = np.random.default_rng([self.seed, i])
        w = self.world
        if kind == "flat":
            w.lay_flat(random_flat_pose(rng))
        elif kind == "folded":
            fold_over(w, rng, self.kind)
        else:
            w.reset_scene(int(rng.integers(2 ** 31)))
        labels = []
        obs = w.camera.capture()
        for k in want:
            action = self.annotator.annotate(obs, w.ground_truth)
            if action is None:
                self.stats["unlabelled"] += 1
                labels.append("none")
                break
            extra = {"scene": i, "step": k, "kind": kind, "smoothness": round(smoothness(w.ground_truth), 4),
                     "coverage": round(w.coverage(), 4), "seed": self.seed, "garment": self.garment}
            after, ok = None, None
            last = k == want[-1] or action.primitive == Primitive.DONE
            if not last:
                ok = self.execute(action, obs, rng)
                after = w.camera.capture()
            extra["ended"] = bool(last or not ok)  # a chain cut short by a failed skill is complete too
            if (ep, k) not in self.done:
                self.writer.write(annotation_record(obs, action, ep, after=after, **extra))
                self.done.add((ep, k))
                self.stats["records"] += 1
            labels.append(action.primitive.value)
            if last or not ok:
                break
            obs = after
        return " -> ".join(labels)

    def execute(self, action: Action, obs: Observation, rng) -> bool:
        from skills import SkillContext, make_skill
        from skills.home import Home, HomeAction
        from skills.pixels import skill_action_from_pixels

        ctx = SkillContext(robot=self.world.robot, motion=None, rng=rng, world=self.world, garment=self.garment)
        res = make_skill(action.primitive.value).run(skill_action_from_pixels(action, obs), ctx)
        Home().run(HomeAction(), ctx)
        if not res.ok:
            self.stats["skill_failures"] += 1
            self.log(f"  {action.primitive.value} failed: {res.reason.value} {res.message[:100]}")
        return res.ok

    def close(self) -> None:
        self.world.close()


def committed_steps(root: Path) -> set[tuple[str, int]]:
    from models.dataset import ActionDataset

    if not (root / "index.jsonl").exists():
        return set()
    ds, out = ActionDataset(root), set()
    for aid in ds.ids:
        meta = json.loads((root / "actions" / aid / "meta.json").read_text())
        out.add((meta["episode_id"], int(meta.get("extra", {}).get("step", 0))))
        if meta.get("extra", {}).get("ended"):
            out.add((meta["episode_id"], "ended"))
    return out


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if argv[:1] == ["finetune-head"]:  # python -m models.collect finetune-head CKPT --data DIR --epochs E
        fp = argparse.ArgumentParser(prog="python -m models.collect finetune-head")
        fp.add_argument("checkpoint", type=Path)
        fp.add_argument("--data", required=True, type=Path)
        fp.add_argument("--epochs", type=int, default=30)
        fp.add_argument("--seed", type=int, default=0)
        fp.add_argument("--threads", type=int, default=2)
        f = fp.parse_args(argv[1:])
        import torch

        torch.set_num_threads(f.threads)
        from models.finetune import finetune_head

        print(json.dumps(finetune_head(f.checkpoint, f.data, f.epochs, f.seed)))
        return 0
    ap = argparse.ArgumentParser(prog="python -m models.collect", description=__doc__.splitlines()[0])
    ap.add_argument("--garment", default="tshirt")
    ap.add_argument("--scenes", type=int, required=True)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", required=True, type=Path)
    ap.add_argument("--steps", type=int, default=1, help="annotated actions executed in a 'chain' scene")
    ap.add_argument("--mix", help="scene-kind cycle, e.g. crumpled=12,folded=4,flat=1,chain=3 (default 8/3/4/5); "
                    "a resumed run must pass the same --mix")
    ap.add_argument("--self-supervised", action="store_true", help="not implemented yet (see docs/training.md)")
    a = ap.parse_args(argv)
    from world.garments import garment_names

    if a.garment not in garment_names():
        print(f"error: unknown garment {a.garment!r}; valid choices: {', '.join(garment_names())}", file=sys.stderr)
        return 2
    if a.scenes < 1 or a.steps < 0:
        print("error: --scenes must be >= 1 and --steps >= 0", file=sys.stderr)
        return 2
    if a.self_supervised:
        print("error: --self-supervised collection is not implemented (annotated collection only)", file=sys.stderr)
        return 2
    try:
        mix = parse_mix(a.mix) if a.mix else SCENE_MIX
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    import logging

    logging.basicConfig(level=logging.ERROR)
    col = Collector(a.garment, a.seed, a.out, a.steps, mix=mix)
    try:
        stats = col.run(a.scenes)
    finally:
        col.close()
    print(json.dumps({"out": str(a.out), **stats}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
