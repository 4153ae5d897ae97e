"""Frames to register an imagery source on without building a dataset (``smart sat register --source --hdmap``):
poses driven along an HD map's lanes, each with its GT lanes and the source's crop, as the build makes them."""

from __future__ import annotations

from pathlib import Path

from ..dataset.inputs import HDMapInput
from ..dataset.pipeline_config import DERIVED, ImagerySettings, PipelineConfig, SDSettings
from ..dataset.task import ImageryPlan, build_rows_for_input
from ..errors import RegistrationError
from ..hdmap.detect import read_hd_map
from ..hdmap.drive_frames import DriveSamplingConfig, sample_drive_frames
from ..orthophoto.mosaic import is_orthophoto_source
from ..raster.bev_grid import BEVGrid
from ..raster.satellite_crop import SatelliteCropper
from ..tiles.provider import open_tile_provider


def rows_over_hd_map(
    source: str,
    hdmap: Path,
    frames: int,
    cache_dir: Path,
    cache_only: bool = False,
    spacing_m: float = 10.0,
    zoom: int = 20,
    res_m_per_px: float = 0.2,
) -> list[dict]:
    """Up to ``frames`` rows along ``hdmap``'s lanes (every ``spacing_m``, both directions) with crops of
    ``source`` (tiles are fetched first, politely, unless ``cache_only``)."""
    drive = DriveSamplingConfig(spacing_m, True, frames)
    cfg = PipelineConfig(
        name="sat-register",
        roots=(str(hdmap),),
        drive=drive,
        sd=SDSettings(source=DERIVED),
        imagery=ImagerySettings(source=source, zoom=zoom, res_m_per_px=res_m_per_px, cache_only=cache_only),
        cache_root=str(cache_dir),
    )
    if not is_orthophoto_source(source):  # tiles: fetched once before the crops read them from the cache
        provider = open_tile_provider(source, cache_dir, cache_only)
        cropper = SatelliteCropper(provider, zoom, BEVGrid(res_m_per_px))
        poses = sample_drive_frames(read_hd_map(hdmap), drive)
        provider.prefetch(t for f in poses for t in cropper.tiles_for(f.lat_deg, f.lon_deg, f.heading_enu_rad))
    skipped: list[dict] = []
    rows = build_rows_for_input(HDMapInput(hdmap), cfg, ImageryPlan({}, {}, False, source, source), skipped, False)
    if not rows:
        why = f" (first reason: {skipped[0]['reason']})" if skipped else ""
        raise RegistrationError(f"{hdmap}: no frame along its lanes has a crop of {source}{why}")
    return rows
