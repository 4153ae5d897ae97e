"""``smart hdmap info | frames | lanegraph | show``: Lanelet2, OpenDRIVE, Apollo and lane-graph GeoJSON maps."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import typer

from ..av2.frames import load_frames_json
from ..av2.lane_graph import LaneGraphConfig, lane_graph_for_frame
from ..errors import ConfigError
from ..geo.coordinates import check_pose
from ..hdmap.detect import read_hd_map
from ..hdmap.drive_frames import DriveSamplingConfig, frame_at_pose, sample_drive_frames
from ..hdmap.render import write_map_png
from .common import emit_json

app = typer.Typer(
    help="Geo-referenced HD maps (Lanelet2, OpenDRIVE, Apollo, lane-graph GeoJSON): summary, frames, lane graphs.",
    no_args_is_help=True,
)

MAP_ARG = typer.Argument(
    ..., help="A Lanelet2 .osm, OpenDRIVE .xodr, Apollo base_map.bin or lane-graph .geojson (detected by content)."
)


@app.command("info")
def info_cmd(
    path: Path = MAP_ARG, as_json: bool = typer.Option(False, "--json", help="One JSON object on stdout.")
) -> None:
    """Format, vehicle lanes, lane km, successor links, WGS84 bounding box and CRS."""
    lane_map = read_hd_map(path)
    s = lane_map.summary().to_json()
    if as_json:
        emit_json(s)
        return
    for k, v in s.items():
        typer.echo(f"{k:12s} {v}")
    for note in lane_map.notes:
        typer.echo(f"note         {note}")


@app.command("frames")
def frames_cmd(
    path: Path = MAP_ARG,
    spacing_m: float = typer.Option(10.0, "--spacing-m", help="One frame every this many metres of lane."),
    one_direction: bool = typer.Option(False, "--one-direction", help="One frame per stretch, not per direction."),
    max_frames: int = typer.Option(0, "--max-frames", help="Keep the N frames nearest the median (0 = all)."),
    as_json: bool = typer.Option(False, "--json", help="One JSON list on stdout (the input of --frames)."),
) -> None:
    """Synthetic drive frames along the lane centrelines."""
    frames = sample_drive_frames(read_hd_map(path), DriveSamplingConfig(spacing_m, not one_direction, max_frames))
    if as_json:
        emit_json([f.to_json() for f in frames])
        return
    typer.echo(f"{len(frames)} frames")


@app.command("lanegraph")
def lanegraph_cmd(
    path: Path = MAP_ARG,
    lat: Optional[float] = typer.Option(None, "--lat", help="Ego latitude (degrees, WGS84)."),
    lon: Optional[float] = typer.Option(None, "--lon", help="Ego longitude (degrees, WGS84)."),
    heading_enu_deg: Optional[float] = typer.Option(None, "--heading-enu-deg", help="Ego heading, CCW from true east."),
    frames_file: Optional[Path] = typer.Option(
        None, "--frames", help="A frames JSON list (`smart hdmap frames --json`)."
    ),
    frame_id: Optional[str] = typer.Option(
        None, "--frame-id", help="Which frame of --frames (needed when it has several)."
    ),
    include_bike: bool = typer.Option(False, "--include-bike", help="Keep BIKE lanes too."),
    as_json: bool = typer.Option(False, "--json", help="JSON on stdout (OpenLane-V2 annotation shape)."),
) -> None:
    """The ground-truth lane graph of one pose, in the ego frame (the same JSON as `smart av2 lanegraph`)."""
    pose_given = [v is not None for v in (lat, lon, heading_enu_deg)]
    if frames_file is None and not all(pose_given):
        raise ConfigError("give --lat, --lon and --heading-enu-deg, or --frames FILE")
    if frames_file is not None and any(pose_given):
        raise ConfigError("give either --lat/--lon/--heading-enu-deg or --frames, not both")
    lane_map = read_hd_map(path)
    if frames_file is None:
        assert lat is not None and lon is not None and heading_enu_deg is not None  # all given (checked above)
        check_pose(lat, lon, heading_enu_deg, "--lat/--lon/--heading-enu-deg")
        frame = frame_at_pose(lane_map, lat, lon, math.radians(heading_enu_deg))
    else:
        frames = load_frames_json(frames_file)
        chosen = [f for f in frames if frame_id is None or f.frame_id == frame_id]
        if len(chosen) != 1:
            which = f" with id {frame_id!r}" if frame_id else ""
            raise ConfigError(
                f"{frames_file} holds {len(chosen)} frame(s){which}" + "; pass --frame-id with one of its frame ids"
            )
        frame = chosen[0]
    config = LaneGraphConfig(include_bike=include_bike)
    graph = lane_graph_for_frame(lane_map.hd_map, frame.city_SE3_ego(), frame.frame_id, config)
    if as_json:
        emit_json(graph.to_json())
        return
    typer.echo(f"{graph.frame_id}: {len(graph.lanes)} lanes, {int(graph.topology_lclc.sum())} edges")


@app.command("show")
def show_cmd(
    path: Path = MAP_ARG,
    out: Path = typer.Option(..., "--out", help="PNG to write."),
    size_px: int = typer.Option(2000, "--size-px", help="Longer side of the picture in pixels."),
) -> None:
    """Draw the lanes and successor links over a metric grid."""
    if size_px < 200:
        raise ConfigError(f"--size-px must be at least 200, got {size_px}")
    typer.echo(str(write_map_png(read_hd_map(path), out, size_px)))
