"""Named model configurations (a small registry), the measured recipe per modality, and overrides; TOML files only
name a configuration, its modality and (rarely) overrides.

| name | backbone | D | BEV grid | queries | SD layers | decoder layers | use |
| --- | --- | --- | --- | --- | --- | --- | --- |
| smart_paper | ResNet-50 | 256 | 200 × 100 | 200 | 3 | 6 | the paper's sizes with the recipe (GPU) |
| smart_paper_plain | ResNet-50 | 256 | 200 × 100 | 200 | 3 | 6 | the paper's architecture as published (comparison) |
| smart_small | ResNet-18 (half width) | 128 | 50 × 25 | 100 | 2 | 3 | CPU experiments (≈ 5 frames/s/core) |
| smart_tiny | ResNet-18 (quarter width) | 64 | 50 × 25 | 48 | 1 | 2 | tests and `make demo` (2 cores, minutes) |

The recipe (every configuration but ``smart_paper_plain``): the SD branch gets the explicit SD geometry of
each BEV cell (``sd_field``), 64 decoder slots seeded with the SD baseline's lane guesses (``num_proposals``) and a
direct look of the decoder at the two finest satellite levels (``decoder_sat_levels``); then ``MODALITY_RECIPE``
adds what was measured best for each modality (docs/experiments.md: the on/off rows and their commits):

| modality | dense heads | dense loss × | traced proposals | axis tracing | imagery registration | score × | points × |
| --- | --- | --- | --- | --- | --- | --- | --- |
| both | yes | 2 | 48 | yes | yes | 4 | 2 |
| sat | yes | 2 | 48 | yes | yes | 4 | 1 |
| sd | no | — | 0 | no | no | 1 | 1 |

Overrides apply after the recipe, so an ablation row switches one piece off by naming it. Prediction-time
settings (junction connectors, border snap, the topology threshold) live in ``predict_config.PredictConfig``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace
from typing import Any, TypedDict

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
    sd_field: bool = False  # add the explicit SD geometry of each BEV cell (SDField) to the BEV queries
    decoder_sat_levels: int = 0  # decoder layers also sample this many finest satellite levels directly (0: BEV only)
    num_proposals: int = 0  # query slots seeded with SD-baseline lane proposals (SD modalities only)
    refine_reference: bool = True  # decoder layers sample around the previous layer's lane (Deformable DETR refinement)
    aux_loss: bool = True  # losses on every decoder layer's prediction, not only the last
    quality_cls: bool = True  # lane scores trained to the match quality exp(−d / quality_scale_m) (quality focal loss)
    quality_scale_m: float = 2.0  # the quality's length scale (metres); 1 m measured worse in a 20-minute budget
    dense_aux: bool = False  # dense heads (lane heatmap, direction, offset, ends) on the stride-4 satellite features
    sat_proposals: int = 0  # query slots after the SD ones seeded with lanes traced in the dense maps (dense_aux)
    trace_axis: bool = False  # tracing walks the direction map's axis and orients each lane by its cells' vote
    register_imagery: bool = False  # training estimates each city's imagery offset to the HD map (train split)
    imagery_offsets_m: tuple = ()  # ((city, east m, north m), …): crops are registered by these first
    # loss weights
    w_cls: float = 2.0  # the score's weight in the loss and in the Hungarian matching cost
    score_loss_gain: float = 1.0  # the score loss only × this (the matching cost keeps w_cls)
    w_pts: float = 5.0
    w_topo: float = 1.0
    w_dense: float = 1.0

    def __post_init__(self) -> None:
        if self.modality not in MODALITIES:
            raise ModelConfigError(f"modality must be one of {MODALITIES}, got {self.modality!r}")
        if self.d_model % self.n_heads:
            raise ModelConfigError(f"d_model {self.d_model} must be divisible by n_heads {self.n_heads}")
        if self.sat_proposals < 0 or (self.sat_proposals and not self.dense_aux):
            raise ModelConfigError(
                f"sat_proposals = {self.sat_proposals} needs dense_aux = true and a count ≥ 0: the satellite proposals "
                "are lanes traced in the dense heads' maps"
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
        for entry in self.imagery_offsets_m:
            if not (
                len(entry) == 3 and isinstance(entry[0], str) and all(isinstance(v, (int, float)) for v in entry[1:])
            ):
                raise ModelConfigError(
                    f"imagery_offsets_m entries are (city, east metres, north metres), got {entry!r}"
                )
        if self.backbone not in ("resnet18", "resnet34", "resnet50"):
            raise ModelConfigError(f"unknown backbone {self.backbone!r}: use resnet18, resnet34 or resnet50")

    @property
    def dense_hw(self) -> tuple[int, int] | None:
        """The grid of the dense targets: stride 4 of the satellite input, else the BEV grid (None: no dense heads)."""
        if not self.dense_aux:
            return None
        if self.modality in ("both", "sat"):
            return (self.image_h // 4, self.image_w // 4)
        return (self.bev_h, self.bev_w)

    def to_json(self) -> dict:
        return asdict(self)


class _SDRecipe(TypedDict):
    sd_field: bool
    num_proposals: int
    decoder_sat_levels: int


_SD_RECIPE = _SDRecipe(sd_field=True, num_proposals=64, decoder_sat_levels=2)

REGISTRY: dict[str, ModelConfig] = {
    "smart_paper": ModelConfig("smart_paper", **_SD_RECIPE),
    "smart_paper_plain": ModelConfig("smart_paper_plain"),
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
        **_SD_RECIPE,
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

# What each modality adds to a configuration's base (measured: docs/experiments.md). A configuration whose name is
# in PLAIN_CONFIGS keeps its base as it is (the paper's architecture as published).
# The dense loss × 2: rows both_dense2 / sat_dense2, docs/experiments.md "The dense loss doubled"; the point loss
# × 2 for SD + satellite only: rows both_pts2 / sat_pts2, "The point loss doubled for SD + satellite"
_SAT_RECIPE = dict(
    dense_aux=True, sat_proposals=48, trace_axis=True, register_imagery=True, score_loss_gain=4.0, w_dense=2.0
)
MODALITY_RECIPE: dict[str, dict] = {"sat": _SAT_RECIPE, "both": {**_SAT_RECIPE, "w_pts": 10.0}, "sd": {}}
PLAIN_CONFIGS = frozenset({"smart_paper_plain"})

# Settings removed after they were measured not to help (docs/experiments.md names the commit of each
# measurement): a checkpoint that used one loads only with its neutral value.
REMOVED_SETTINGS: dict[str, object] = {
    "o2m_queries": 0,
    "o2m_repeats": None,  # any value (meaningless without o2m_queries)
    "w_o2m": None,
    "sd_gap_fill_m": 0.0,
    "sat_connectors": False,
    "field_refine": False,
    "field_rescore": 0.0,
    "dense_stride": 4,
    "sd_dropout": None,  # training only (SD input removed from some samples): a model trained with it loads
    "image_unshuffle": 1,
}
# Settings that moved to [predict] (predict_config.PredictConfig); a checkpoint that holds them keeps their values.
MOVED_TO_PREDICT = ("junction_connectors", "border_snap_m")


def get_config(name: str, **overrides: Any) -> ModelConfig:  # TOML / JSON values, checked below
    """The configuration ``name`` with its modality's recipe (``MODALITY_RECIPE``), then ``overrides``."""
    if name not in REGISTRY:
        raise ModelConfigError(f"unknown model configuration {name!r}: use one of {sorted(REGISTRY)}")
    kinds = {f.name: type(getattr(REGISTRY[name], f.name)) for f in fields(ModelConfig)}
    bad = set(overrides) - set(kinds)
    if bad:
        gone = sorted(bad & (set(REMOVED_SETTINGS) | set(MOVED_TO_PREDICT)))
        hint = f" ({', '.join(gone)}: removed or moved to [predict], see docs/experiments.md)" if gone else ""
        raise ModelConfigError(f"unknown model settings {sorted(bad)}{hint}; known: {sorted(set(kinds) - {'name'})}")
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
    modality = checked.get("modality", REGISTRY[name].modality)  # an unknown one is refused by ModelConfig
    recipe = {} if name in PLAIN_CONFIGS else MODALITY_RECIPE.get(modality, {})
    return replace(REGISTRY[name], **{**recipe, **checked})


def config_from_checkpoint(saved: dict) -> ModelConfig:
    """A checkpoint's stored ``model_config`` → the configuration. Every field is stored, so the recipe of today
    does not change an older model. A removed setting at its neutral value is dropped, any other value is refused
    in one line; the prediction settings it held (``MOVED_TO_PREDICT``) are read by ``predict_config_of``."""
    d = dict(saved)
    name = d.pop("name")
    for key, neutral in REMOVED_SETTINGS.items():
        value = d.pop(key, neutral)
        if neutral is not None and value != neutral:
            raise ModelConfigError(
                f"this checkpoint was trained with {key} = {value!r}, a setting removed after it was measured not to "
                "help (docs/experiments.md names the commit); predict with that commit of smart, or retrain"
            )
    for key in MOVED_TO_PREDICT:
        d.pop(key, None)
    return get_config(name, **d)
