"""Records -> training samples: resize to the config's view, augment, compute the training reward; the split.

A sample is a dict of tensors: image (2, H, W) float in [0, 1], primitive () long, poses (2, 3) float
(u, v, theta; zeros when the primitive has none), reward () float (the training target, facts §2.2),
annotated () bool.
"""

from __future__ import annotations

import hashlib
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np
import torch

from models.action import PRIMITIVES
from models.augment import AugmentParams, augment
from models.authors import AuthorsDataset
from models.config import NetConfig
from models.dataset import ActionDataset, ActionRecord
from models.errors import DatasetError
from models.targets import training_reward

TRAIN_FRACTION = 0.8


def is_train_episode(episode_id: str) -> bool:
    """The reference split: sha256(episode_id) mod 2^16 / 2^16 < 0.8 -> train."""
    h = int(hashlib.sha256(episode_id.encode()).hexdigest(), 16) % 2 ** 16
    return h / 2 ** 16 < TRAIN_FRACTION


def open_dataset(path: str | Path):
    """A dataset directory of either layout: ours (index.jsonl) or the authors' (<collection>.db)."""
    p = Path(path)
    if not p.is_dir():
        raise DatasetError(p, "not a directory")
    if (p / "index.jsonl").exists():
        return ActionDataset(p)
    if list(p.glob("*.db")):
        return AuthorsDataset(p)
    raise DatasetError(p, "neither index.jsonl (our layout) nor <collection>.db (the authors' layout) found")


def record_sample(record: ActionRecord, cfg: NetConfig, rng: np.random.Generator | None,
                  params: AugmentParams = AugmentParams()) -> dict:
    """One training sample; ``rng`` None = no augmentation (evaluation)."""
    img = record.image()
    poses = np.asarray(record.poses, dtype=np.float64).reshape(-1, 3)
    H, W = img.shape[:2]
    if (H, W) != (cfg.image_height, cfg.image_width):
        sx, sy = cfg.image_width / W, cfg.image_height / H
        img = cv2.resize(img, (cfg.image_width, cfg.image_height), interpolation=cv2.INTER_AREA)
        poses[:, 0] = (poses[:, 0] + 0.5) * sx - 0.5
        poses[:, 1] = (poses[:, 1] + 0.5) * sy - 0.5
        H, W = cfg.image_height, cfg.image_width
    if rng is not None:
        img, poses = augment(img, poses, record.primitive, rng, params)
    inside = bool(np.all((poses[:, 0] >= 0) & (poses[:, 0] <= W - 1) & (poses[:, 1] >= 0) & (poses[:, 1] <= H - 1)))
    annotated = record.provenance == "annotated"
    full = np.zeros((2, 3), dtype=np.float32)
    full[: len(poses)] = poses[:2]
    return {"image": torch.from_numpy(np.ascontiguousarray(img.transpose(2, 0, 1))).float() / 255.0,
            "primitive": torch.tensor(PRIMITIVES.index(record.primitive)),
            "poses": torch.from_numpy(full),
            "reward": torch.tensor(training_reward(record.primitive, annotated, record.reward, inside),
                                   dtype=torch.float32),
            "annotated": torch.tensor(annotated)}


class TrainingSet(torch.utils.data.Dataset):
    def __init__(self, records: Sequence[ActionRecord], indices: Sequence[int], cfg: NetConfig, augment: bool,
                 seed: int = 0):
        self.records, self.indices, self.cfg, self.augment = records, list(indices), cfg, augment
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return len(self.indices)

    def __getitem__(self, i: int) -> dict:
        return record_sample(self.records[self.indices[i]], self.cfg, self.rng if self.augment else None)


def split_indices(records: Sequence[ActionRecord]) -> tuple[list[int], list[int]]:
    """(train, test) indices by episode hash. Episodes come from the record's episode_id (or its action id)."""
    train, test = [], []
    episodes = records.rows if isinstance(records, AuthorsDataset) else None
    for i in range(len(records)):
        ep = episodes[i][0] if episodes is not None else _episode_of(records, i)
        (train if is_train_episode(ep) else test).append(i)
    return train, test


def _episode_of(records, i: int) -> str:
    if isinstance(records, ActionDataset):
        import json
        meta = json.loads((records.root / "actions" / records.ids[i] / "meta.json").read_text())
        return meta.get("episode_id") or records.ids[i]
    r = records[i]
    return r.episode_id or r.action_id or str(i)
