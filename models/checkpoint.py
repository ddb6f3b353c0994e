"""Checkpoints that record the config, the data manifest and the metrics; typed errors for bad files.

File content (torch.save of a dict, loaded with ``weights_only=True``): format, format_version, config (dict),
state_dict, manifest, metrics, epoch, created_utc, torch version, and optionally ``policy`` (inference settings
calibrated for these weights, e.g. ``done_threshold`` from ``models.calibrate``; ``load_checkpoint`` puts it on
the network as ``net.policy_config``, which ``BiMaMaPolicy`` reads). Written to a temp name, then renamed.
"""

from __future__ import annotations

import datetime
import os
from pathlib import Path

import torch

from models.config import NetConfig, config_from_dict
from models.errors import CheckpointError, CheckpointMismatchError, ConfigError
from models.network import BiMaMaNet, count_parameters

FORMAT, FORMAT_VERSION = "speedfolding-bimama", 1


def save_checkpoint(path: str | Path, net: BiMaMaNet, *, manifest: dict | None = None,
                    metrics: dict | None = None, epoch: int = 0) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": FORMAT, "format_version": FORMAT_VERSION, "config": net.cfg.to_dict(),
               "state_dict": {k: v.detach().cpu().contiguous() for k, v in net.state_dict().items()},
               "manifest": manifest or {}, "metrics": metrics or {}, "epoch": epoch,
               "created_utc": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
               "torch": str(torch.__version__)}
    _write(path, payload)  # no "policy" entry: a calibration holds for the weights it was made on only
    return path


def _write(path: Path, payload: dict) -> None:
    tmp = path.with_name(path.name + ".tmp")
    torch.save(payload, tmp)
    os.replace(tmp, path)


def set_policy_config(path: str | Path, policy: dict) -> None:
    """Store ``policy`` (JSON-like: numbers, strings, lists, dicts) as the checkpoint's inference settings."""
    payload = read_checkpoint(path)
    payload["policy"] = dict(policy)
    _write(Path(path), payload)


def read_checkpoint(path: str | Path) -> dict:
    """The raw checkpoint dict, checked for format; raises :class:`CheckpointError`."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(path, "no such file")
    try:
        payload = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as e:  # torch raises many types for truncated/corrupt files
        raise CheckpointError(path, f"not a readable torch checkpoint (corrupt or truncated?): "
                                    f"{type(e).__name__}: {_last_line(e)}") from None
    if not isinstance(payload, dict) or payload.get("format") != FORMAT:
        found = payload.get("format") if isinstance(payload, dict) else type(payload).__name__
        raise CheckpointMismatchError(path, "format", FORMAT, found)
    if payload.get("format_version") != FORMAT_VERSION:
        raise CheckpointMismatchError(path, "format_version", FORMAT_VERSION, payload.get("format_version"))
    for key in ("config", "state_dict"):
        if key not in payload:
            raise CheckpointError(path, f"missing entry {key!r}")
    return payload


def _last_line(e: Exception) -> str:
    lines = [ln.strip() for ln in str(e).splitlines() if ln.strip()]
    return lines[-1][:300] if lines else ""


def checkpoint_config(path: str | Path, payload: dict) -> NetConfig:
    try:
        return config_from_dict(dict(payload["config"]))
    except ConfigError as e:
        raise CheckpointError(path, f"bad config: {e}") from None


def load_checkpoint(path: str | Path, expect_config: str | NetConfig | None = None) -> tuple[BiMaMaNet, dict]:
    """Network (eval mode) and the checkpoint dict without the weights.

    ``expect_config``: a config name or config the checkpoint must match (else :class:`CheckpointMismatchError`).
    """
    payload = read_checkpoint(path)
    cfg = checkpoint_config(path, payload)
    if isinstance(expect_config, str) and cfg.name != expect_config:
        raise CheckpointMismatchError(path, "config name", expect_config, cfg.name)
    if isinstance(expect_config, NetConfig) and cfg != expect_config:
        diff = {k: v for k, v in expect_config.to_dict().items() if cfg.to_dict()[k] != v}
        key = next(iter(diff))
        raise CheckpointMismatchError(path, f"config key {key!r}", diff[key], cfg.to_dict()[key])
    net = BiMaMaNet(cfg)
    expected = net.state_dict()
    state = payload["state_dict"]
    for key, t in expected.items():
        if key not in state:
            raise CheckpointMismatchError(path, f"tensor {key!r}", tuple(t.shape), "missing")
        if tuple(state[key].shape) != tuple(t.shape):
            raise CheckpointMismatchError(path, f"tensor {key!r}", tuple(t.shape), tuple(state[key].shape))
    extra = [k for k in state if k not in expected]
    if extra:
        raise CheckpointMismatchError(path, "tensors", "none extra", extra[:3])
    net.load_state_dict(state)
    net.policy_config = dict(payload.get("policy") or {})
    info = {k: v for k, v in payload.items() if k != "state_dict"}
    info["n_parameters"] = count_parameters(net)
    return net.eval(), info
