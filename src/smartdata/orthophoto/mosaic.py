"""An orthophoto source: one georeferenced image, or a folder of them (a mosaic), for ``[imagery] source``.

SOURCE names a file with an image suffix (``.jpg``, ``.jpeg``, ``.png``, ``.tif``, ``.tiff``) or a folder whose
top level holds such images. Each image is placed by, in this order: the GeoTIFF's own tags (TIFFs), else its
world file and ``.prj`` (``world_file.py``). A file named as the source must be placed; in a folder, images
without any georeference (a picture beside the tiles) are left out and listed in ``OrthoMosaic.unplaced``,
while a malformed world file, ``.prj`` or GeoTIFF stops with one line naming that file. The images may be in
different CRSs. Only headers are read here; pixels are read when a crop needs them (``image_pixels.py``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputFileError
from .geotiff import geotiff_georef
from .image_pixels import IMAGE_SUFFIXES, TIFF_SUFFIXES, ImagePixels, image_size_px
from .pixel_georef import PixelGeoreference
from .world_file import find_world_file, world_file_georef

ORTHOPHOTO_LABEL = "orthophoto"


@dataclass(frozen=True)
class OrthoImage:
    """One placed image: its file, pixel georeference and size, and its WGS84 bounding box."""

    path: Path
    georef: PixelGeoreference
    width_px: int
    height_px: int
    bbox_lonlat: tuple[float, float, float, float]  # (west, south, east, north) of its outline

    def pixels(self) -> ImagePixels:
        return ImagePixels(self.path)


@dataclass(frozen=True)
class OrthoMosaic:
    """The images of one source, in file-name order (where images overlap, the first one's pixels are used)."""

    source: Path
    images: tuple[OrthoImage, ...]
    unplaced: tuple[str, ...] = ()  # images of a folder without a georeference (left out)

    @property
    def label(self) -> str:
        """For rows (``sat_source``), manifests and messages: the file or folder name, never a full path."""
        if self.source.is_dir():
            return f"{ORTHOPHOTO_LABEL}:{self.source.name}/ ({len(self.images)} images)"
        return f"{ORTHOPHOTO_LABEL}:{self.source.name}"

    def covering(self, west: float, south: float, east: float, north: float) -> list[OrthoImage]:
        """The images whose bounding box meets the given WGS84 box."""
        return [
            im
            for im in self.images
            if im.bbox_lonlat[0] <= east
            and im.bbox_lonlat[2] >= west
            and im.bbox_lonlat[1] <= north
            and im.bbox_lonlat[3] >= south
        ]


def is_orthophoto_source(spec: str) -> bool:
    """Whether ``[imagery] source`` names a georeferenced image or a folder of them (not a tile folder)."""
    if spec.startswith(("http://", "https://", "mapbox")) or spec == "simulated":
        return False
    p = Path(spec)
    if p.suffix.lower() in IMAGE_SUFFIXES and not p.is_dir():
        return True
    if not p.is_dir():
        return False
    return any(_is_placed_candidate(f) for f in _top_level_images(p))


def _top_level_images(folder: Path) -> list[Path]:
    return sorted(
        f for f in folder.iterdir() if f.is_file() and not f.name.startswith(".") and f.suffix.lower() in IMAGE_SUFFIXES
    )


def _is_placed_candidate(f: Path) -> bool:
    return f.suffix.lower() in TIFF_SUFFIXES or find_world_file(f) is not None


def open_image(path: Path) -> OrthoImage | None:
    """One image with its georeference; None when it has none (no GeoTIFF tags, no world file)."""
    georef = geotiff_georef(path) if path.suffix.lower() in TIFF_SUFFIXES else None
    if georef is None:
        georef = world_file_georef(path)
    if georef is None:
        return None
    w, h = image_size_px(path)
    if w < 2 or h < 2:
        raise InputFileError(path, f"an image of {w} x {h} px is too small to cut crops from")
    t = np.linspace(0.0, 1.0, 9)
    xs = np.concatenate([t * w, np.full(9, float(w)), t[::-1] * w, np.zeros(9)])
    ys = np.concatenate([np.zeros(9), t * h, np.full(9, float(h)), t[::-1] * h])
    lon, lat = georef.px_to_lonlat(xs, ys)
    if not (np.all(np.isfinite(lon)) and np.all(np.isfinite(lat))):
        raise InputFileError(path, f"its georeference ({georef.crs_name()}) puts the image outside the earth")
    bbox = (float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max()))
    if bbox[3] > 90.0 or bbox[1] < -90.0:
        raise InputFileError(
            path, f"its georeference puts the image beyond the poles (lat {bbox[1]:.3f}…{bbox[3]:.3f}): check the CRS"
        )
    return OrthoImage(path, georef, w, h, bbox)


def open_orthophoto(spec: str | Path) -> OrthoMosaic:
    """The mosaic of ``spec`` (InputFileError naming the file or folder when there is nothing to cut from)."""
    p = Path(spec)
    if not p.exists():
        raise InputFileError(
            p, "orthophoto not found: give a georeferenced image (world file + .prj, or a GeoTIFF) or a folder of them"
        )
    if p.is_file():
        image = open_image(p)
        if image is None:
            names = ", ".join(c.name for c in [*_world_names(p), p.with_suffix(".prj")])
            raise InputFileError(p, f"the image has no georeference: add a world file ({names}) or use a GeoTIFF")
        return OrthoMosaic(p, (image,))
    images, unplaced = [], []
    for f in _top_level_images(p):
        image = open_image(f)
        if image is None:
            unplaced.append(f.name)
        else:
            images.append(image)
    if not images:
        raise InputFileError(
            p,
            "no georeferenced image in this folder (images with a world file and .prj, or GeoTIFFs, at its top level)",
        )
    return OrthoMosaic(p, tuple(images), tuple(unplaced))


def _world_names(image: Path) -> list[Path]:
    ext = image.suffix.lstrip(".")
    return [image.with_name(f"{image.stem}.{ext[0]}{ext[-1]}w")] if ext else []
