"""World files (``.jgw`` / ``.pgw`` / ``.tfw`` / ``.wld``) and ``.prj`` files beside an image.

A world file is six numbers, one a line: A (pixel size along x), D and B (rotation terms), E (pixel size along
y, negative for north-up images), C and F (the map coordinates of the *centre* of the upper-left pixel). The
CRS of those coordinates is in the ``.prj`` beside the image: WKT (ESRI's or OGC's), a PROJ string or an
``EPSG:<code>``. Sidecars are found by the usual names: ``name.jgw`` for ``name.jpg`` (first and last letter of
the suffix + w), ``name.jpgw`` (suffix + w) and ``name.wld``; the ``.prj`` is ``name.prj``.
"""

from __future__ import annotations

import math
from pathlib import Path

from pyproj import CRS
from pyproj.exceptions import CRSError

from ..errors import InputFileError
from .pixel_georef import PixelGeoreference


def world_file_candidates(image: Path) -> list[Path]:
    """Where a world file of ``image`` may lie, in the order they are tried."""
    ext = image.suffix.lstrip(".")
    names = [f"{image.stem}.{ext[0]}{ext[-1]}w", f"{image.name}w", f"{image.stem}.wld"] if ext else []
    out: list[Path] = []
    for n in names:
        stem, _, suffix = n.rpartition(".")
        for variant in (n, f"{stem}.{suffix.upper()}"):
            p = image.with_name(variant)
            if p not in out:
                out.append(p)
    return out


def find_world_file(image: Path) -> Path | None:
    return next((p for p in world_file_candidates(image) if p.is_file()), None)


def find_prj(image: Path) -> Path | None:
    return next((p for p in (image.with_suffix(".prj"), image.with_suffix(".PRJ")) if p.is_file()), None)


def read_prj(path: Path) -> CRS:
    """The CRS of a ``.prj`` file (InputFileError naming the file when pyproj does not know it)."""
    try:
        text = path.read_text(errors="replace").strip()
    except OSError as exc:
        raise InputFileError(path, f"cannot read the .prj file ({exc.strerror})") from None
    if not text:
        raise InputFileError(path, "the .prj file is empty: write the image's CRS there as WKT or EPSG:<code>")
    try:
        return CRS.from_user_input(text)
    except CRSError as exc:
        raise InputFileError(
            path, f"not a CRS pyproj knows ({str(exc)[:120]}); write it as WKT, a PROJ string or EPSG:<code>"
        ) from None


def read_world_file(path: Path, crs: CRS) -> PixelGeoreference:
    """The six numbers of a world file (InputFileError naming the file when they are not six finite numbers)."""
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError as exc:
        raise InputFileError(path, f"cannot read the world file ({exc.strerror})") from None
    if len(lines) != 6:
        raise InputFileError(
            path, f"a world file holds 6 numbers, one a line (A, D, B, E, C, F); this one has {len(lines)} lines"
        )
    try:
        values = [float(ln) for ln in lines]
    except ValueError:
        bad = next(ln for ln in lines if not _is_float(ln))
        raise InputFileError(path, f"a world file holds 6 numbers, one a line; {bad[:40]!r} is not a number") from None
    if not all(math.isfinite(v) for v in values):
        raise InputFileError(path, f"the world file holds a non-finite number: {values}")
    try:
        A, D, B, E, C, F = values
        return PixelGeoreference.from_world_file(A, D, B, E, C, F, crs)
    except ValueError as exc:
        raise InputFileError(path, f"unusable world file: {exc}") from None


def world_file_georef(image: Path) -> PixelGeoreference | None:
    """The georeference from the world file and ``.prj`` beside ``image``; None when it has no world file."""
    wld = find_world_file(image)
    if wld is None:
        return None
    prj = find_prj(image)
    if prj is None:
        raise InputFileError(
            wld,
            f"a world file without a CRS: add {image.with_suffix('.prj').name} beside it (WKT, a PROJ string or "
            "EPSG:<code>)",
        )
    return read_world_file(wld, read_prj(prj))


def _is_float(s: str) -> bool:
    try:
        float(s)
        return True
    except ValueError:
        return False
