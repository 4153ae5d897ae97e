"""A pipeline TOML: the inputs and settings of one dataset build. Relative paths are relative to the TOML file.

```toml
[dataset]   name = "sample"
[inputs]    roots = ["../data/samples/av2_sdplusplus"]        # scenario / sensor-log roots or simulated worlds
[sampling]  rate_hz = 2.0        drop_still_m = 0.0
[lane_graph] include_bike = false
[sd]        source = "per-input"  # an OSM file, "overpass[:URL]", or "per-input" (the OSM file in each input folder)
            margin_m = 0.0   highways = "drivable"   cache_only = false
[imagery]   source = "simulated"  # or mapbox, an XYZ template, an .mbtiles file, a tile folder
            zoom = 20   res_m_per_px = 0.2   jpeg_quality = 90   seed = 0   cache_only = false
            workers = 8   rate_limit_rps = 20.0
[output]    inputs_per_task = 8   row_group_rows = 64
[execution] workers = 0           # 0 = one per core
```
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import ConfigError, InputFileError


@dataclass(frozen=True)
class SDSettings:
    source: str = "per-input"
    margin_m: float = 0.0
    highways: str = "drivable"
    cache_only: bool = False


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


@dataclass(frozen=True)
class PipelineConfig:
    name: str
    roots: tuple[str, ...]
    rate_hz: float = 2.0
    drop_still_m: float = 0.0
    include_bike: bool = False
    sd: SDSettings = field(default_factory=SDSettings)
    imagery: ImagerySettings = field(default_factory=ImagerySettings)
    inputs_per_task: int = 8
    row_group_rows: int = 64
    workers: int = 0
    cache_root: str = "cache"
    source_file: str = ""

    def to_json(self) -> dict:
        return asdict(self)

    def fingerprint(self) -> str:
        """What decides the rows: everything but the execution settings."""
        d = self.to_json()
        for k in ("workers", "source_file"):
            d.pop(k)
        d["imagery"] = {k: v for k, v in d["imagery"].items() if k not in ("workers", "rate_limit_rps", "cache_only", "max_attempts", "retry_base_delay_s", "timeout_s")}
        return hashlib.sha256(json.dumps(d, sort_keys=True).encode()).hexdigest()[:16]


_SECTIONS = {"dataset", "inputs", "sampling", "lane_graph", "sd", "imagery", "output", "execution"}


def load_pipeline(path: str | Path) -> PipelineConfig:
    p = Path(path)
    if not p.is_file():
        raise InputFileError(p, "pipeline file not found")
    try:
        data = tomllib.loads(p.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise InputFileError(p, f"malformed TOML ({exc})") from None
    unknown = set(data) - _SECTIONS
    if unknown:
        raise InputFileError(p, f"unknown sections {sorted(unknown)}; allowed: {sorted(_SECTIONS)}")
    base = p.resolve().parent

    def rel(v: str) -> str:
        if v.startswith(("http://", "https://", "overpass", "mapbox")) or v in ("simulated", "per-input"):
            return v
        q = Path(v)
        return str(q if q.is_absolute() else (base / q).resolve())

    roots = data.get("inputs", {}).get("roots")
    if not roots:
        raise InputFileError(p, "[inputs] roots = [...] is required")
    try:
        sd = SDSettings(**{**data.get("sd", {}), "source": rel(data.get("sd", {}).get("source", "per-input"))})
        im = ImagerySettings(**{**data.get("imagery", {}), "source": rel(data.get("imagery", {}).get("source", "simulated"))})
        out = data.get("output", {})
        smp = data.get("sampling", {})
        cfg = PipelineConfig(
            name=data.get("dataset", {}).get("name", p.stem),
            roots=tuple(rel(r) for r in roots),
            rate_hz=float(smp.get("rate_hz", 2.0)),
            drop_still_m=float(smp.get("drop_still_m", 0.0)),
            include_bike=bool(data.get("lane_graph", {}).get("include_bike", False)),
            sd=sd,
            imagery=im,
            inputs_per_task=int(out.get("inputs_per_task", 8)),
            row_group_rows=int(out.get("row_group_rows", 64)),
            workers=int(data.get("execution", {}).get("workers", 0)),
            cache_root=rel(data.get("dataset", {}).get("cache_root", "../cache")),
            source_file=str(p),
        )
    except TypeError as exc:
        raise InputFileError(p, f"unknown setting ({exc})") from None
    if cfg.inputs_per_task < 1 or cfg.row_group_rows < 1 or cfg.rate_hz <= 0:
        raise ConfigError(f"{p}: inputs_per_task, row_group_rows and rate_hz must be positive")
    return cfg
