"""Tile sources behind one interface: ``name``, ``tile_size_px``, ``ext`` and ``read(tile) -> bytes``.

* ``XYZTemplateSource``: any HTTP URL template with ``{z}``, ``{x}``, ``{y}``, ``{-y}`` (TMS row), ``{q}``
  (quadkey), ``{s}`` (subdomain); 256- or 512-px tiles. Reading goes through the fetcher and cache
  (``provider.py``); the source itself only builds URLs.
* ``mapbox_source``: Mapbox Raster Tiles v4 (``mapbox.satellite``, zoom ≤ 22, optional ``@2x`` = 512 px,
  formats ``jpg``, ``jpg70``–``jpg90``, ``png``…), token from ``MAPBOX_ACCESS_TOKEN``.
* ``MBTilesSource``: an MBTiles SQLite file (rows in TMS order).
* ``FolderSource``: a folder ``<z>/<x>/<y>.<ext>``.

``name`` is what the cache path uses: it never contains a token.
"""

from __future__ import annotations

import hashlib
import os
import re
import sqlite3
import threading
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

from ..errors import AuthError, ConfigError, InputFileError, SourceError
from .redact import redact_url
from .tile_math import TileId, quadkey, tms_row

MAPBOX_TEMPLATE = "https://api.mapbox.com/v4/{tileset}/{{z}}/{{x}}/{{y}}{scale}.{fmt}?access_token={token}"


class TileNotFound(SourceError):
    """The source has no tile at that address (HTTP 404, a missing file or row)."""


@dataclass
class XYZTemplateSource:
    template: str
    tile_size_px: int = 256
    subdomains: tuple[str, ...] = ("a", "b", "c")
    name: str = ""
    headers: dict[str, str] = field(default_factory=dict)
    secrets: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        if not all(k in self.template for k in ("{z}", "{x}")) or not any(k in self.template for k in ("{y}", "{-y}")):
            if "{q}" not in self.template:
                raise ConfigError(
                    f"tile URL template {redact_url(self.template)!r} needs {{z}}/{{x}}/{{y}} (or {{-y}}, {{q}})"
                )
        if self.tile_size_px not in (256, 512):
            raise ConfigError(f"tile size must be 256 or 512 px, got {self.tile_size_px}")
        if not self.name:
            parts = urlsplit(self.template)
            host = re.sub(r"[^A-Za-z0-9.-]", "_", parts.netloc or "local")
            digest = hashlib.sha256(redact_url(self.template).encode()).hexdigest()[:10]
            self.name = f"{host}-{digest}"

    @property
    def ext(self) -> str:
        path = urlsplit(self.template.replace("{", "").replace("}", "")).path
        m = re.search(r"\.(jpe?g|png|webp)\d*$", path)
        return {"jpeg": "jpg"}.get(m.group(1), m.group(1)) if m else "img"

    def url_for(self, tile: TileId) -> str:
        sub = self.subdomains[(tile.x + tile.y) % len(self.subdomains)] if self.subdomains else ""
        return (
            self.template.replace("{z}", str(tile.z))
            .replace("{x}", str(tile.x))
            .replace("{-y}", str(tms_row(tile)))
            .replace("{y}", str(tile.y))
            .replace("{q}", quadkey(tile))
            .replace("{s}", sub)
        )

    @property
    def display_template(self) -> str:
        return redact_url(self.template)


def mapbox_source(
    tileset: str = "mapbox.satellite", hires: bool = False, fmt: str = "jpg90", token: str | None = None
) -> XYZTemplateSource:
    token = token if token is not None else os.environ.get("MAPBOX_ACCESS_TOKEN", "")
    if not token:
        raise AuthError(
            "Mapbox needs an access token: set MAPBOX_ACCESS_TOKEN (it is never logged or written anywhere)"
        )
    template = MAPBOX_TEMPLATE.format(tileset=tileset, scale="@2x" if hires else "", fmt=fmt, token=token)
    return XYZTemplateSource(
        template,
        tile_size_px=512 if hires else 256,
        subdomains=(),
        name=mapbox_cache_name(tileset, hires, fmt),
        secrets=(token,),
    )


def mapbox_cache_name(tileset: str = "mapbox.satellite", hires: bool = False, fmt: str = "jpg90") -> str:
    """The cache folder name of a Mapbox tileset (no token needed: planning uses it before any request)."""
    return f"mapbox-{tileset}{'@2x' if hires else ''}-{fmt}"


@dataclass
class FolderSource:
    root: Path
    tile_size_px: int = 256
    ext: str = ""
    name: str = ""

    def __post_init__(self) -> None:
        self.root = Path(self.root)
        if not self.root.is_dir():
            raise InputFileError(self.root, "tile folder not found")
        if not self.ext:
            sample = next((p for p in self.root.glob("*/*/*") if p.is_file() and not p.name.startswith(".")), None)
            if sample is None:
                raise InputFileError(self.root, "no tiles <z>/<x>/<y>.<ext> in this folder")
            self.ext = sample.suffix.lstrip(".")
        self.name = self.name or f"folder-{self.root.name}"

    def read(self, tile: TileId) -> bytes:
        p = self.root / str(tile.z) / str(tile.x) / f"{tile.y}.{self.ext}"
        try:
            return p.read_bytes()
        except FileNotFoundError:
            raise TileNotFound(f"tile {tile.z}/{tile.x}/{tile.y} not in {self.root}") from None


class MBTilesSource:
    """MBTiles 1.3: table ``tiles(zoom_level, tile_column, tile_row, tile_data)``, TMS rows."""

    def __init__(self, path: str | Path, tile_size_px: int = 256) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise InputFileError(self.path, "MBTiles file not found")
        self.tile_size_px = tile_size_px
        self.name = f"mbtiles-{self.path.stem}"
        self._local = threading.local()
        try:
            meta = dict(self._db().execute("SELECT name, value FROM metadata").fetchall())
        except sqlite3.DatabaseError as exc:
            raise InputFileError(self.path, f"not an MBTiles file ({exc})") from None
        fmt: str = meta.get("format", "jpg")
        self.ext = {"jpeg": "jpg"}.get(fmt, fmt)
        self.metadata = meta

    def _db(self) -> sqlite3.Connection:
        con = getattr(self._local, "con", None)
        if con is None:
            con = sqlite3.connect(f"file:{self.path}?mode=ro", uri=True, check_same_thread=False)
            self._local.con = con
        return con

    def read(self, tile: TileId) -> bytes:
        row = (
            self._db()
            .execute(
                "SELECT tile_data FROM tiles WHERE zoom_level=? AND tile_column=? AND tile_row=?",
                (tile.z, tile.x, tms_row(tile)),
            )
            .fetchone()
        )
        if row is None:
            raise TileNotFound(f"tile {tile.z}/{tile.x}/{tile.y} not in {self.path}")
        return bytes(row[0])


def write_mbtiles(
    path: str | Path, tiles: dict[TileId, bytes], fmt: str = "jpg", name: str = "tiles", extra_meta: dict | None = None
) -> None:
    """Write tiles to a new MBTiles file (atomically: a temporary file, then rename)."""
    path = Path(path)
    tmp = path.with_name(f".tmp-{path.name}")
    tmp.unlink(missing_ok=True)
    con = sqlite3.connect(tmp)
    con.execute("CREATE TABLE metadata (name TEXT, value TEXT)")
    con.execute("CREATE TABLE tiles (zoom_level INTEGER, tile_column INTEGER, tile_row INTEGER, tile_data BLOB)")
    con.execute("CREATE UNIQUE INDEX tile_index ON tiles (zoom_level, tile_column, tile_row)")
    meta = {"name": name, "format": fmt, "type": "baselayer", "version": "1.3", **(extra_meta or {})}
    con.executemany("INSERT INTO metadata VALUES (?, ?)", list(meta.items()))
    con.executemany(
        "INSERT INTO tiles VALUES (?, ?, ?, ?)", [(t.z, t.x, tms_row(t), sqlite3.Binary(b)) for t, b in tiles.items()]
    )
    con.commit()
    con.close()
    os.replace(tmp, path)
