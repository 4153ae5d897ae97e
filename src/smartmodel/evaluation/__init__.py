"""OpenLane-V2 lane-centerline metrics (DET_l, TOP_ll; OLS from supplied traffic-element scores),
numerically identical to the official devkit v2.1 — see ``data/samples/openlane_v2_cases/SPEC_openlane_v2_metrics.md``."""

from .evaluate import EvaluationResult, evaluate

__all__ = ["EvaluationResult", "evaluate"]
