"""A crash-safe dataset of actions: one directory per action plus an append-only JSONL index.

Layout under ``root``::

    index.jsonl                 one JSON object per committed action (append-only, fsync'd)
    actions/<id>/meta.json      primitive, poses, reward, provenance, episode, extra
    actions/<id>/before-gray.png    uint8 (H, W)
    actions/<id>/before-depth.png   uint16 (H, W), depth in 0.1 mm (0 = invalid)
    actions/<id>/after-*.png        optional, same encoding

An action is written into ``actions/.tmp-<id>``, fsync'd, renamed atomically to ``actions/<id>``, then appended to
the index. Opening a writer recovers from a crash at any point: temp directories are removed, a torn last index
line is dropped, and a renamed-but-unindexed action is indexed. So an interrupted collection loses at most the
action in flight, and the next writer continues numbering after the last committed action.
"""

from __future__ import annotations

import json
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np

from models.action import Action, Primitive, primitive_from_name
from models.errors import DatasetError
from models.policy import normalise_depth

PROVENANCES = ("annotated", "self_supervised")
DEPTH_UNIT_M = 1e-4  # stored depth PNG unit


@dataclass(frozen=True)
class ActionRecord:
    """One action. poses: 0 or 2 of (u, v, theta) in net px / rad; reward None for human annotations."""

    primitive: Primitive
    poses: tuple[tuple[float, float, float], ...]
    reward: float | None
    provenance: str  # "annotated" | "self_supervised"
    before_gray: np.ndarray  # (H, W) uint8
    before_depth_m: np.ndarray  # (H, W) float32, 0 = invalid
    after_gray: np.ndarray | None = None
    after_depth_m: np.ndarray | None = None
    episode_id: str = ""
    action_id: str = ""
    extra: dict = field(default_factory=dict)

    def image(self) -> np.ndarray:
        """Network input as stored for training: (H, W, 2) uint8 = (grey, normalised depth x 255)."""
        d = np.rint(normalise_depth(self.before_depth_m) * 255).astype(np.uint8)
        return np.dstack([self.before_gray, d])

    @staticmethod
    def poses_of(action: Action) -> tuple[tuple[float, float, float], ...]:
        if action.pose1 is None:
            return ()
        return tuple((float(p.u), float(p.v), float(p.theta)) for p in (action.pose1, action.pose2))


def _meta(r: ActionRecord) -> dict:
    if r.provenance not in PROVENANCES:
        raise DatasetError(r.action_id or "<record>", f"provenance {r.provenance!r}; valid: {PROVENANCES}")
    return {"primitive": r.primitive.value, "poses": [list(map(float, p)) for p in r.poses],
            "reward": r.reward, "provenance": r.provenance, "episode_id": r.episode_id,
            "has_after": r.after_gray is not None, "extra": r.extra}


def _write_png(path: Path, img: np.ndarray) -> None:
    if not cv2.imwrite(str(path), img):
        raise DatasetError(path, "could not write image")
    with open(path, "rb+") as f:
        os.fsync(f.fileno())


def _read_png(path: Path, flags=cv2.IMREAD_UNCHANGED) -> np.ndarray:
    img = cv2.imread(str(path), flags)
    if img is None:
        raise DatasetError(path, "missing or unreadable image")
    return img


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


class DatasetWriter:
    """Appends actions to ``root`` (created if needed), recovering from an earlier crash on open."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        (self.root / "actions").mkdir(parents=True, exist_ok=True)
        self.index_path = self.root / "index.jsonl"
        self.ids = recover(self.root)

    def write(self, record: ActionRecord) -> str:
        action_id = f"{max(map(int, self.ids)) + 1 if self.ids else 0:06d}"
        meta = _meta(record)
        tmp = self.root / "actions" / f".tmp-{action_id}"
        shutil.rmtree(tmp, ignore_errors=True)
        tmp.mkdir()
        frames = [("before", record.before_gray, record.before_depth_m)]
        if record.after_gray is not None:
            frames.append(("after", record.after_gray, record.after_depth_m))
        for scene, gray, depth in frames:
            _write_png(tmp / f"{scene}-gray.png", np.asarray(gray, dtype=np.uint8))
            d = np.clip(np.rint(np.asarray(depth, dtype=np.float64) / DEPTH_UNIT_M), 0, 65535).astype(np.uint16)
            _write_png(tmp / f"{scene}-depth.png", d)
        with open(tmp / "meta.json", "w") as f:
            json.dump(meta, f)
            f.flush()
            os.fsync(f.fileno())
        os.rename(tmp, self.root / "actions" / action_id)
        _fsync_dir(self.root / "actions")
        self._append_index(action_id, meta)
        self.ids.append(action_id)
        return action_id

    def _append_index(self, action_id: str, meta: dict) -> None:
        line = json.dumps({"id": action_id, "primitive": meta["primitive"], "provenance": meta["provenance"],
                           "episode_id": meta["episode_id"]})
        with open(self.index_path, "a") as f:
            f.write(line + "\n")
            f.flush()
            os.fsync(f.fileno())


def read_index(root: Path) -> tuple[list[str], bool]:
    """Committed ids in index order, and whether the last line was torn (a crash mid-append)."""
    path = root / "index.jsonl"
    if not path.exists():
        return [], False
    lines = path.read_text().split("\n")
    ids, torn = [], False
    for n, line in enumerate(lines, 1):
        if not line.strip():
            continue
        try:
            ids.append(json.loads(line)["id"])
        except (json.JSONDecodeError, KeyError) as e:
            if n == len(lines):  # last line without newline: torn append
                torn = True
                continue
            raise DatasetError(path, f"bad index line ({e})", line=n) from None
    return ids, torn


def recover(root: Path) -> list[str]:
    """Repair ``root`` after a crash; returns the committed ids."""
    actions = root / "actions"
    for tmp in actions.glob(".tmp-*"):
        shutil.rmtree(tmp, ignore_errors=True)
    ids, torn = read_index(root)
    on_disk = sorted(p.name for p in actions.iterdir() if p.is_dir() and not p.name.startswith("."))
    missing = [i for i in on_disk if i not in set(ids)]
    if torn or missing:
        ids = ids + missing
        lines = []
        for i in ids:
            meta = json.loads((actions / i / "meta.json").read_text())
            lines.append(json.dumps({"id": i, "primitive": meta["primitive"], "provenance": meta["provenance"],
                                     "episode_id": meta["episode_id"]}))
        tmp = root / "index.jsonl.tmp"
        tmp.write_text("".join(line + "\n" for line in lines))
        os.replace(tmp, root / "index.jsonl")
    return ids


class ActionDataset(Sequence):
    """Read-only view of a dataset directory: ``ds[i]`` loads one :class:`ActionRecord`."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        if not (self.root / "index.jsonl").exists():
            raise DatasetError(self.root, "no index.jsonl (not a dataset directory written by DatasetWriter)")
        self.ids, _ = read_index(self.root)

    def __len__(self) -> int:
        return len(self.ids)

    def __getitem__(self, i: int) -> ActionRecord:
        d = self.root / "actions" / self.ids[i]
        try:
            meta = json.loads((d / "meta.json").read_text())
            prim = primitive_from_name(meta["primitive"])
            poses = tuple(tuple(p) for p in meta["poses"])
        except (OSError, json.JSONDecodeError, KeyError, ValueError) as e:
            raise DatasetError(d / "meta.json", f"unreadable action metadata ({e})") from None
        depth = lambda s: _read_png(d / f"{s}-depth.png").astype(np.float32) * DEPTH_UNIT_M  # noqa: E731
        after = meta.get("has_after", False)
        return ActionRecord(prim, poses, meta["reward"], meta["provenance"], _read_png(d / "before-gray.png"),
                            depth("before"), _read_png(d / "after-gray.png") if after else None,
                            depth("after") if after else None, meta.get("episode_id", ""), self.ids[i],
                            meta.get("extra", {}))

    def manifest(self) -> dict:
        import hashlib
        return {"format": "speedfolding-actions", "root": str(self.root.resolve()), "n_actions": len(self),
                "ids_sha1": hashlib.sha1(",".join(self.ids).encode()).hexdigest()}
