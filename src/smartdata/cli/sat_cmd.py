"""``smart sat crop``: georegistered BEV satellite crops for one pose or a frames file; ``smart sat register``
(``sat_register_cmd.py``): the imagery's offset against an HD map, with a before/after picture."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Optional

import typer

from ..av2.frames import load_frames_json
from ..errors import ConfigError
from ..geo.coordinates import check_pose
from ..orthophoto.mosaic import is_orthophoto_source, open_orthophoto
from ..raster.bev_grid import BEVGrid
from ..raster.orthophoto_crop import OrthophotoCropper, OutsideImagery
from ..raster.satellite_crop import SatelliteCropper, write_rgb_png
from ..tiles.provider import open_tile_provider
from .sat_register_cmd import sat_register_cmd

app = typer.Typer(help="Satellite crops in the ego frame.", no_args_is_help=True)
app.command("register")(sat_register_cmd)


@app.command("crop")
def crop_cmd(
    source: str = typer.Option(
        ...,
        "--source",
        help="mapbox, an XYZ URL template, an .mbtiles file, a tile folder, or a georeferenced image "
        "(world file + .prj, GeoTIFF) or folder of them.",
    ),
    out: Path = typer.Option(..., "--out", help="PNG path (one pose) or folder (--frames)."),
    lat: Optional[float] = typer.Option(None, "--lat"),
    lon: Optional[float] = typer.Option(None, "--lon"),
    heading_enu_deg: Optional[float] = typer.Option(
        None, "--heading-enu-deg", help="Degrees counter-clockwise from true east."
    ),
    frames: Optional[Path] = typer.Option(None, "--frames", help="Frames from `smart av2 frames --json`."),
    res_m_per_px: float = typer.Option(0.2, "--res-m-per-px"),
    zoom: int = typer.Option(20, "--zoom"),
    cache_dir: Path = typer.Option(
        Path("cache"), "--cache-dir", help="Root of the tile cache (cache/tiles/<source>/…)."
    ),
    cache_only: bool = typer.Option(False, "--cache-only", help="Never touch the network."),
    workers: int = typer.Option(8, "--workers", help="Concurrent tile downloads."),
    rate_limit_rps: float = typer.Option(20.0, "--rate-limit-rps", help="Tile requests per second, at most."),
) -> None:
    """Write the BEV crop(s) as RGB PNG: row 0 = front, column 0 = left (500 x 250 at the defaults)."""
    if frames is not None:
        poses = [(f.frame_id, f.lat_deg, f.lon_deg, f.heading_enu_rad) for f in load_frames_json(frames)]
    elif lat is None or lon is None or heading_enu_deg is None:
        raise ConfigError("give --lat, --lon and --heading-enu-deg, or --frames FRAMES.json")
    else:
        check_pose(lat, lon, heading_enu_deg, "--lat/--lon/--heading-enu-deg")
    grid = BEVGrid(res_m_per_px)
    cropper: SatelliteCropper | OrthophotoCropper
    if is_orthophoto_source(source):  # the image's own pixels: nothing to fetch
        cropper, provider = OrthophotoCropper(open_orthophoto(source), grid), None
    else:
        provider = open_tile_provider(source, cache_dir, cache_only, workers, rate_limit_rps)
        cropper = SatelliteCropper(provider, zoom, grid)
    if frames is None:
        assert lat is not None and lon is not None and heading_enu_deg is not None  # checked above
        poses = [("", lat, lon, math.radians(heading_enu_deg))]
    if provider is not None and isinstance(cropper, SatelliteCropper):
        provider.prefetch(t for _, la, lo, h in poses for t in cropper.tiles_for(la, lo, h))
    if frames is None:
        _, la, lo, h = poses[0]
        write_rgb_png(out, cropper.crop(la, lo, h))
        return
    out.mkdir(parents=True, exist_ok=True)
    written = 0
    for fid, la, lo, h in poses:
        try:
            rgb = cropper.crop(la, lo, h)
        except OutsideImagery as exc:  # a frame off every georeferenced image
            typer.echo(f"{fid}: skipped ({exc})", err=True)
            continue
        write_rgb_png(out / f"{fid}.png", rgb)
        written += 1
    outside = f" ({len(poses) - written} outside the imagery)" if written < len(poses) else ""
    typer.echo(f"{written} crops written to {out}{outside}", err=True)
