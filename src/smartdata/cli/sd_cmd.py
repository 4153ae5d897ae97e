"""``smart sd crop``: ego-frame OSM road polylines for one pose or for a frames file."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import numpy as np
import typer

from ..av2.frames import load_frames_json
from ..errors import ConfigError
from ..geo.coordinates import check_pose
from ..geometry.region import DEFAULT_REGION
from ..sd.attributes import highway_filter
from ..sd.regional_index import RegionalSDIndex
from ..sd.source import load_roads_for_points
from .common import emit_json

app = typer.Typer(help="SD maps from OpenStreetMap.", no_args_is_help=True)


@app.command("crop")
def crop_cmd(
    source: str = typer.Argument(..., help="An OSM file (.osm, .osm.pbf, .osm.xml.gz) or overpass[:URL]."),
    lat: Optional[float] = typer.Option(None, "--lat", help="Ego latitude, degrees."),
    lon: Optional[float] = typer.Option(None, "--lon", help="Ego longitude, degrees."),
    heading_enu_deg: Optional[float] = typer.Option(
        None, "--heading-enu-deg", help="Ego heading, degrees counter-clockwise from true east."
    ),
    frames: Optional[Path] = typer.Option(None, "--frames", help="Frames from `smart av2 frames --json`."),
    margin_m: float = typer.Option(0.0, "--margin-m", help="Extra margin around the 100 m x 50 m region."),
    highways: str = typer.Option(
        "drivable", "--highways", help="'drivable', 'all', or a comma list of highway values."
    ),
    cache_dir: Path = typer.Option(Path("cache/overpass"), "--cache-dir", help="Overpass response cache."),
    cache_only: bool = typer.Option(False, "--cache-only", help="Never touch the network (Overpass)."),
    max_attempts: int = typer.Option(6, "--max-attempts", help="Overpass: tries per query before giving up."),
    as_json: bool = typer.Option(False, "--json", help="One JSON list on stdout."),
) -> None:
    """OSM roads in the ego frame, clipped to the region, with road class, lanes and one-way."""
    if frames is not None:
        items = [(f.frame_id, f.lat_deg, f.lon_deg, f.heading_enu_rad) for f in load_frames_json(frames)]
    elif lat is not None and lon is not None and heading_enu_deg is not None:
        check_pose(lat, lon, heading_enu_deg, "--lat/--lon/--heading-enu-deg")
        items = [(f"{lat:.7f}_{lon:.7f}", lat, lon, math.radians(heading_enu_deg))]
    else:
        raise ConfigError("give --lat, --lon and --heading-enu-deg, or --frames FRAMES.json")
    values = highway_filter(highways)
    lats = np.array([i[1] for i in items])
    lons = np.array([i[2] for i in items])
    roads = load_roads_for_points(source, lats, lons, margin_m, cache_dir, cache_only, max_attempts)
    index = RegionalSDIndex(roads, values)
    outside = [
        fid for fid, la, lo, _ in items if not index.covers(la, lo, DEFAULT_REGION.footprint_radius_m + margin_m)
    ]
    if outside:
        raise ConfigError(
            f"{source}: {len(outside)} of {len(items)} pose(s) lie outside the extract's coverage "
            f"(first: {outside[0]}); use an extract that covers them, or Overpass"
        )
    crops = [index.crop(la, lo, h, fid, margin_m=margin_m) for fid, la, lo, h in items]
    if as_json:
        emit_json([c.to_json() for c in crops])
        return
    for c in crops:
        typer.echo(f"{c.frame_id}: {len(c.polylines)} polylines")
    if roads.skipped:
        typer.echo(f"{len(roads.skipped)} way(s) skipped (missing node locations)", err=True)
