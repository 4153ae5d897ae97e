"""``smart av2 frames`` and ``smart av2 lanegraph``."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.table import Table

from ..av2.frames import SamplingConfig, frame_at, sample_frames
from ..av2.hd_map import HDMap
from ..av2.inputs import discover_inputs
from ..av2.lane_graph import LaneGraphConfig, lane_graph_for_frame
from ..errors import ConfigError
from .common import emit_json

app = typer.Typer(help="Argoverse 2 inputs: frames and ground-truth lane graphs.", no_args_is_help=True)


@app.command("frames")
def frames_cmd(
    path: Path = typer.Argument(..., help="A scenario or sensor-log folder, or a root holding many."),
    rate_hz: float = typer.Option(2.0, "--rate-hz", help="Sampling rate (paper: 0.5; OpenLane-V2: 2)."),
    drop_still_m: float = typer.Option(
        0.0, "--drop-still-m", help="Drop frames closer than this to the last kept one (0: keep)."
    ),
    as_json: bool = typer.Option(False, "--json", help="One JSON list on stdout."),
) -> None:
    """Geo-referenced frames (city pose, WGS84, ENU heading)."""
    sampling = SamplingConfig(rate_hz, drop_still_m)
    frames = [f for item in discover_inputs(path) for f in sample_frames(item, sampling)]
    if as_json:
        emit_json([f.to_json() for f in frames])
        return
    table = Table(title=f"{len(frames)} frames")
    for col in ("frame_id", "city", "lat_deg", "lon_deg", "heading_enu_deg"):
        table.add_column(col)
    import math

    for f in frames:
        table.add_row(
            f.frame_id, f.city, f"{f.lat_deg:.7f}", f"{f.lon_deg:.7f}", f"{math.degrees(f.heading_enu_rad):.2f}"
        )
    Console().print(table)


@app.command("lanegraph")
def lanegraph_cmd(
    path: Path = typer.Argument(..., help="One scenario or sensor-log folder."),
    timestep: Optional[int] = typer.Option(None, "--timestep", help="Forecasting timestep (0–109)."),
    timestamp_ns: Optional[int] = typer.Option(None, "--timestamp-ns", help="Sensor-log pose timestamp."),
    include_bike: bool = typer.Option(False, "--include-bike", help="Keep BIKE lanes too."),
    as_json: bool = typer.Option(False, "--json", help="JSON on stdout (OpenLane-V2 annotation shape)."),
) -> None:
    """The ground-truth lane graph of one frame, in the ego frame."""
    items = discover_inputs(path)
    if len(items) != 1:
        raise ConfigError(f"{path} holds {len(items)} scenarios/logs; pass one scenario or log folder")
    item = items[0]
    hd_map = HDMap.from_json_file(item.map_path)
    frame = frame_at(item, hd_map, timestep=timestep, timestamp_ns=timestamp_ns)
    graph = lane_graph_for_frame(
        hd_map, frame.city_SE3_ego(), frame.frame_id, LaneGraphConfig(include_bike=include_bike)
    )
    if as_json:
        emit_json(graph.to_json())
        return
    typer.echo(f"{graph.frame_id}: {len(graph.lanes)} lanes, {int(graph.topology_lclc.sum())} edges")
