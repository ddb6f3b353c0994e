"""Reader for the SpeedFolding authors' public dataset layout (facts §2.1, §7.2).

Layout: ``<root>/<collection>.db`` (SQLite, table ``actions(id, episode_id, action_id, data JSON)``) and images
``<root>/<collection>/<episode_id>/<action_id>-<scene>-<camera>.png``, scene in {before, after}, camera in
{color, depth, ...}. Frames are 1032 x 772; colour is the gamma-corrected grey repeated to 3 channels; depth PNGs
hold normalised depth x 255 (near = bright). Frames are cropped to rows [0, 656) and columns [145, 1020) and resized
to 256 x 192 (bilinear); poses {x, y, theta} relative to the full frame are mapped with the same crop (pixel-centre
convention of ``world.types.network_intrinsics``). Only rows with ``needs_annotation == 0`` are training data.
"""

from __future__ import annotations

import json
import sqlite3
from collections.abc import Sequence
from pathlib import Path

import cv2
import numpy as np

from models.action import Primitive
from models.dataset import ActionRecord
from models.errors import DatasetError
from models.policy import DEPTH_FAR_M, DEPTH_NEAR_M
from world.types import NET_CROP_COLS, NET_CROP_ROWS, NET_H, NET_W, PHOXI_FULL

TYPE_NAMES = {"fling": Primitive.FLING, "fling-to-fold": Primitive.FLING_TO_FOLD,
              "pick-and-hold": Primitive.PICK_AND_PLACE, "pick-and-place": Primitive.PICK_AND_PLACE,
              "drag": Primitive.DRAG, "done": Primitive.DONE, "ready-to-fold": Primitive.DONE}
SX = NET_W / (NET_CROP_COLS[1] - NET_CROP_COLS[0])
SY = NET_H / (NET_CROP_ROWS[1] - NET_CROP_ROWS[0])


def full_to_net(x_rel: float, y_rel: float) -> tuple[float, float]:
    """Relative full-frame position -> (u, v) net px."""
    return ((x_rel * PHOXI_FULL.width - NET_CROP_COLS[0] + 0.5) * SX - 0.5,
            (y_rel * PHOXI_FULL.height - NET_CROP_ROWS[0] + 0.5) * SY - 0.5)


def net_to_full(u: float, v: float) -> tuple[float, float]:
    """(u, v) net px -> relative full-frame position (inverse of :func:`full_to_net`)."""
    return (((u + 0.5) / SX - 0.5 + NET_CROP_COLS[0]) / PHOXI_FULL.width,
            ((v + 0.5) / SY - 0.5 + NET_CROP_ROWS[0]) / PHOXI_FULL.height)


def crop_resize(img: np.ndarray) -> np.ndarray:
    """Full 1032x772 frame -> 256x192 network view."""
    crop = img[NET_CROP_ROWS[0]:NET_CROP_ROWS[1], NET_CROP_COLS[0]:NET_CROP_COLS[1]]
    return cv2.resize(crop, (NET_W, NET_H), interpolation=cv2.INTER_LINEAR)


def decode_depth(depth_u8: np.ndarray) -> np.ndarray:
    """Normalised depth x 255 -> metres (0 stays 0 = invalid/far)."""
    d = DEPTH_FAR_M - (DEPTH_FAR_M - DEPTH_NEAR_M) * depth_u8.astype(np.float32) / 255.0
    return np.where(depth_u8 > 0, d, 0.0).astype(np.float32)


class AuthorsDataset(Sequence):
    """The authors' actions as :class:`ActionRecord` in the network view. Unknown types (e.g. 'move') are skipped."""

    def __init__(self, root: str | Path, collection: str | None = None, only_annotated: bool = True):
        self.root = Path(root)
        dbs = sorted(self.root.glob("*.db"))
        if collection is None:
            if len(dbs) != 1:
                raise DatasetError(self.root, f"expected one <collection>.db, found {[p.name for p in dbs]}")
            collection = dbs[0].stem
        self.collection, self.db_path = collection, self.root / f"{collection}.db"
        if not self.db_path.exists():
            raise DatasetError(self.db_path, f"no such database; found {[p.name for p in dbs]}")
        try:
            with sqlite3.connect(f"file:{self.db_path}?mode=ro", uri=True) as con:
                rows = con.execute("SELECT id, episode_id, action_id, data FROM actions ORDER BY id").fetchall()
        except sqlite3.Error as e:
            raise DatasetError(self.db_path, f"cannot read table 'actions' ({e})") from None
        self.rows = []
        for row_id, episode_id, action_id, data in rows:
            try:
                meta = json.loads(data)
            except (TypeError, json.JSONDecodeError) as e:
                raise DatasetError(self.db_path, f"actions row id={row_id}: bad JSON ({e})") from None
            if only_annotated and meta.get("needs_annotation", 0) != 0:
                continue
            if meta.get("type") not in TYPE_NAMES:
                continue
            self.rows.append((episode_id, int(action_id), meta))

    def __len__(self) -> int:
        return len(self.rows)

    def image_path(self, episode_id: str, action_id: int, scene: str, camera: str) -> Path:
        return self.root / self.collection / episode_id / f"{action_id}-{scene}-{camera}.png"

    def _frame(self, episode_id: str, action_id: int, scene: str, required: bool):
        paths = [self.image_path(episode_id, action_id, scene, c) for c in ("color", "depth")]
        if not all(p.exists() for p in paths):
            if required:
                raise DatasetError(next(p for p in paths if not p.exists()), "missing image")
            return None, None
        imgs = [cv2.imread(str(p), cv2.IMREAD_GRAYSCALE) for p in paths]
        for p, img in zip(paths, imgs):
            if img is None or img.shape != (PHOXI_FULL.height, PHOXI_FULL.width):
                raise DatasetError(p, f"unreadable or not {PHOXI_FULL.width}x{PHOXI_FULL.height}")
        return crop_resize(imgs[0]), decode_depth(crop_resize(imgs[1]))

    def __getitem__(self, i: int) -> ActionRecord:
        episode_id, action_id, meta = self.rows[i]
        prim = TYPE_NAMES[meta["type"]]
        poses = []
        for p in meta.get("poses") or []:
            try:
                poses.append((*full_to_net(float(p["x"]), float(p["y"])), float(p["theta"])))
            except (KeyError, TypeError, ValueError):
                raise DatasetError(self.db_path, f"episode {episode_id}: bad pose {p!r}") from None
        if prim in (Primitive.DONE, Primitive.DRAG) and len(poses) != 2:
            poses = []
        elif len(poses) != 2:
            raise DatasetError(self.db_path, f"episode {episode_id}: {meta['type']} needs 2 poses, has {len(poses)}")
        annotated = bool(meta.get("is_human_annotated", 0))
        gray, depth = self._frame(episode_id, action_id, "before", True)
        a_gray, a_depth = self._frame(episode_id, action_id, "after", False)
        return ActionRecord(prim, tuple(poses), meta.get("reward"), "annotated" if annotated else "self_supervised",
                            gray, depth, a_gray, a_depth, episode_id, f"{episode_id}/{action_id}",
                            {"source": "authors", "collection": self.collection})

    def manifest(self) -> dict:
        return {"format": "speedfolding-authors", "root": str(self.root.resolve()), "collection": self.collection,
                "n_actions": len(self)}
