"""Named model configurations (a small registry) and overrides; TOML files only name one and override fields.

| name | backbone | D | BEV grid | queries | SD layers | decoder layers | use |
| --- | --- | --- | --- | --- | --- | --- | --- |
| smart_paper | ResNet-50 | 256 | 200 × 100 | 200 | 3 | 6 | the paper's sizes |
| smart_small | ResNet-18 | 128 | 100 × 50 | 100 | 2 | 3 | CPU experiments |
| smart_tiny | ResNet-18 (half width) | 64 | 50 × 25 | 48 | 1 | 2 | tests, trains on 2 CPU cores in minutes |
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

from .errors import ModelConfigError

MODALITIES = ("both", "sd", "sat")


@dataclass(frozen=True)
class ModelConfig:
    name: str
    backbone: str = "resnet50"  # resnet18 | resnet34 | resnet50
    backbone_width: int = 64  # channels of the stem (torchvision: 64); smaller for tiny models
    d_model: int = 256
    n_heads: int = 8
    bev_h: int = 200  # along x (front at row 0), the DESIGN.md BEV grid
    bev_w: int = 100
    num_queries: int = 200
    sd_layers: int = 3
    sd_max_polylines: int = 64
    decoder_layers: int = 6
    deform_points: int = 4
    gcn_layers: int = 1
    num_points: int = 11
    image_h: int = 500  # satellite crop fed to the backbone (resized from the shard's JPEG)
    image_w: int = 250
    modality: str = "both"  # both | sd | sat  (the paper's ablation)
    ffn_dim: int = 512
    dropout: float = 0.1
    # loss weights
    w_cls: float = 2.0
    w_pts: float = 5.0
    w_topo: float = 1.0

    def __post_init__(self) -> None:
        if self.modality not in MODALITIES:
            raise ModelConfigError(f"modality must be one of {MODALITIES}, got {self.modality!r}")
        if self.d_model % self.n_heads:
            raise ModelConfigError(f"d_model {self.d_model} must be divisible by n_heads {self.n_heads}")
        if self.backbone not in ("resnet18", "resnet34", "resnet50"):
            raise ModelConfigError(f"unknown backbone {self.backbone!r}: use resnet18, resnet34 or resnet50")

    def to_json(self) -> dict:
        return asdict(self)


REGISTRY: dict[str, ModelConfig] = {
    "smart_paper": ModelConfig("smart_paper"),
    "smart_small": ModelConfig("smart_small", backbone="resnet18", d_model=128, n_heads=4, bev_h=100, bev_w=50, num_queries=100,
                               sd_layers=2, decoder_layers=3, ffn_dim=256, image_h=250, image_w=125),
    "smart_tiny": ModelConfig("smart_tiny", backbone="resnet18", backbone_width=16, d_model=64, n_heads=4, bev_h=50, bev_w=25,
                              num_queries=48, sd_layers=1, decoder_layers=2, deform_points=4, ffn_dim=128, image_h=200, image_w=100,
                              dropout=0.0),
}


def get_config(name: str, **overrides) -> ModelConfig:
    if name not in REGISTRY:
        raise ModelConfigError(f"unknown model configuration {name!r}: use one of {sorted(REGISTRY)}")
    known = {f.name for f in fields(ModelConfig)}
    bad = set(overrides) - known
    if bad:
        raise ModelConfigError(f"unknown model settings {sorted(bad)}; known: {sorted(known - {'name'})}")
    return replace(REGISTRY[name], **overrides)
