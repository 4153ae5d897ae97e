"""``smart priors export``: fused BEV prior features per frame for online models; ``smart priors route``: lane graphs
and BEV features precomputed along a navigation route (``route_priors``)."""

from __future__ import annotations

from pathlib import Path
from typing import List, Optional

import typer

from .options import DEVICE, WORKERS

app = typer.Typer(help="Prior features for online models.", no_args_is_help=True)


@app.command("export")
def priors_export_cmd(
    ckpt: Path = typer.Argument(...),
    data: str = typer.Option(..., "--data", help="Dataset folder or s3:// / gs:// URI."),
    out: Path = typer.Option(..., "--out"),
    split: Optional[str] = typer.Option(None, "--split"),
    splits: Optional[str] = typer.Option(None, "--splits"),
    device: Optional[str] = DEVICE,
    workers: Optional[int] = WORKERS,
) -> None:
    """Fused BEV prior features per frame (float16, keyed by frame id)."""
    from ..inference.priors import export_priors

    index = export_priors(ckpt, data, split, splits, out, device=device or "auto", workers=workers)
    typer.echo(f"{len(index['frames'])} frames → {out}", err=True)


@app.command("route")
def priors_route_cmd(
    run: Path = typer.Argument(..., help="Checkpoint (.pt) or run folder."),
    route: Path = typer.Argument(..., help="The route: a .gpx track, a .geojson LineString or a .csv of lat,lon."),
    out: Path = typer.Option(..., "--out", help="The route-prior file to write (one file per route)."),
    sd: str = typer.Option(
        ...,
        "--sd",
        help="SD roads: an OSM file (.osm, .osm.pbf), a folder of them, or "
        "overpass[:URL] (as a pipeline's [sd] source).",
    ),
    imagery: str = typer.Option(
        "simulated",
        "--imagery",
        help="mapbox[:tileset][@2x], an XYZ template, an .mbtiles "
        "file, a tile folder, or simulated (rendered from --hdmap).",
    ),
    spacing_m: float = typer.Option(10.0, "--spacing-m", help="Metres between precomputed poses along the route."),
    lateral_offset_m: float = typer.Option(
        0.0,
        "--lateral-offset-m",
        help="Poses this far left of the route (−: right), added to a CSV's lateral_offset_m column.",
    ),
    hdmap: List[Path] = typer.Option(
        [], "--hdmap", help="AV2 map JSON (repeat): ground-truth lanes in --frames and the scene of simulated imagery."
    ),
    city: Optional[str] = typer.Option(
        None, "--city", help="City code of --hdmap (default: SIM in a simulated world, else the map's name)."
    ),
    cache: Path = typer.Option(
        Path("cache"), "--cache", help="Cache root of tiles, Overpass and SD extracts (as a pipeline's cache_root)."
    ),
    zoom: int = typer.Option(20, "--zoom", min=0, max=24),
    cache_only: bool = typer.Option(
        False, "--cache-only", help="Never touch the network: every tile and Overpass answer must be cached."
    ),
    feature_dtype: str = typer.Option("int8", "--features", help="int8 (per-channel scale) or float16."),
    feature_stride: int = typer.Option(
        1,
        "--feature-stride",
        min=1,
        help="Average-pool the BEV features by this "
        "factor before storing (smaller files; lookups sample the coarser grid).",
    ),
    compression: str = typer.Option("zlib", "--compression", help="zlib or none (per record section)."),
    frames: Optional[Path] = typer.Option(
        None,
        "--frames",
        help="Also write the route's poses as a dataset folder (for smart predict / smart eval on the same poses).",
    ),
    batch_size: Optional[int] = typer.Option(None, "--batch-size", min=1, help="Default: the run's [predict]."),
    device: Optional[str] = DEVICE,
) -> None:
    """Priors precomputed along a navigation route: lane graphs and BEV features, one record per pose."""
    from smartdata.errors import ConfigError
    from smartdata.route.rows import RouteSourceSettings

    from ..inference.route_file import COMPRESSIONS, FEATURE_DTYPES
    from ..inference.route_priors import precompute_route_priors

    if feature_dtype not in FEATURE_DTYPES:
        raise ConfigError(f"--features {feature_dtype!r}: use one of {', '.join(FEATURE_DTYPES)}")
    if compression not in COMPRESSIONS:
        raise ConfigError(f"--compression {compression!r}: use one of {', '.join(COMPRESSIONS)}")
    sources = RouteSourceSettings(
        sd=_resolved(sd), imagery=_resolved(imagery), hd_maps=tuple(str(m) for m in hdmap), city=city or "",
        cache_root=str(cache), zoom=zoom, cache_only=cache_only,
    )  # fmt: skip
    summary = precompute_route_priors(
        run, route, out, sources, spacing_m, lateral_offset_m, feature_dtype, compression, feature_stride,
        batch_size, device or "auto", frames,
    )  # fmt: skip
    typer.echo(summary.line(), err=True)


def _resolved(spec: str) -> str:
    """A local path made absolute (the build resolves a pipeline's paths the same way); names and URLs as given."""
    if spec.startswith(("http://", "https://", "overpass", "mapbox")) or spec == "simulated":
        return spec
    return str(Path(spec).resolve())
