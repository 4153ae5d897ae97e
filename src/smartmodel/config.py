"""Named model configurations (a small registry) and overrides; TOML files only name one and override fields.

| name | backbone | D | BEV grid | queries (SD proposals) | SD layers | decoder layers | SD field | use |
| --- | --- | --- | --- | --- | --- | --- | --- | --- |
| smart_paper | ResNet-50 | 256 | 200 × 100 | 200 (0) | 3 | 6 | no | the paper's sizes |
| smart_small | ResNet-18 (half width) | 128 | 50 × 25 | 100 (64) | 2 | 3 | yes | CPU experiments (≈ 5 frames/s/core) |
| smart_tiny | ResNet-18 (quarter width) | 64 | 50 × 25 | 48 (32) | 1 | 2 | yes | tests; trains on 2 cores in minutes |

All use the decoder's iterative reference refinement and auxiliary per-layer losses (``refine_reference``,
``aux_loss``). Two additions beyond the paper are on for the CPU sizes and can be switched on for
``smart_paper`` by overrides: ``sd_field`` (the explicit SD geometry of each BEV cell) and ``num_proposals``
(decoder queries seeded with the SD baseline's lane guesses, refined by the model).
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
    topo_dim: int = 256  # hidden width of the pairwise topology head
    num_points: int = 11
    image_h: int = 500  # satellite crop fed to the backbone (resized from the shard's JPEG)
    image_w: int = 250
    modality: str = "both"  # both | sd | sat  (the paper's ablation)
    ffn_dim: int = 512
    dropout: float = 0.1
    sd_field: bool = (
        False  # add the explicit SD geometry of each BEV cell (SDField) to the BEV queries; beyond the paper
    )
    decoder_sat_levels: int = 0  # decoder layers also sample this many finest satellite levels directly (0: BEV only)
    num_proposals: int = 0  # query slots seeded with SD-baseline lane proposals (SD modality only); beyond the paper
    refine_reference: bool = True  # decoder layers sample around the previous layer's lane (Deformable DETR refinement)
    aux_loss: bool = True  # losses on every decoder layer's prediction, not only the last
    quality_cls: bool = True  # lane scores trained to the match quality exp(−d / quality_scale_m) (quality focal loss)
    quality_scale_m: float = 2.0  # the quality's length scale (metres); 1 m measured worse in a 20-minute budget
    dense_aux: bool = False  # dense heads (lane heatmap, direction, offset) on the finest satellite level or the BEV
    dense_stride: int = 4  # dense fields at stride 4 of the image (layer1), or 2 (stem + layer1 + layer2, upsampled)
    sat_proposals: int = 0  # query slots after the SD ones seeded with lanes traced in the dense fields (dense_aux)
    sat_connectors: bool = False  # the traced satellite proposals gain junction connectors (needs sat_proposals)
    sd_gap_fill_m: float = 0.0  # SD proposals within this mean distance of a traced lane free their slot (0: off)
    trace_axis: bool = False  # tracing walks the direction field's axis and orients each lane by its cells' vote
    junction_connectors: bool = False  # predictions gain Bézier connectors between lanes that meet at a junction
    border_snap_m: float = 0.0  # predictions: lane ends this close to the crop's border, heading out, reach it (0: off)
    field_refine: bool = False  # predictions: lanes moved onto the dense fields' centrelines and lane ends
    field_rescore: float = 0.0  # predictions: score = σ(logit)^(1−W) · (dense fields' lane quality)^W (0: off)
    register_imagery: bool = False  # training estimates each city's imagery offset to the HD map (train split)
    imagery_offsets_m: tuple = ()  # ((city, east m, north m), …): crops are registered by these first
    o2m_queries: int = 0  # training only: extra free queries matched one-to-many (each GT lane o2m_repeats times)
    o2m_repeats: int = 3
    # loss weights
    w_cls: float = 2.0  # the score's weight in the loss and in the Hungarian matching cost
    score_loss_gain: float = 1.0  # the score loss only × this (the matching cost keeps w_cls)
    w_pts: float = 5.0
    w_topo: float = 1.0
    w_dense: float = 1.0
    w_o2m: float = 1.0  # weight of the one-to-many group's loss

    def __post_init__(self) -> None:
        if self.modality not in MODALITIES:
            raise ModelConfigError(f"modality must be one of {MODALITIES}, got {self.modality!r}")
        if self.d_model % self.n_heads:
            raise ModelConfigError(f"d_model {self.d_model} must be divisible by n_heads {self.n_heads}")
        if self.sat_proposals < 0 or (self.sat_proposals and not self.dense_aux):
            raise ModelConfigError(
                f"sat_proposals = {self.sat_proposals} needs dense_aux = true and a count ≥ 0: the satellite proposals "
                "are lanes traced in the dense heads' fields"
            )
        if self.sat_connectors and not self.sat_proposals:
            raise ModelConfigError(
                "sat_connectors = true needs sat_proposals > 0: the connectors join lanes traced in the dense fields"
            )
        if self.sd_gap_fill_m < 0 or (
            self.sd_gap_fill_m and not (self.modality == "both" and self.num_proposals and self.sat_proposals)
        ):
            raise ModelConfigError(
                f'sd_gap_fill_m = {self.sd_gap_fill_m} must be ≥ 0 metres (0: off) and needs modality = "both" with '
                "num_proposals > 0 and sat_proposals > 0: SD proposals are dropped where a traced lane already lies"
            )
        if not self.quality_scale_m > 0:
            raise ModelConfigError(
                f"quality_scale_m = {self.quality_scale_m} must be > 0 metres: a matched lane's score target is "
                "exp(−d / quality_scale_m), d its largest point distance to the GT lane"
            )
        if not self.score_loss_gain > 0:
            raise ModelConfigError(
                f"score_loss_gain = {self.score_loss_gain} must be > 0: it multiplies the lane-score loss "
                "(w_cls · quality focal loss); 1 leaves it as it is"
            )
        if self.o2m_queries < 0 or self.o2m_repeats < 1:
            raise ModelConfigError(
                f"o2m_queries must be ≥ 0 and o2m_repeats ≥ 1 (got {self.o2m_queries}, {self.o2m_repeats}): the "
                "one-to-many group has o2m_queries queries, each GT lane matched o2m_repeats times"
            )
        if self.border_snap_m < 0:
            raise ModelConfigError(f"border_snap_m must be ≥ 0 metres (0: off), got {self.border_snap_m}")
        if not 0.0 <= self.field_rescore <= 1.0 or (self.field_rescore and not self.dense_aux):
            raise ModelConfigError(
                f"field_rescore = {self.field_rescore} must lie in [0, 1] (0: off) and needs dense_aux = true: the "
                "scores are checked against the dense heads' fields"
            )
        if self.field_refine and not self.dense_aux:
            raise ModelConfigError(
                "field_refine = true needs dense_aux = true: the lanes are moved onto the dense heads' fields"
            )
        for entry in self.imagery_offsets_m:
            if not (
                len(entry) == 3 and isinstance(entry[0], str) and all(isinstance(v, (int, float)) for v in entry[1:])
            ):
                raise ModelConfigError(
                    f"imagery_offsets_m entries are (city, east metres, north metres), got {entry!r}"
                )
        if self.dense_stride not in (2, 4):
            raise ModelConfigError(f"dense_stride must be 2 or 4, got {self.dense_stride}")
        if self.backbone not in ("resnet18", "resnet34", "resnet50"):
            raise ModelConfigError(f"unknown backbone {self.backbone!r}: use resnet18, resnet34 or resnet50")

    @property
    def dense_hw(self) -> tuple[int, int] | None:
        """The grid of the dense targets: stride 4 of the satellite input, else the BEV grid (None: no dense heads)."""
        if not self.dense_aux:
            return None
        if self.modality in ("both", "sat"):
            return (self.image_h // self.dense_stride, self.image_w // self.dense_stride)
        return (self.bev_h, self.bev_w)

    def to_json(self) -> dict:
        return asdict(self)


REGISTRY: dict[str, ModelConfig] = {
    "smart_paper": ModelConfig("smart_paper"),
    "smart_small": ModelConfig(
        "smart_small",
        backbone="resnet18",
        backbone_width=32,
        d_model=128,
        n_heads=4,
        bev_h=50,
        bev_w=25,
        num_queries=100,
        sd_layers=2,
        decoder_layers=3,
        ffn_dim=256,
        topo_dim=64,
        image_h=250,
        image_w=125,
        sd_field=True,
        num_proposals=64,
        decoder_sat_levels=2,
    ),
    "smart_tiny": ModelConfig(
        "smart_tiny",
        backbone="resnet18",
        backbone_width=16,
        d_model=64,
        n_heads=4,
        bev_h=50,
        bev_w=25,
        num_queries=48,
        sd_layers=1,
        decoder_layers=2,
        deform_points=4,
        ffn_dim=128,
        topo_dim=64,
        image_h=200,
        image_w=100,
        dropout=0.0,
        sd_field=True,
        num_proposals=32,
        decoder_sat_levels=2,
    ),
}


def get_config(name: str, **overrides) -> ModelConfig:
    if name not in REGISTRY:
        raise ModelConfigError(f"unknown model configuration {name!r}: use one of {sorted(REGISTRY)}")
    kinds = {f.name: type(getattr(REGISTRY[name], f.name)) for f in fields(ModelConfig)}
    bad = set(overrides) - set(kinds)
    if bad:
        raise ModelConfigError(f"unknown model settings {sorted(bad)}; known: {sorted(set(kinds) - {'name'})}")
    checked = {}
    for key, value in overrides.items():
        kind = kinds[key]
        if kind is float and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)
        if kind is tuple and isinstance(value, list):  # TOML and JSON arrays
            value = tuple(tuple(v) if isinstance(v, list) else v for v in value)
        if type(value) is not kind:
            raise ModelConfigError(f"model setting {key} must be {kind.__name__}, got {value!r}")
        checked[key] = value
    return replace(REGISTRY[name], **checked)
