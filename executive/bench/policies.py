"""Policies the experiments need beyond the executive's registry, added through its public hook
(``executive.components.register``) only when the executive does not provide them itself:

- ``heuristic``: :class:`models.heuristic.HeuristicSmoothingPolicy` (no network), coverage normalised by the
  episode garment's flat area in the network view;
- ``only_flings``: :class:`models.baselines.OnlyFlingsPolicy` (BiMaMa-Net restricted to flings; needs a checkpoint).

:func:`policy_kwargs` says which arguments each policy takes from a cell (checkpoint, per-trial seed, garment).
"""

from __future__ import annotations

from typing import Any


def _flat_area_px(garment: str) -> float:
    from world.garments import get_garment
    from world.types import PHOXI_T_WORLD_CAMERA, network_intrinsics

    return float(get_garment(garment).template_mask(network_intrinsics(), PHOXI_T_WORLD_CAMERA).sum())


def heuristic_policy(world: Any = None, garment: str = "tshirt", **kw):
    from executive.adapters.policy import ModelPolicy
    from models.heuristic import HeuristicParams, HeuristicSmoothingPolicy

    return ModelPolicy(HeuristicSmoothingPolicy(HeuristicParams(flat_area_px=_flat_area_px(garment), **kw)))


def only_flings_policy(world: Any = None, checkpoint: str | None = None, use_reachability: bool = True, **kw):
    """BiMaMa-Net restricted to flings, at its network's input size, on the reachability-masked maps."""
    from executive.adapters.policy import ModelPolicy, _at_view_size, _load_net, model_reach
    from models.baselines import OnlyFlingsPolicy

    net = _load_net(checkpoint, "only_flings")
    return ModelPolicy(_at_view_size(OnlyFlingsPolicy(net, **kw), net), reach=model_reach(use_reachability))


_EXTRA = {"heuristic": heuristic_policy, "only_flings": only_flings_policy}
_ARGS = {"bimama": ("checkpoint", "seed"), "max_value_map": ("checkpoint",), "only_flings": ("checkpoint", "seed"),
         "heuristic": ("garment",), "oracle": ()}
NEEDS_CHECKPOINT = ("bimama", "max_value_map", "only_flings")


def register_bench_policies() -> None:
    from executive import components

    have = set(components.names("policy"))
    for name, factory in _EXTRA.items():
        if name not in have:
            components.register("policy", name, factory)


def policy_kwargs(policy: str, checkpoint: str, seed: int, garment: str, extra: dict | None = None) -> dict:
    """The keyword arguments of ``components.resolve("policy", policy, ...)`` for one trial: what the policy takes
    from the cell (checkpoint, per-trial seed, garment), then the cell's ``policy_params`` (``extra``)."""
    avail = {"checkpoint": checkpoint or None, "seed": seed, "garment": garment}
    args = _ARGS.get(policy, ("checkpoint",) if checkpoint else ())
    out = {k: avail[k] for k in args if not (k == "checkpoint" and not checkpoint)}
    return {**out, **(extra or {})}
