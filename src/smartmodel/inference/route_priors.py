"""``smart priors route``: priors precomputed along a navigation route (SMART §III: "can be precomputed using future
geo-locations of the ego-vehicle derived from the navigation route"), into one route-prior file (``route_file``).

Route → poses every ``spacing_m`` metres (``smartdata.route``) → rows through the build's own sources and caches
(``smartdata.route.rows``) → the model, batch by batch, exactly as ``smart predict`` runs it (``encode_row`` with
the run's encode settings, ``batched_outputs``, the run's ``[predict]`` settings: topology threshold, junction
connectors, border snap) → per pose the lane graph in the evaluator's form and the fused BEV features
(``out["bev"]``), coded as
``int8`` with a per-channel scale (or ``float16``), one record per pose. With ``frames_out`` the rows are also
written as a dataset folder, so that ``smart predict`` / ``smart eval`` can check the file on the same poses.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from rich.console import Console

from smartdata.errors import ConfigError
from smartdata.geometry.region import DEFAULT_REGION
from smartdata.route.poses import sample_poses
from smartdata.route.route_input import read_route
from smartdata.route.rows import RouteRows, RouteSourceSettings, prepare_route_rows, route_id_of, write_pose_dataset
from smartdata.tiles.redact import redact_text

from ..errors import DataError
from .route_file import RouteFileWriter


@dataclass(frozen=True)
class RouteSummary:
    path: Path
    poses: int  # written
    poses_sampled: int
    skipped: list[dict]
    length_m: float
    bytes: int
    seconds: float

    @property
    def mb_per_km(self) -> float:
        return self.bytes / 1e6 / max(self.length_m / 1000.0, 1e-9)

    def line(self) -> str:
        per_pose = self.bytes / max(self.poses, 1) / 1e3
        return (
            f"{self.poses} poses ({self.poses_sampled - self.poses} skipped) along {self.length_m / 1000:.2f} km → "
            f"{self.path}: {self.bytes / 1e6:.2f} MB, {self.mb_per_km:.2f} MB/km ({per_pose:.0f} kB a pose; 50 km ≈ "
            f"{self.mb_per_km * 50 / 1000:.2f} GB), {self.poses / max(self.seconds, 1e-9):.1f} poses/s"
        )


def precompute_route_priors(
    run: str | Path,
    route_path: str | Path,
    out: str | Path,
    sources: RouteSourceSettings,
    spacing_m: float = 10.0,
    lateral_offset_m: float = 0.0,
    feature_dtype: str = "int8",
    compression: str = "zlib",
    feature_stride: int = 1,
    batch_size: int | None = None,
    device: str = "auto",
    frames_out: str | Path | None = None,
    console: Console | None = None,
) -> RouteSummary:
    t0 = time.perf_counter()
    route = read_route(route_path)  # a bad route fails before torch is imported
    poses = sample_poses(route, spacing_m, lateral_offset_m)

    import torch

    from ..data.batch_stream import EncodeSettings
    from ..data.samples import collate, encode_row
    from ..model.postprocess.predictions import frame_arrays
    from ..train.checkpoint import checkpoint_path, file_digest, load_run
    from ..train.device import resolve_device
    from .model_outputs import batched_outputs
    from .topology_calibration import run_threshold

    console = console or Console(stderr=True)
    route_id = route_id_of(route_path, spacing_m, lateral_offset_m)
    dev = resolve_device(device)
    loaded = load_run(run, dev)
    model, mcfg, settings = loaded.model, loaded.config, loaded.predict
    if feature_stride < 1 or mcfg.bev_h % feature_stride or mcfg.bev_w % feature_stride:
        raise ConfigError(
            f"--feature-stride {feature_stride} must divide the model's BEV grid {mcfg.bev_h} × {mcfg.bev_w}"
        )
    threshold = run_threshold(run, settings)  # the run's [predict], as smart predict
    connectors = settings.connectors()
    batch_size = batch_size or settings.batch_size
    enc = EncodeSettings.for_model(mcfg)  # no dataset: only a checkpoint's stored offsets of earlier versions
    rows = prepare_route_rows(poses, route_id, sources, console)
    writer = RouteFileWriter(out, feature_dtype, compression, feature_stride)
    by_id = {f.frame_id: k for k, f in enumerate(rows.frames)}
    written = 0

    def run_blocks() -> Iterator[list[dict]]:
        nonlocal written
        for block in rows.blocks():
            for a in range(0, len(block), batch_size):
                part = block[a : a + batch_size]
                samples = [
                    encode_row(r, enc.image_hw, enc.max_polylines, enc.num_points, enc.dense_hw, enc.correction)
                    for r in part
                ]
                for batch, outputs in batched_outputs(model, [collate(samples)], dev):
                    feats = outputs["bev"].float().cpu().numpy()
                    arrays = frame_arrays(outputs, threshold, connectors, settings.border_snap_m)
                    for fid, f, (pts, score, topo) in zip(batch["frame_ids"], feats, arrays):
                        k = by_id[fid]
                        pose = {
                            "pose_index": k,
                            "s_m": poses.s_m[k],
                            "lat_deg": poses.lat_deg[k],
                            "lon_deg": poses.lon_deg[k],
                            "heading_enu_rad": poses.heading_enu_rad[k],
                            "x_m": poses.x_m[k],
                            "y_m": poses.y_m[k],
                            "heading_local_rad": poses.heading_local_rad[k],
                            "lateral_offset_m": poses.lateral_offset_m[k],
                        }
                        writer.add(pose, pts, score, topo, f)
                        written += 1
            yield block

    try:
        with torch.inference_mode():
            if frames_out is not None:
                write_pose_dataset(frames_out, run_blocks(), f"route-{route_id}", _sources(rows))
            else:
                for _ in run_blocks():
                    pass
        if written == 0:
            reasons = sorted({s["reason"] for s in rows.skipped})[:3]
            raise DataError(
                f"{route.name}: no pose of the route could be cropped ({'; '.join(reasons) or 'no poses'}); "
                "give SD and imagery sources that cover the route"
            )
        footer = {
            "route": {
                "name": route.name,
                "route_id": route_id,
                "length_m": poses.length_m,
                "spacing_m": spacing_m,
                "lateral_offset_m": lateral_offset_m,
                "poses_sampled": len(poses),
                "city": rows.city,
            },
            "local_frame": {"lat0_deg": poses.frame.lat0_deg, "lon0_deg": poses.frame.lon0_deg},
            "grid": {
                "bev_h": mcfg.bev_h,
                "bev_w": mcfg.bev_w,
                "x_max_m": DEFAULT_REGION.x_max_m,
                "y_max_m": DEFAULT_REGION.y_max_m,
                "layout": "[D, H, W]: H along x (row 0 = front), W along y (column 0 = left)",
            },
            "lanes": {"form": "points [N, P, 3] m, confidence [N], topology [N, N] (evaluator's LaneSet)"},
            "model": {
                "config": mcfg.to_json(),
                "checkpoint_sha256": file_digest(run),
                "checkpoint": checkpoint_path(run).name,
                "topology_threshold": threshold,
                "junction_connectors": connectors is not None,
                "border_snap_m": settings.border_snap_m,
            },
            "sources": _sources(rows),
            "skipped": rows.skipped,
        }
        size = writer.close(footer)
    except BaseException:
        writer.abort()
        raise
    return RouteSummary(Path(out), written, len(poses), rows.skipped, poses.length_m, size, time.perf_counter() - t0)


def _sources(rows: RouteRows) -> dict:
    cfg = rows.cfg
    sd = Path(cfg.sd.source).name if Path(cfg.sd.source).is_absolute() else redact_text(cfg.sd.source)
    return {
        "sd": sd,
        "imagery": rows.sat_source,
        "map_source": rows.map_source,
        "zoom": cfg.imagery.zoom,
        "res_m_per_px": cfg.imagery.res_m_per_px,
    }
