"""BiMaMa-Net: a shared ResNeXt encoder, five U-Net decoders, a primitive classifier and a pair head.

Shapes (B = batch, H x W = network view, R = rotations, E = embedding):
- input (B, 2, H, W): channel 0 grey in [0, 1], channel 1 normalised depth in [0, 1] (near = 1).
- features: [stem (/2), layer1 (/4), layer2 (/8), layer3 (/16), layer4 (/32)].
- each decoder output (B, R + E, H, W): channels 0..R-1 value-map logits, R..R+E-1 the per-pixel embedding.
- primitive logits (B, 5) in the order of :data:`models.action.PRIMITIVES`.
- pair head: (N, 2 * (5 + E)) descriptor pairs -> (N,) logits.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as F

from models.config import NetConfig

DECODERS = ("fling", "f2f_sleeve", "f2f_bottom", "pick", "place")
NUM_PRIMITIVES = 5


class Bottleneck(nn.Module):
    """ResNeXt bottleneck (stride on the grouped 3x3, as torchvision v1.5)."""

    def __init__(self, in_ch: int, planes: int, stride: int, groups: int, width_per_group: int):
        super().__init__()
        width = int(planes * width_per_group / 64) * groups
        out_ch = planes * 4
        self.conv1 = nn.Conv2d(in_ch, width, 1, bias=False)
        self.bn1 = nn.BatchNorm2d(width)
        self.conv2 = nn.Conv2d(width, width, 3, stride=stride, padding=1, groups=groups, bias=False)
        self.bn2 = nn.BatchNorm2d(width)
        self.conv3 = nn.Conv2d(width, out_ch, 1, bias=False)
        self.bn3 = nn.BatchNorm2d(out_ch)
        self.down = None
        if stride != 1 or in_ch != out_ch:
            self.down = nn.Sequential(nn.Conv2d(in_ch, out_ch, 1, stride=stride, bias=False), nn.BatchNorm2d(out_ch))

    def forward(self, x):
        y = F.relu(self.bn1(self.conv1(x)))
        y = F.relu(self.bn2(self.conv2(y)))
        y = self.bn3(self.conv3(y))
        return F.relu(y + (x if self.down is None else self.down(x)))


class Encoder(nn.Module):
    """ResNeXt: conv7x7/2 + BN + ReLU, maxpool 3x3/2, four bottleneck stages (strides 1, 2, 2, 2)."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.stem = nn.Sequential(nn.Conv2d(cfg.in_channels, cfg.stem_channels, 7, stride=2, padding=3, bias=False),
                                  nn.BatchNorm2d(cfg.stem_channels), nn.ReLU(inplace=True))
        self.pool = nn.MaxPool2d(3, stride=2, padding=1)
        stages, in_ch = [], cfg.stem_channels
        for i, n in enumerate(cfg.stage_blocks):
            planes = cfg.base_planes * 2 ** i
            blocks = [Bottleneck(in_ch if j == 0 else planes * 4, planes, (1 if i == 0 else 2) if j == 0 else 1,
                                 cfg.groups, cfg.width_per_group) for j in range(n)]
            stages.append(nn.Sequential(*blocks))
            in_ch = planes * 4
        self.stages = nn.ModuleList(stages)
        self.out_channels = (cfg.stem_channels,) + tuple(cfg.base_planes * 2 ** i * 4 for i in range(4))
        for m in self.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")

    def forward(self, x) -> list[torch.Tensor]:
        feats = [self.stem(x)]
        y = self.pool(feats[0])
        for stage in self.stages:
            y = stage(y)
            feats.append(y)
        return feats


def _conv_bn_relu(in_ch: int, out_ch: int) -> nn.Sequential:
    return nn.Sequential(nn.Conv2d(in_ch, out_ch, 3, padding=1, bias=False), nn.BatchNorm2d(out_ch),
                         nn.ReLU(inplace=True))


class DecoderBlock(nn.Module):
    def __init__(self, in_ch: int, skip_ch: int, out_ch: int):
        super().__init__()
        self.conv = nn.Sequential(_conv_bn_relu(in_ch + skip_ch, out_ch), _conv_bn_relu(out_ch, out_ch))

    def forward(self, x, skip=None):
        x = F.interpolate(x, scale_factor=2.0, mode="nearest")
        if skip is not None:
            x = torch.cat([x, skip], dim=1)
        return self.conv(x)


class UNetDecoder(nn.Module):
    """Five blocks from the /32 map up to full resolution (skips /16, /8, /4, /2, none), then a 3x3 head."""

    def __init__(self, encoder_channels: tuple[int, ...], cfg: NetConfig):
        super().__init__()
        skips = list(reversed(encoder_channels[:-1])) + [0]  # layer3, layer2, layer1, stem, none
        in_chs = [encoder_channels[-1]] + list(cfg.decoder_channels[:-1])
        self.blocks = nn.ModuleList(DecoderBlock(i, s, o) for i, s, o in zip(in_chs, skips, cfg.decoder_channels))
        self.head = nn.Conv2d(cfg.decoder_channels[-1], cfg.head_channels, 3, padding=1)

    def forward(self, feats: list[torch.Tensor]) -> torch.Tensor:
        skips = list(reversed(feats[:-1])) + [None]
        x = feats[-1]
        for block, skip in zip(self.blocks, skips):
            x = block(x, skip)
        return self.head(x)


class PairHead(nn.Module):
    """MLP over two concatenated descriptors; LeakyReLU before BatchNorm, as the reference."""

    def __init__(self, cfg: NetConfig):
        super().__init__()
        n = cfg.pair_hidden
        self.mlp = nn.Sequential(nn.Linear(2 * cfg.descriptor_size, n), nn.LeakyReLU(), nn.BatchNorm1d(n),
                                 nn.Linear(n, n), nn.LeakyReLU(), nn.BatchNorm1d(n), nn.Linear(n, 1))

    def forward(self, d1: torch.Tensor, d2: torch.Tensor) -> torch.Tensor:  # (N, D), (N, D) -> (N,)
        return self.mlp(torch.cat([d1, d2], dim=1)).squeeze(1)


class BiMaMaNet(nn.Module):
    def __init__(self, cfg: NetConfig):
        super().__init__()
        self.cfg = cfg
        self.encoder = Encoder(cfg)
        self.decoders = nn.ModuleDict({name: UNetDecoder(self.encoder.out_channels, cfg) for name in DECODERS})
        self.classifier = nn.Sequential(nn.AdaptiveAvgPool2d(1), nn.Flatten(), nn.Dropout(cfg.classifier_dropout),
                                        nn.Linear(self.encoder.out_channels[-1], NUM_PRIMITIVES))
        self.pair_head = PairHead(cfg)

    def encode(self, image: torch.Tensor) -> list[torch.Tensor]:
        return self.encoder(image)

    def classify(self, feats: list[torch.Tensor]) -> torch.Tensor:  # (B, 5) logits
        return self.classifier(feats[-1])

    def decode(self, feats: list[torch.Tensor], name: str) -> torch.Tensor:  # (B, R + E, H, W)
        return self.decoders[name](feats)

    def forward(self, image: torch.Tensor, decoders=DECODERS) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """Primitive logits and the requested decoder outputs (all five by default; lazy callers pass fewer)."""
        feats = self.encode(image)
        return self.classify(feats), {name: self.decode(feats, name) for name in decoders}


def count_parameters(module: nn.Module) -> int:
    return sum(p.numel() for p in module.parameters())
