"""A pipeline TOML: the inputs and settings of one dataset build. Relative paths are relative to the TOML file.

```toml
[dataset]   name = "sample"   cache_root = "../cache"
[inputs]    roots = ["../data/samples/av2_sdplusplus"]        # scenario / sensor-log roots, simulated worlds,
                                  # HD-map files (Lanelet2 .osm, OpenDRIVE .xodr, Apollo .bin) or folders of them;
                                  # AV2 roots may be s3:// or gs:// URIs (?anonymous=true: public buckets)
[sampling]  rate_hz = 2.0        drop_still_m = 0.0                # AV2 logs
            drive = {spacing_m = 10, both_directions = true, max_frames = 0}  # HD maps (hdmap/drive_frames.py)
[lane_graph] include_bike = false
[sd]        source = "per-input"  # an OSM file, a folder of OSM files, "overpass[:URL]", "per-input"
                                  # (the OSM file in each input folder), "per-city" (the [sd.sources] table)
                                  # or "derived" (HD maps only, offline tests: roads degraded from the map itself)
            margin_m = 0.0   highways = "drivable"   cache_only = false
[sd.sources] ATX = "osm/texas-latest.osm.pbf"          # one OSM file per city code; a file may serve several
[imagery]   source = "simulated"  # or mapbox, an XYZ template, an .mbtiles file, a tile folder, or a
                                  # georeferenced image (world file + .prj, GeoTIFF) or folder of them
            zoom = 20   res_m_per_px = 0.2   jpeg_quality = 90   seed = 0   cache_only = false
            workers = 8   rate_limit_rps = 20.0   max_tiles = 0 (0 = no limit)
            register = "off"  # or "auto": estimate each city's imagery offset on its first frames, then cut
                              # every crop registered (registration/); offsets_m = {ATX = [e, n]}: known by hand
[output]    inputs_per_task = 8   row_group_rows = 64   max_skipped_fraction = 0.5
[execution] workers = 0           # 0 = one per core
```

Unknown sections and keys are errors that list the known ones; booleans must be TOML booleans.
Which settings suit which inputs (``drive`` and ``derived`` need HD maps, ``per-input`` needs AV2 folders) is
checked once the inputs are known (``build.check_inputs_fit``).
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path

from ..errors import ConfigError, InputFileError, UnknownCityError
from ..geo.cities import city_from_any
from ..hdmap.drive_frames import HDMAP_CITY, DriveSamplingConfig
from ..storage.uri import is_uri, parse_uri

PER_CITY = "per-city"
PER_INPUT = "per-input"
DERIVED = "derived"


@dataclass(frozen=True)
class SDSettings:
    source: str = "per-input"
    margin_m: float = 0.0
    highways: str = "drivable"
    cache_only: bool = False
    sources: tuple[tuple[str, str], ...] = ()  # (city code, OSM file) pairs when source = "per-city"

    def source_by_city(self) -> dict[str, str]:
        return dict(self.sources)


@dataclass(frozen=True)
class ImagerySettings:
    source: str = "simulated"
    zoom: int = 20
    res_m_per_px: float = 0.2
    jpeg_quality: int = 90
    seed: int = 0
    cache_only: bool = False
    workers: int = 8
    rate_limit_rps: float = 20.0
    max_attempts: int = 8
    retry_base_delay_s: float = 0.5
    timeout_s: float = 15.0
    max_tiles: int = 0  # a build that would download more tiles stops before the first request (0 = no limit)
    register: str = "off"  # "auto": two passes, crops cut with each city's estimated offset (build_registration.py)
    offsets_m: tuple[tuple[str, float, float], ...] = ()  # (city, east m, north m): offsets known by hand

    def offset_by_city(self) -> dict[str, tuple[float, float]]:
        return {c: (e, n) for c, e, n in self.offsets_m}


_EXECUTION_ONLY_IMAGERY = (
    "workers",
    "rate_limit_rps",
    "cache_only",
    "max_attempts",
    "retry_base_delay_s",
    "timeout_s",
    "max_tiles",
)


@dataclass(frozen=True)
class PipelineConfig:
    name: str
    roots: tuple[str, ...]
    rate_hz: float = 2.0
    drop_still_m: float = 0.0
    drive: DriveSamplingConfig | None = None  # frames of HD-map inputs ([sampling] drive); None: its defaults
    include_bike: bool = False
    sd: SDSettings = field(default_factory=SDSettings)
    imagery: ImagerySettings = field(default_factory=ImagerySettings)
    inputs_per_task: int = 8
    row_group_rows: int = 64
    max_skipped_fraction: float = 0.5
    workers: int = 0
    cache_root: str = "cache"
    source_file: str = ""

    def to_json(self) -> dict:
        return asdict(self)

    def fingerprint(self) -> str:
        """What decides the rows of a frame: everything but the inputs, the execution settings, the name and where
        the cache lies.

        The roots are left out so that adding scenarios (or a root) to ``[inputs]`` extends the same dataset, and the
        cache root so that a clone moved to another folder (or checked out elsewhere) keeps its datasets.
        """
        return _hash(self._rows_settings())

    def accepted_fingerprints(self) -> tuple[str, ...]:
        """This fingerprint and the one versions before 2026-12-24 wrote, which held the cache's absolute path."""
        d = self._rows_settings()
        legacy = dict(d, cache_root=self.cache_root)
        return (_hash(d), _hash(legacy))

    def _rows_settings(self) -> dict:
        d = self.to_json()
        for k in ("workers", "source_file", "roots", "name", "max_skipped_fraction", "cache_root"):
            d.pop(k)
        if d["drive"] is None:  # pipelines without HD maps keep the fingerprint they had before
            d.pop("drive")
        d["sd"].pop("cache_only")
        d["imagery"] = {k: v for k, v in d["imagery"].items() if k not in _EXECUTION_ONLY_IMAGERY}
        if d["imagery"]["register"] == "off" and not d["imagery"]["offsets_m"]:  # fingerprints of earlier versions
            del d["imagery"]["register"], d["imagery"]["offsets_m"]
        return d


def _hash(settings: dict) -> str:
    return hashlib.sha256(json.dumps(settings, sort_keys=True).encode()).hexdigest()[:16]


_KEYS = {
    "dataset": {"name", "cache_root"},
    "inputs": {"roots"},
    "sampling": {"rate_hz", "drop_still_m", "drive"},
    "lane_graph": {"include_bike"},
    "sd": {f.name for f in fields(SDSettings)},
    "imagery": {f.name for f in fields(ImagerySettings)},
    "output": {"inputs_per_task", "row_group_rows", "max_skipped_fraction"},
    "execution": {"workers"},
}
_BOOLS = {("lane_graph", "include_bike"), ("sd", "cache_only"), ("imagery", "cache_only")}
_STRINGS = {
    ("dataset", "name"),
    ("dataset", "cache_root"),
    ("sd", "source"),
    ("sd", "highways"),
    ("imagery", "source"),
    ("imagery", "register"),
}
REGISTER_MODES = ("off", "auto")


def _check_keys(p: Path, data: dict) -> None:
    unknown = set(data) - set(_KEYS)
    if unknown:
        raise InputFileError(p, f"unknown sections {sorted(unknown)}; known sections: {sorted(_KEYS)}")
    for section, table in data.items():
        if not isinstance(table, dict):
            raise InputFileError(p, f"[{section}] must be a table")
        bad = set(table) - _KEYS[section]
        if bad:
            raise InputFileError(p, f"unknown keys {sorted(bad)} in [{section}]; known keys: {sorted(_KEYS[section])}")
        for key, value in table.items():
            if (section, key) in _BOOLS and not isinstance(value, bool):
                raise InputFileError(p, f"[{section}] {key} must be a TOML boolean (true or false), got {value!r}")
            if (section, key) in _STRINGS and not isinstance(value, str):
                raise InputFileError(p, f"[{section}] {key} must be a string, got {value!r}")
            if (section, key) not in _BOOLS and isinstance(value, bool):
                raise InputFileError(p, f"[{section}] {key} must be a number or string, not a boolean")
            kind = _numbers().get((section, key))
            if kind is not None:
                _check_number(p, section, key, value, kind)


def _numbers() -> dict[tuple[str, str], str]:
    """(section, key) → "int" or "float", from the settings dataclasses and the plain keys."""
    import dataclasses

    out = {("sampling", "rate_hz"): "float", ("sampling", "drop_still_m"): "float"}
    out.update({("output", k): "int" for k in ("inputs_per_task", "row_group_rows")})
    out.update({("output", "max_skipped_fraction"): "float", ("execution", "workers"): "int"})
    for section, cls in (("sd", SDSettings), ("imagery", ImagerySettings)):
        out.update({(section, f.name): f.type for f in dataclasses.fields(cls) if f.type in ("int", "float")})
    return out


def _check_number(p: Path, section: str, key: str, value: object, kind: str) -> None:
    """A whole number where one is meant, a finite number for the others (a string, nan or inf is an error)."""
    ok = isinstance(value, int) if kind == "int" else isinstance(value, (int, float)) and math.isfinite(value)
    if isinstance(value, bool) or not ok:
        what = "a whole number" if kind == "int" else "a finite number"
        raise InputFileError(p, f"[{section}] {key} must be {what}, got {value!r}")


def load_pipeline(path: str | Path) -> PipelineConfig:
    p = Path(path)
    if not p.is_file():
        raise InputFileError(p, "pipeline file not found")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(p, f"malformed TOML ({exc})") from None
    _check_keys(p, data)
    base = p.resolve().parent

    def rel(v: str) -> str:
        if is_uri(v):  # s3:// or gs:// (storage/uri.py): checked here, kept as written
            parse_uri(v, f"{p}")
            return v
        if v.startswith(("http://", "https://", "overpass", "mapbox")) or v in (
            "simulated",
            PER_INPUT,
            PER_CITY,
            DERIVED,
        ):
            return v
        q = Path(v)
        return str(q if q.is_absolute() else (base / q).resolve())

    roots = data.get("inputs", {}).get("roots")
    if not roots or not isinstance(roots, list):
        raise InputFileError(p, "[inputs] roots = [...] is required")
    sd_table = dict(data.get("sd", {}))
    sources = sd_table.pop("sources", None)
    if sources is not None:
        if not isinstance(sources, dict) or not sources:
            raise InputFileError(
                p, '[sd.sources] must be a table of city code = "OSM file", e.g. ATX = "texas-latest.osm.pbf"'
            )
        pairs = []
        for code, file in sorted(sources.items()):
            try:
                city = HDMAP_CITY if code.upper() == HDMAP_CITY else city_from_any(code).code
            except UnknownCityError as exc:
                raise InputFileError(p, f"[sd.sources] {exc} (or {HDMAP_CITY} for HD-map inputs)") from None
            if not isinstance(file, str):
                raise InputFileError(p, f"[sd.sources] {code} must be the path of an OSM file")
            pairs.append((city, rel(file)))
        if sd_table.get("source", PER_CITY) != PER_CITY:
            raise InputFileError(p, f'[sd.sources] is given, so [sd] source must be "{PER_CITY}" or absent')
        sd_table["source"] = PER_CITY
        sd_table["sources"] = tuple(pairs)
    elif sd_table.get("source") == PER_CITY:
        raise InputFileError(p, f'[sd] source = "{PER_CITY}" needs an [sd.sources] table (one OSM file per city code)')
    try:
        sd = SDSettings(**{**sd_table, "source": rel(sd_table.get("source", "per-input"))})
        im_table = dict(data.get("imagery", {}))
        im_table["offsets_m"] = _offsets(p, im_table.get("offsets_m", {}))
        im = ImagerySettings(**{**im_table, "source": rel(im_table.get("source", "simulated"))})
        out = data.get("output", {})
        smp = data.get("sampling", {})
        drive = _drive(p, smp["drive"]) if "drive" in smp else None
        cfg = PipelineConfig(
            name=data.get("dataset", {}).get("name", p.stem),
            roots=tuple(rel(r) for r in roots),
            rate_hz=float(smp.get("rate_hz", 2.0)),
            drop_still_m=float(smp.get("drop_still_m", 0.0)),
            drive=drive,
            include_bike=data.get("lane_graph", {}).get("include_bike", False),
            sd=sd,
            imagery=im,
            inputs_per_task=int(out.get("inputs_per_task", 8)),
            row_group_rows=int(out.get("row_group_rows", 64)),
            max_skipped_fraction=float(out.get("max_skipped_fraction", 0.5)),
            workers=int(data.get("execution", {}).get("workers", 0)),
            cache_root=rel(data.get("dataset", {}).get("cache_root", "../cache")),
            source_file=str(p),
        )
    except (TypeError, ValueError) as exc:
        raise InputFileError(p, f"bad setting ({exc})") from None
    if cfg.inputs_per_task < 1 or cfg.row_group_rows < 1 or cfg.rate_hz <= 0:
        raise ConfigError(f"{p}: inputs_per_task, row_group_rows and rate_hz must be positive")
    if not 0.0 <= cfg.max_skipped_fraction <= 1.0:
        raise ConfigError(f"{p}: [output] max_skipped_fraction must lie in [0, 1], got {cfg.max_skipped_fraction}")
    if not (cfg.imagery.res_m_per_px > 0 and 1 <= cfg.imagery.jpeg_quality <= 100):
        raise ConfigError(
            f"{p}: [imagery] res_m_per_px must be > 0 and jpeg_quality in 1–100, got "
            f"{cfg.imagery.res_m_per_px} and {cfg.imagery.jpeg_quality}"
        )
    if is_uri(cfg.cache_root):
        raise ConfigError(
            f"{p}: [dataset] cache_root = {cfg.cache_root!r}: the cache (tiles, SD clips, simulated imagery) must be a "
            "local or shared folder; inputs (roots) and datasets (--out) may lie on s3:// or gs://"
        )
    if cfg.imagery.register not in REGISTER_MODES:
        raise ConfigError(f"{p}: [imagery] register = {cfg.imagery.register!r}: use one of {REGISTER_MODES}")
    if cfg.imagery.max_tiles < 0:
        raise ConfigError(f"{p}: [imagery] max_tiles must be >= 0 (0 = no limit), got {cfg.imagery.max_tiles}")
    _check_zoom(p, cfg.imagery)
    return cfg


def _offsets(p: Path, table: object) -> tuple[tuple[str, float, float], ...]:
    """``[imagery] offsets_m = {ATX = [east m, north m], …}`` → ((city, east, north), …), sorted by city."""
    example = "offsets_m = {ATX = [-1.55, -1.07]} (east, north metres: where the imagery shows a map point)"
    if not isinstance(table, dict):
        raise InputFileError(p, f"[imagery] offsets_m must be a table, e.g. {example}")
    out = []
    for code, pair in sorted(table.items()):
        try:
            city = code.upper() if code.upper() in (HDMAP_CITY, "SIM") else city_from_any(code).code
        except UnknownCityError as exc:
            raise InputFileError(p, f"[imagery] offsets_m: {exc} (or {HDMAP_CITY}, SIM)") from None
        two = isinstance(pair, list) and len(pair) == 2
        if not two or not all(_finite_number(v) for v in pair):
            raise InputFileError(p, f"[imagery] offsets_m {code} must be [east m, north m], got {pair!r}; {example}")
        out.append((city, float(pair[0]), float(pair[1])))
    return tuple(out)


def _finite_number(v: object) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _drive(p: Path, table: object) -> DriveSamplingConfig:
    if not isinstance(table, dict):
        raise InputFileError(
            p,
            f"[sampling] drive must be a table, e.g. drive = {{spacing_m = 10, both_directions = true}}, got {table!r}",
        )
    try:
        return DriveSamplingConfig.from_dict(table)
    except ConfigError as exc:
        raise InputFileError(p, str(exc)) from None


def _check_zoom(p: Path, im: ImagerySettings) -> None:
    """The zoom must lie in the source's range: Mapbox satellite 0–22, other XYZ servers 0–24."""
    top = 22 if im.source.startswith("mapbox") else 24
    if not isinstance(im.zoom, int) or not 0 <= im.zoom <= top:
        raise ConfigError(
            f"{p}: [imagery] zoom = {im.zoom!r} is outside the range 0–{top} of source {im.source.split('?')[0]!r}"
        )
