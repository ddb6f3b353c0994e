"""BiMaMa-Net shapes for both configs, the config errors and the descriptor layout."""

import math

import pytest
import torch

from models.checkpoint import save_checkpoint
from models.config import ConfigError, config_from_dict, get_config
from models.network import DECODERS, BiMaMaNet, count_parameters
from models.sampling import descriptors

torch.set_num_threads(1)


def _forward(cfg, decoders=DECODERS):
    net = BiMaMaNet(cfg).eval()
    with torch.inference_mode():
        return net, net(torch.rand(1, 2, cfg.image_height, cfg.image_width), decoders)


def test_cpu_config_shapes_params_and_checkpoint_size(tmp_path):
    cfg = get_config("cpu")
    net, (logits, outs) = _forward(cfg)
    assert logits.shape == (1, 5)
    assert set(outs) == set(DECODERS)
    for out in outs.values():
        assert out.shape == (1, 28, 192, 256)
    assert 2e6 < count_parameters(net) < 6e6
    path = save_checkpoint(tmp_path / "cpu.pt", net)
    assert path.stat().st_size <= 20e6


def test_paper_config_is_the_reference_network():
    cfg = get_config("paper")
    assert (cfg.stage_blocks, cfg.groups, cfg.width_per_group) == ((3, 4, 6, 3), 32, 4)
    assert cfg.decoder_channels == (256, 192, 128, 96, 64)
    net, (logits, outs) = _forward(cfg)
    assert net.encoder.out_channels == (64, 256, 512, 1024, 2048)
    # ResNeXt-50 32x4d without its fc layer and with a 2-channel stem: 22.98 M parameters
    assert count_parameters(net.encoder) == pytest.approx(22.98e6, rel=2e-3)
    assert logits.shape == (1, 5)
    assert all(o.shape == (1, 28, 192, 256) for o in outs.values())
    assert net.pair_head.mlp[0].in_features == 26


def test_lazy_decoding_runs_only_requested_decoders_and_matches_full():
    cfg = get_config("cpu", image_height=64, image_width=96)
    net = BiMaMaNet(cfg).eval()
    x = torch.rand(1, 2, 64, 96)
    with torch.inference_mode():
        _, full = net(x)
        _, lazy = net(x, ("pick",))
    assert list(lazy) == ["pick"]
    torch.testing.assert_close(lazy["pick"], full["pick"])


def test_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="'config'.*valid choices: paper, cpu"):
        get_config("huge")
    with pytest.raises(ConfigError, match="'decoder_width'.*unknown key"):
        config_from_dict({"name": "x", "decoder_width": 3})
    with pytest.raises(ConfigError, match="'image_width'.*multiple of 32"):
        get_config("cpu", image_width=100)
    with pytest.raises(ConfigError, match="'decoder_channels'"):
        get_config("cpu", decoder_channels=(8, 8))


def test_descriptor_layout():
    R, E, H, W = 20, 8, 12, 16
    out = torch.randn(R + E, H, W, requires_grad=True)
    h, row, col = 7, 5, 11
    idx = torch.tensor([h * H * W + row * W + col])
    d = descriptors(out, idx, R)
    assert d.shape == (1, 13)
    a = 2 * math.pi * h / R
    expected = [float(out.detach()[h, row, col]), math.cos(a), math.sin(a), 2 * row / H - 1, 2 * col / W - 1]
    expected += out.detach()[R:, row, col].tolist()
    assert d[0].tolist() == pytest.approx(expected, abs=1e-6)
    d.sum().backward()  # gradients reach the decoder output through the logit and the embedding
    assert out.grad[h, row, col] == 1.0 and torch.all(out.grad[R:, row, col] == 1.0)
    assert out.grad[:R].sum() == 1.0
