"""Opening a tile source by name and reading tile bytes through the cache.

SOURCE is ``mapbox`` (``mapbox[:tileset][@2x]``), an XYZ URL template (``http…{z}/{x}/{y}…``), an
``.mbtiles`` file or a tile folder. HTTP sources go through ``TileFetcher`` and ``TileCache``; local
sources are read directly. A georeferenced image or a folder of them (``smartdata/orthophoto``) is an imagery
source without tiles: ``raster/orthophoto_crop.py`` cuts its crops.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable

from ..errors import ConfigError, InputFileError
from ..orthophoto.mosaic import is_orthophoto_source, open_orthophoto
from ..retry_policy import RetryPolicy
from .cache import TileCache
from .http_fetcher import FetchReport, TileFetcher
from .sources import FolderSource, MBTilesSource, XYZTemplateSource, mapbox_cache_name, mapbox_source
from .tile_math import TileId


@dataclass
class TileProvider:
    name: str  # cache folder name / provenance, never a secret
    label: str  # for manifests and logs: a redacted description
    tile_size_px: int
    ext: str  # jpg, png, webp
    read: Callable[[TileId], bytes]
    fetcher: TileFetcher | None = None

    def prefetch(
        self, tiles: Iterable[TileId], on_done: Callable[[int], None] | None = None, fail_fast_after: int | None = None
    ) -> FetchReport | None:
        return self.fetcher.prefetch(tiles, on_done, fail_fast_after) if self.fetcher else None


@dataclass(frozen=True)
class TileLayout:
    """What planning needs of a source without opening it: cache name and extension, tile size, network or not."""

    name: str
    ext: str
    tile_size_px: int
    network: bool


def _mapbox_parts(spec: str) -> tuple[str, bool]:
    rest = spec[len("mapbox") :].lstrip(":")
    hires = rest.endswith("@2x") or spec.endswith("@2x")
    return rest.replace("@2x", "") or "mapbox.satellite", hires


def tile_layout(spec: str, tile_size_px: int | None = None) -> TileLayout:
    """The layout of a network source (needs no token); local sources are opened. An orthophoto (a georeferenced
    image or folder of them, ``smartdata/orthophoto``) has no tiles: size 0, nothing to plan or fetch."""
    if is_orthophoto_source(spec):
        mosaic = open_orthophoto(spec)  # checks the world files / GeoTIFF tags before any planning
        return TileLayout(f"orthophoto-{Path(spec).name}", mosaic.images[0].path.suffix.lstrip(".").lower(), 0, False)
    if spec == "mapbox" or spec.startswith("mapbox:") or spec.startswith("mapbox@"):
        tileset, hires = _mapbox_parts(spec)
        return TileLayout(mapbox_cache_name(tileset, hires), "jpg", 512 if hires else 256, True)
    if spec.startswith(("http://", "https://")):
        src = XYZTemplateSource(spec, tile_size_px=tile_size_px or 256)
        return TileLayout(src.name, src.ext, src.tile_size_px, True)
    p = open_tile_provider(spec, tile_size_px=tile_size_px)
    return TileLayout(p.name, p.ext, p.tile_size_px, False)


def open_tile_provider(
    spec: str,
    cache_root: str | Path = "cache",
    cache_only: bool = False,
    workers: int = 8,
    rate_limit_rps: float = 20.0,
    tile_size_px: int | None = None,
    policy: RetryPolicy | None = None,
    timeout_s: float = 15.0,
    sleep: Callable[[float], None] | None = None,
) -> TileProvider:
    if spec == "mapbox" or spec.startswith("mapbox:") or spec.startswith("mapbox@"):
        tileset, hires = _mapbox_parts(spec)
        source = mapbox_source(tileset=tileset, hires=hires)
    elif spec.startswith(("http://", "https://")):
        source = XYZTemplateSource(spec, tile_size_px=tile_size_px or 256)
    else:
        p = Path(spec)
        if p.suffix == ".mbtiles":
            src = MBTilesSource(p, tile_size_px or 256)
            return TileProvider(src.name, f"mbtiles:{p.name}", src.tile_size_px, src.ext, src.read)
        if is_orthophoto_source(spec):
            raise ConfigError(
                f"{spec} is a georeferenced image (or a folder of them), not a tile source: crops are cut from it "
                "directly ([imagery] source, smart sat crop --source); it serves no XYZ tiles"
            )
        if p.is_dir():
            folder = FolderSource(p, tile_size_px or 256)
            return TileProvider(folder.name, f"folder:{p.name}", folder.tile_size_px, folder.ext, folder.read)
        if not p.exists() and ("{z}" not in spec):
            raise InputFileError(
                p,
                "tile source not found: give mapbox, an http(s) XYZ template, an .mbtiles file, a tile folder or a "
                "georeferenced image (world file + .prj, GeoTIFF) or folder of them",
            )
        raise ConfigError(
            f"unknown tile source {spec!r}: give mapbox, an http(s) XYZ template, an .mbtiles file or a tile folder"
        )
    cache = TileCache(cache_root, source.name, source.ext)
    kwargs: dict[str, Any] = {"sleep": sleep} if sleep is not None else {}
    fetcher = TileFetcher(
        source,
        cache,
        workers=workers,
        rate_limit_rps=rate_limit_rps,
        policy=policy,
        cache_only=cache_only,
        timeout_s=timeout_s,
        **kwargs,
    )
    return TileProvider(
        source.name, f"xyz:{source.display_template}", source.tile_size_px, source.ext, fetcher.get, fetcher
    )
