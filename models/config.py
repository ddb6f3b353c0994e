"""Network configurations: typed, frozen, chosen by name (``paper`` or ``cpu``), one code path for both.

``paper`` is exactly the reference BiMaMa-Net (ResNeXt-50 32x4d encoder, U-Net decoders 256/192/128/96/64, 20
rotations, 8-dim embedding, pair head 128 wide). ``cpu`` is the same architecture made narrower and shallower so it
trains and runs on the project's 2-core CPU (a few M parameters, checkpoint well under 20 MB).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from models.errors import ConfigError


@dataclass(frozen=True)
class NetConfig:
    """Sizes of BiMaMa-Net. Changing any field changes the checkpoint layout."""

    name: str
    in_channels: int = 2  # grey + normalised depth
    image_height: int = 192  # network view rows (H)
    image_width: int = 256  # network view columns (W)
    stem_channels: int = 64  # stem conv7x7/2 output channels
    base_planes: int = 64  # ResNeXt stage-1 planes; stage i has base_planes * 2**i planes, output x4
    stage_blocks: tuple[int, ...] = (3, 4, 6, 3)  # bottleneck blocks per stage (ResNeXt-50)
    groups: int = 32  # grouped-conv cardinality
    width_per_group: int = 4  # "4d"
    decoder_channels: tuple[int, ...] = (256, 192, 128, 96, 64)  # U-Net blocks, deepest first
    num_rotations: int = 20  # value-map channels per decoder, theta = 2*pi*h/num_rotations
    embedding_size: int = 8  # per-pixel embedding channels after the value maps
    pair_hidden: int = 128  # width of the pair-head MLP
    classifier_dropout: float = 0.5

    def __post_init__(self):
        _check(len(self.stage_blocks) == 4 and all(b >= 1 for b in self.stage_blocks), "stage_blocks",
               self.stage_blocks, "need 4 stages with >= 1 block each")
        _check(len(self.decoder_channels) == 5 and all(c >= 1 for c in self.decoder_channels), "decoder_channels",
               self.decoder_channels, "need 5 positive channel counts (one per U-Net block)")
        width = int(self.base_planes * self.width_per_group / 64) * self.groups
        _check(width >= self.groups and self.base_planes >= 1, "base_planes", self.base_planes,
               "base_planes * width_per_group / 64 must be >= 1")
        for key in ("image_height", "image_width"):
            v = getattr(self, key)
            _check(isinstance(v, int) and v > 0 and v % 32 == 0, key, v, "must be a positive multiple of 32")
        for key in ("in_channels", "stem_channels", "num_rotations", "embedding_size", "pair_hidden", "groups"):
            v = getattr(self, key)
            _check(isinstance(v, int) and v > 0, key, v, "must be a positive integer")
        _check(0.0 <= self.classifier_dropout < 1.0, "classifier_dropout", self.classifier_dropout, "must be in [0, 1)")

    @property
    def head_channels(self) -> int:
        """Decoder output channels: value-map logits then the embedding."""
        return self.num_rotations + self.embedding_size

    @property
    def descriptor_size(self) -> int:
        """(logit, cos, sin, row, col, embedding...)."""
        return 5 + self.embedding_size

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


def _check(ok: bool, key: str, value, valid: str) -> None:
    if not ok:
        raise ConfigError(key, value, valid)


CONFIGS: dict[str, NetConfig] = {
    "paper": NetConfig(name="paper"),
    "cpu": NetConfig(name="cpu", stem_channels=32, base_planes=16, stage_blocks=(2, 2, 2, 2), groups=8,
                     width_per_group=8, decoder_channels=(64, 48, 32, 24, 16)),
}


def get_config(name: str, **overrides) -> NetConfig:
    """The named config, with optional field overrides (e.g. a smaller image for tests)."""
    if name not in CONFIGS:
        raise ConfigError("config", name, f"valid choices: {', '.join(CONFIGS)}")
    return config_from_dict({**CONFIGS[name].to_dict(), **overrides})


def config_from_dict(d: dict) -> NetConfig:
    """Build a config from a plain dict (checkpoint, file), naming any unknown key."""
    fields = {f.name: f for f in dataclasses.fields(NetConfig)}
    for key in d:
        if key not in fields:
            raise ConfigError(key, d[key], f"unknown key; valid keys: {', '.join(fields)}")
    if "name" not in d:
        raise ConfigError("name", None, "missing; every config needs a name")
    kw = {k: (tuple(v) if isinstance(v, list) else v) for k, v in d.items()}
    return NetConfig(**kw)
