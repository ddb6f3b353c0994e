"""Policies behind the executive's Policy port: ``models`` policies and a ground-truth oracle."""

from __future__ import annotations

import itertools
import logging
from pathlib import Path
from typing import Any

from executive.ports import SMOOTHED, Action

log = logging.getLogger(__name__)

SMOOTHING = ("fling", "pick_and_place", "drag", "fling_to_fold")


def _name(p: Any) -> str:
    return str(getattr(p, "value", p))


class ModelPolicy:
    """A ``models.policy.Policy`` (``propose(obs, reach) -> Proposal`` of pixel-pose candidates, best first).

    ``act`` converts the first ``max_candidates`` candidates to world poses (``skills.pixels``, which goes through
    ``perception.camera``) and returns the best with the others as ``alternatives`` (next-best on IK failures).
    """

    def __init__(self, policy: Any, max_candidates: int = 20, reach: Any = None):
        self.policy, self.max_candidates, self.reach = policy, max_candidates, reach

    def act(self, observation, ctx, primitive: str | None = None) -> Action:
        if primitive:
            from models.action import primitive_from_name

            prop = self.policy.propose(observation, self.reach, primitive=primitive_from_name(primitive))
        else:
            prop = self.policy.propose(observation, self.reach)
        return self.to_action(prop, observation)

    def to_action(self, prop, observation) -> Action:
        """A ``models.policy.Proposal`` as the executive's Action: its first ``max_candidates`` candidates in world
        poses, the best with the others as alternatives."""
        from skills.pixels import pose_from_pixel_pose

        prim = _name(prop.primitive)
        cands = list(itertools.islice(iter(prop), self.max_candidates))
        if prim != SMOOTHED and not cands:  # never read "no candidate" as "smoothed"
            raise ValueError(f"policy chose {prim} but proposed no candidate"
                             + (f" ({prop.info['reason']})" if (getattr(prop, "info", None) or {}).get("reason") else ""))
        if prim == SMOOTHED:
            score = float(cands[0].score) if cands else 1.0
            return Action(SMOOTHED, score=score, details={"probs": getattr(prop, "primitive_probs", None)})
        actions = []
        for c in cands:
            p1 = None if c.pose1 is None else pose_from_pixel_pose(c.pose1, observation)
            p2 = None if c.pose2 is None else pose_from_pixel_pose(c.pose2, observation)
            px = tuple(tuple(p) for p in (c.pose1, c.pose2) if p is not None)
            actions.append(Action(_name(c.primitive), p1, p2, float(c.score), pixel_poses=px,
                                  value_maps=(getattr(prop, "info", None) or {}).get("value_maps"),
                                  details={"arms": getattr(c, "arms", None), "rank": getattr(c, "rank", 0),
                                           **({"source": c.source} if getattr(c, "source", "") else {})}))
        first = actions[0]
        return Action(first.primitive, first.pose_1, first.pose_2, first.score, first.pixel_poses, first.value_maps,
                      tuple(actions[1:]), first.details)


SHIPPED_CHECKPOINT = Path(__file__).resolve().parents[2] / "models" / "checkpoints" / "bimama_cpu.pt"


def _load_net(checkpoint: str | None, name: str):
    """The network from ``checkpoint`` (default: the shipped CPU checkpoint)."""
    if not checkpoint:
        if not SHIPPED_CHECKPOINT.exists():
            raise ValueError(f"policy {name!r} needs a trained network: pass --checkpoint PATH")
        checkpoint = str(SHIPPED_CHECKPOINT)
    from models.checkpoint import load_checkpoint

    net, _ = load_checkpoint(checkpoint)
    return net


def model_reach(use_reachability: bool = True):
    """The motion layer's reachability masks ((2 arms, 20, 192, 256) bool, ``skills.motion.reachability``: the
    committed copy for this calibration, else built once and cached) for a policy's candidates (a ``models``
    network's value maps, as the paper masks them; the heuristic's poses); None (everything reachable) when
    ``use_reachability`` is false or no masks can be had."""
    if not use_reachability:
        return None
    try:
        from skills.motion.reachability import load_or_build

        return load_or_build()
    except Exception as e:  # no motion layer or no masks for this calibration: every pixel counts as reachable
        log.warning("no reachability masks (%s: %s); every pixel counts as reachable", type(e).__name__, e)
        return None


def _at_view_size(policy, net):
    """A network trained at a smaller input runs on the 256x192 view through models.scaled (resize in, poses out)."""
    from models.scaled import at_network_size

    return at_network_size(policy, net)


def bimama_policy(world: Any = None, checkpoint: str | None = None, use_reachability: bool = True,
                  **kw) -> ModelPolicy:
    """BiMaMa-Net (``models.policy.BiMaMaPolicy``) on the reachability-masked value maps (``use_reachability``)."""
    import inspect

    from models.policy import BiMaMaPolicy

    if "keep_maps" in inspect.signature(BiMaMaPolicy).parameters:
        kw.setdefault("keep_maps", True)  # the value maps go into the recording
    net = _load_net(checkpoint, "bimama")
    return ModelPolicy(_at_view_size(BiMaMaPolicy(net, **kw), net), reach=model_reach(use_reachability))


def max_value_map_policy(world: Any = None, checkpoint: str | None = None, use_reachability: bool = True,
                         **kw) -> ModelPolicy:
    """The Max Value Map baseline (``models.baselines.MaxValueMapPolicy``), its maps masked by reach unless
    ``use_reachability`` is false or ``use_reach=False`` (the reference's unmasked ablation) is passed."""
    from models.baselines import MaxValueMapPolicy

    net = _load_net(checkpoint, "max_value_map")
    return ModelPolicy(_at_view_size(MaxValueMapPolicy(net, **kw), net), reach=model_reach(use_reachability))


class OraclePolicy:
    """GROUND TRUTH, for data collection/annotation and as an upper baseline only (choose it explicitly with
    ``--policy oracle``; never the default). Simulation/mock only: flings at the garment's ground-truth keypoints (``skills.oracle.FLING_KEYPOINTS``, the
    further pairs as next-best candidates) until the perceived coverage reaches ``smoothed_coverage``, then answers
    Sufficiently Smoothed. A baseline and a
    smoke test of the product path, never a learned policy."""

    def __init__(self, world: Any, smoothed_coverage: float = 0.85):
        if getattr(world, "ground_truth", None) is None:
            raise ValueError("the oracle policy needs a world with ground truth (sim or mock)")
        self.world, self.smoothed_coverage = world, smoothed_coverage

    @classmethod
    def from_world(cls, world: Any, **kw) -> "OraclePolicy":
        return cls(world, **kw)

    def act(self, observation, ctx, primitive: str | None = None) -> Action:
        from skills.oracle import FLING_KEYPOINTS, grasp_at

        cov = float(ctx.perception.coverage(ctx.perception.segment(observation), observation))
        if cov >= self.smoothed_coverage:
            return Action(SMOOTHED, score=cov)
        from world.garments import GARMENTS

        gt = self.world.ground_truth
        spec = GARMENTS.get(ctx.garment)  # keypoints are named per garment kind (the unseen t-shirt is a t-shirt)
        pairs = FLING_KEYPOINTS.get(ctx.garment) or (FLING_KEYPOINTS.get(spec.kind) if spec else None)
        if pairs is None:
            raise ValueError(f"no oracle fling keypoints for garment {ctx.garment!r}; known: "
                             f"{', '.join(FLING_KEYPOINTS)}")
        if isinstance(pairs[0], str):  # one pair, or candidate pairs best first
            pairs = (pairs,)
        kp, centre = gt.keypoints(), gt.node_positions()[:, :2].mean(axis=0)
        actions = []
        for i, (a, b) in enumerate(pairs):
            p1, p2 = (grasp_at(kp[k], centre - kp[k][:2]) for k in (a, b))
            actions.append(Action("fling", p1, p2, (1.0 - cov) / (1 + i), details={"coverage": cov,
                                                                                 "keypoints": (a, b)}))
        first = actions[0]
        return Action(first.primitive, first.pose_1, first.pose_2, first.score, alternatives=tuple(actions[1:]),
                      details=first.details)
