"""OpenLane-V2 lane-centerline metrics (DET_l, TOP_ll; OLS from supplied traffic-element scores), numerically
identical to the official devkit v2.1 — see ``data/samples/openlane_v2_cases/SPEC_openlane_v2_metrics.md``.

In: ``io.load_lane_sets`` (JSON, official pickle, ``.npz``, dataset folder) or ``LaneSet.from_arrays``; out:
``write.write_predictions`` / ``write.LaneSetWriter`` (JSON, ``.npz``, official pickle). Imports no torch."""

from .evaluate import EvaluationResult, evaluate

__all__ = ["EvaluationResult", "evaluate"]
