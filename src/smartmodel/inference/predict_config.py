"""``[predict]``: how a model's outputs become lane graphs, stored with the model and applied by default by
``smart predict``, validation during training, topology calibration and ``smart priors``.

| key | default | meaning |
| --- | --- | --- |
| ``junction_connectors`` | true | Bézier connectors between lanes that meet at a junction |
| ``border_snap_m`` | 1.5 | lane ends this close to the crop's border, heading out, reach it (0: off) |
| ``topology_threshold`` | "calibration" | the link score mapped to 0.5: the run's calibration (else 0.5), or a number |
| ``batch_size`` | 8 | frames per forward pass |

Both post-processing steps were measured to help every modality on the tuning worlds (docs/experiments.md); a
checkpoint trained before this section existed keeps what its ``[model]`` said (both off unless it set them).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields
from typing import TYPE_CHECKING

from ..errors import ModelConfigError

if TYPE_CHECKING:  # torch-free here: the model's modules are imported where they are used
    from ..model.postprocess.junction_connectors import ConnectorSettings

CALIBRATION = "calibration"


@dataclass(frozen=True)
class PredictConfig:
    junction_connectors: bool = True
    border_snap_m: float = 1.5
    topology_threshold: str | float = CALIBRATION
    batch_size: int = 8

    def __post_init__(self) -> None:
        if not isinstance(self.junction_connectors, bool):
            raise ModelConfigError(
                f"[predict] junction_connectors must be true or false, got {self.junction_connectors!r}"
            )
        if isinstance(self.border_snap_m, bool) or not isinstance(self.border_snap_m, (int, float)):
            raise ModelConfigError(f"[predict] border_snap_m must be a number of metres, got {self.border_snap_m!r}")
        if not 0.0 <= self.border_snap_m <= 25.0:
            raise ModelConfigError(
                f"[predict] border_snap_m must lie in [0, 25] metres (0: off), got {self.border_snap_m}"
            )
        t = self.topology_threshold
        number = not isinstance(t, (bool, str)) and isinstance(t, (int, float)) and 0.0 < t < 1.0
        if t != CALIBRATION and not number:
            raise ModelConfigError(
                f'[predict] topology_threshold must be "{CALIBRATION}" or a number in (0, 1), got {t!r}'
            )
        if isinstance(self.batch_size, bool) or not isinstance(self.batch_size, int) or self.batch_size < 1:
            raise ModelConfigError(f"[predict] batch_size must be an integer ≥ 1, got {self.batch_size!r}")

    @classmethod
    def from_dict(cls, d: dict) -> "PredictConfig":
        known = {f.name for f in fields(cls)}
        bad = set(d) - known
        if bad:
            raise ModelConfigError(f"unknown [predict] settings {sorted(bad)}; known: {sorted(known)}")
        return cls(**d)

    def connectors(self) -> ConnectorSettings | None:
        """The junction-connector settings for ``model.postprocess`` (None when off)."""
        from ..model.postprocess.junction_connectors import ConnectorSettings

        return ConnectorSettings() if self.junction_connectors else None

    @property
    def fixed_threshold(self) -> float | None:
        """The topology decision threshold when it is a number; None: the run's calibration decides
        (``topology_calibration.read_threshold``)."""
        return None if self.topology_threshold == CALIBRATION else float(self.topology_threshold)

    def to_json(self) -> dict:
        return asdict(self)


def predict_config_of(state: dict) -> PredictConfig:
    """The prediction settings a checkpoint was trained with: its ``[predict]`` section, or, for a checkpoint
    from before that section, what its ``[model]`` held (``junction_connectors``, ``border_snap_m``; off by
    default then), so that its predictions stay what they were."""
    saved = (state.get("train_config") or {}).get("predict")
    if isinstance(saved, dict):
        return PredictConfig.from_dict(saved)
    old = state.get("model_config") or {}
    return PredictConfig(
        junction_connectors=bool(old.get("junction_connectors", False)),
        border_snap_m=float(old.get("border_snap_m", 0.0)),
    )


# No post-processing: the models' own lanes (validation and calibration callers that pass no settings).
PLAIN = PredictConfig(junction_connectors=False, border_snap_m=0.0)
