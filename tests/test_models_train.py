"""Training: the loss falls when overfitting 8 samples; the CLI; checkpoints and their errors."""

import numpy as np
import pytest
import torch

from models.__main__ import main
from models.action import Primitive
from models.checkpoint import load_checkpoint, save_checkpoint
from models.config import get_config
from models.dataset import ActionRecord, DatasetWriter
from models.errors import CheckpointError, CheckpointMismatchError
from models.losses import bimama_loss
from models.network import BiMaMaNet
from models.policy import BiMaMaPolicy
from models.trainset import record_sample

torch.set_num_threads(1)
H, W = 64, 96
PRIMS = [Primitive.FLING, Primitive.FLING_TO_FOLD, Primitive.PICK_AND_PLACE, Primitive.DONE, Primitive.DRAG]


def _records(n=8):
    rng = np.random.default_rng(0)
    out = []
    for i in range(n):
        p = PRIMS[i % len(PRIMS)]
        gray = (rng.random((H, W)) * 80).astype(np.uint8)
        gray[20:40, 30:70] = 200  # a "garment"
        poses = () if p in (Primitive.DONE, Primitive.DRAG) else ((30.0 + i, 25.0, 1.0), (68.0, 38.0 - i, 4.0))
        out.append(ActionRecord(p, poses, 0.5 if i % 2 else None, "self_supervised" if i % 2 else "annotated",
                                gray, np.full((H, W), 1.0, np.float32), episode_id=f"2022-01-01-{i}"))
    return out


def test_loss_falls_when_overfitting_8_samples():
    torch.manual_seed(0)
    cfg = get_config("cpu", image_height=32, image_width=64)  # records are resized (poses with them)
    items = [record_sample(r, cfg, None) for r in _records()]
    batch = {k: torch.stack([it[k] for it in items]) for k in items[0]}
    net = BiMaMaNet(cfg)
    opt = torch.optim.Adam(net.parameters(), lr=4e-4)
    gen = torch.Generator().manual_seed(0)
    history = []
    for _ in range(10):
        loss, m = bimama_loss(net, batch, 0.0, gen)
        opt.zero_grad()
        loss.backward()
        opt.step()
        history.append(m)
    assert history[-1]["loss"] < 0.85 * history[0]["loss"]
    assert history[-1]["map_pick"] < history[0]["map_pick"] and history[-1]["class"] < history[0]["class"]


def test_cli_train_then_info_then_policy(tmp_path, capsys):
    w = DatasetWriter(tmp_path / "data")
    for r in _records(4):
        w.write(r)
    ckpt = tmp_path / "ckpt.pt"
    rc = main(["train", "--data", str(tmp_path / "data"), "--config", "cpu", "--image-size", f"{H}x{W}",
               "--epochs", "1", "--batch-size", "4", "--out", str(ckpt)])
    assert rc == 0 and ckpt.exists()
    assert main(["info", str(ckpt)]) == 0
    out = capsys.readouterr().out
    assert "config      cpu" in out and "speedfolding-actions" in out and "train_loss" in out
    net, info = load_checkpoint(ckpt, expect_config="cpu")
    assert info["manifest"]["n_actions"] == 4 and info["epoch"] == 1
    act = BiMaMaPolicy(net, seed=0, samples_per_map=10).act(np.zeros((2, H, W), np.float32),
                                                            primitive=Primitive.FLING)
    assert act.primitive == Primitive.FLING and 0 <= act.pose1.u < W


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    path = tmp_path_factory.mktemp("ck") / "cpu.pt"
    save_checkpoint(path, BiMaMaNet(get_config("cpu", image_height=H, image_width=W)), manifest={"n": 1})
    return path


def test_corrupt_checkpoint_gives_a_clear_error(saved, tmp_path, capsys):
    bad = tmp_path / "bad.pt"
    bad.write_bytes(saved.read_bytes()[:5000])
    with pytest.raises(CheckpointError, match=rf"{bad}: not a readable torch checkpoint \(corrupt or truncated"):
        load_checkpoint(bad)
    with pytest.raises(CheckpointError, match="no such file"):
        load_checkpoint(tmp_path / "missing.pt")
    assert main(["info", str(bad)]) == 2
    assert "error: checkpoint" in capsys.readouterr().err


def test_mismatched_checkpoint_names_what_differs(saved, tmp_path):
    with pytest.raises(CheckpointMismatchError, match=r"config name: expected 'paper', found 'cpu'"):
        load_checkpoint(saved, expect_config="paper")
    with pytest.raises(CheckpointMismatchError, match=r"config key 'image_width': expected 128, found 96"):
        load_checkpoint(saved, expect_config=get_config("cpu", image_height=H, image_width=128))
    payload = torch.load(saved, weights_only=True)
    payload["state_dict"]["pair_head.mlp.0.weight"] = torch.zeros(128, 30)
    torch.save(payload, tmp_path / "shape.pt")
    with pytest.raises(CheckpointMismatchError, match=r"tensor 'pair_head.mlp.0.weight': expected \(128, 26\), "
                                                      r"found \(128, 30\)"):
        load_checkpoint(tmp_path / "shape.pt")
    torch.save({"format": "something-else"}, tmp_path / "other.pt")
    with pytest.raises(CheckpointMismatchError, match="format: expected 'speedfolding-bimama'"):
        load_checkpoint(tmp_path / "other.pt")


def test_cli_bad_config_exits_2(tmp_path, capsys):
    DatasetWriter(tmp_path / "d").write(_records(1)[0])
    assert main(["train", "--data", str(tmp_path / "d"), "--config", "huge", "--out", str(tmp_path / "x.pt")]) == 2
    assert "valid choices: paper, cpu" in capsys.readouterr().err
