"""``smart sim``: simulated worlds and simulated imagery (always labelled simulated)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from ..errors import ConfigError
from ..sim.imagery import render_imagery_for_maps
from .common import emit_json

app = typer.Typer(help="Simulated worlds and imagery (labelled simulated).", no_args_is_help=True)


@app.command("imagery")
def imagery_cmd(
    hdmap: List[Path] = typer.Option(
        ..., "--hdmap", help="AV2 log_map_archive_*.json (repeat for several maps of one city)."
    ),
    city: str = typer.Option(..., "--city", help="AV2 city code or name (ATX, PIT, …)."),
    out: Path = typer.Option(..., "--out", help="Tile folder <z>/<x>/<y>.jpg, or a path ending in .mbtiles."),
    seed: int = typer.Option(0, "--seed"),
    zoom: int = typer.Option(20, "--zoom"),
    offset_m: Optional[str] = typer.Option(
        None, "--offset-m", help="Georegistration offset 'dx,dy' in metres (default: drawn from the seed, 0–2 m)."
    ),
) -> None:
    """Render simulated aerial tiles for real AV2 maps."""
    off = _offset_pair(offset_m) if offset_m else None
    fmt = "mbtiles" if str(out).endswith(".mbtiles") else "folder"
    emit_json(render_imagery_for_maps(hdmap, city, out, seed, zoom, off, fmt))


def _offset_pair(text: str) -> tuple[float, float]:
    """``--offset-m 'dx,dy'`` → (dx, dy) metres; anything else is one error naming the option."""
    try:
        dx, dy = (float(v) for v in text.split(","))
    except ValueError:
        raise ConfigError(f"--offset-m {text!r}: give two numbers 'dx,dy' in metres, e.g. 0.5,-1.2") from None
    return dx, dy


@app.command("city")
def city_cmd(
    seed: int = typer.Option(0, "--seed"),
    size_m: float = typer.Option(2000.0, "--size-m", help="World side length in metres."),
    out: Path = typer.Option(..., "--out"),
    lat0: Optional[float] = typer.Option(
        None, "--lat0", help="Latitude of the world centre (default near the AV2 Austin origin)."
    ),
    lon0: Optional[float] = typer.Option(None, "--lon0"),
    scenarios: int = typer.Option(100, "--scenarios", help="AV2-format scenarios to write (11 s each)."),
    mbtiles: bool = typer.Option(False, "--mbtiles", help="Write the imagery as tiles.mbtiles instead of a folder."),
    osm_profile: str = typer.Option(
        "light", "--osm-profile", help="How the OSM differs from the HD map: light, or real_sample (osm_degradation)."
    ),
    render_style: str = typer.Option(
        "clean",
        "--render-style",
        help="Aerial renderer: clean, or real_stats (shadows, paint and asphalt drawn towards the real tiles' "
        "statistics; docs/real_imagery.md).",
    ),
) -> None:
    """A procedural city: HD map, AV2 scenarios, OSM extract, aerial tiles, world.json (all simulated)."""
    from ..geo.coordinates import check_lat_lon
    from ..sim.world import DEFAULT_LAT0, DEFAULT_LON0, WorldParams, make_world

    lat0 = lat0 if lat0 is not None else DEFAULT_LAT0
    lon0 = lon0 if lon0 is not None else DEFAULT_LON0
    check_lat_lon(lat0, lon0, "--lat0/--lon0")
    if not (size_m > 0 and scenarios >= 0):
        raise ConfigError(f"--size-m must be > 0 and --scenarios ≥ 0 (got {size_m}, {scenarios})")
    from ..sim.osm_degradation import profile

    profile(osm_profile)  # an unknown name fails before any work
    from ..sim.aerial_renderer import RENDER_STYLES

    if render_style not in RENDER_STYLES:
        raise ConfigError(f"--render-style {render_style!r}: use one of {', '.join(RENDER_STYLES)}")
    params = WorldParams(
        seed,
        size_m,
        lat0,
        lon0,
        scenarios,
        tiles_format="mbtiles" if mbtiles else "folder",
        osm_profile=osm_profile,
        render_style=render_style,
    )
    world = make_world(params, out)
    emit_json({"world": str(out), "counts": world["counts"], "timing_s": world["timing_s"], "label": world["label"]})


@app.command("osm")
def osm_cmd(
    world_dir: Path = typer.Argument(..., help="A world folder made by `smart sim city`."),
    osm_profile: str = typer.Option(..., "--osm-profile", help="real_sample (see osm_degradation)."),
) -> None:
    """Rewrite a world's OSM extract with another degradation profile; HD map, scenarios and imagery unchanged
    (rebuild the dataset afterwards: the SD columns change, the satellite and lane columns do not)."""
    from ..sim.world import rewrite_osm

    world = rewrite_osm(world_dir, osm_profile)
    emit_json({"world": str(world_dir), "osm_profile": osm_profile, "osm_ways": world["counts"]["osm_ways"]})
