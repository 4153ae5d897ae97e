"""``registration.json`` beside a dataset's manifest: each area's imagery offset against its HD map, what the build
already applied to the stored crops, and the correction every reader applies (the difference).

```json
{"format": "smart-imagery-registration", "version": 1, "split": "train", "frames_per_area": 400,
 "areas": [{"city": "ATX", "sat_source": "simulated:smart-sim-imagery:ATX-…", "offset_m": [-1.55, -1.07],
            "applied_m": [0.0, 0.0], "method": "estimated", "n_frames": 110, "peak_sharpness": 0.81,
            "halves_m": 0.07, "bootstrap_m": 0.05, "note": ""}]}
```

* ``offset_m``: the imagery shows a map point at (its position + offset), city frame (east, north metres); null
  when the frames did not determine it (``note`` says why): such an area is read as stored.
* ``applied_m``: the offset the build cut the crops with (``[imagery] register`` / ``offsets_m``); the rows'
  ``sat_offset_east_m`` / ``sat_offset_north_m`` say the same per frame.
* ``method``: ``estimated`` (``smart dataset register``), ``auto`` (``[imagery] register = "auto"``) or ``given``
  (``[imagery] offsets_m``).

Readers correct a crop of area (city, sat_source) by ``offset_m − applied_m`` (``correction_m``); a dataset without
the file is read as before. Written atomically.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..errors import RegistrationError
from ..storage.location import Location, as_location
from ..storage.object_path import ObjectPath
from ..storage.object_writes import write_json
from .estimator import AreaEstimate

REGISTRATION_FILE = "registration.json"
FORMAT = "smart-imagery-registration"
VERSION = 1
METHODS = ("estimated", "auto", "given")


@dataclass(frozen=True)
class AreaRegistration:
    city: str
    sat_source: str
    offset_m: tuple[float, float] | None
    applied_m: tuple[float, float] = (0.0, 0.0)
    method: str = "estimated"
    n_frames: int = 0
    peak_sharpness: float | None = None
    halves_m: float | None = None
    bootstrap_m: float | None = None
    note: str = ""

    @property
    def correction_m(self) -> tuple[float, float] | None:
        """What a reader still applies to the stored crops (None: nothing, the area is read as stored)."""
        if self.offset_m is None:
            return None
        de, dn = self.offset_m[0] - self.applied_m[0], self.offset_m[1] - self.applied_m[1]
        return None if abs(de) < 1e-6 and abs(dn) < 1e-6 else (de, dn)

    @classmethod
    def from_estimate(cls, est: AreaEstimate, applied_m: tuple[float, float], method: str) -> AreaRegistration:
        """An estimate made on crops that already had ``applied_m`` applied is an offset against the map itself."""
        off = None if est.east_m is None or est.north_m is None else (est.east_m, est.north_m)
        return cls(
            est.city, est.sat_source, off, applied_m, method, est.n_frames, est.peak_sharpness, est.halves_m,
            est.bootstrap_m, est.reason,
        )  # fmt: skip


@dataclass(frozen=True)
class DatasetRegistration:
    areas: tuple[AreaRegistration, ...]
    split: str | None = None
    frames_per_area: int = 0
    extra: dict = field(default_factory=dict)

    def corrections(self) -> dict[tuple[str, str], tuple[float, float]]:
        """{(city, sat_source): (east m, north m)} for the areas whose crops readers correct."""
        return {(a.city, a.sat_source): c for a in self.areas if (c := a.correction_m) is not None}

    def area(self, city: str, sat_source: str) -> AreaRegistration | None:
        return next((a for a in self.areas if (a.city, a.sat_source) == (city, sat_source)), None)

    def to_json(self) -> dict:
        return {
            "format": FORMAT,
            "version": VERSION,
            "split": self.split,
            "frames_per_area": self.frames_per_area,
            **self.extra,
            "areas": [asdict(a) for a in self.areas],
        }


def write_registration(folder: str | Path | ObjectPath, reg: DatasetRegistration) -> Location:
    """``<folder>/registration.json``, written atomically (a temporary, then renamed; objects: published whole)."""
    path = as_location(folder, "the dataset folder") / REGISTRATION_FILE
    write_json(path, reg.to_json())
    return path


def read_registration(folder: str | Path | ObjectPath) -> DatasetRegistration | None:
    """The dataset's registration (a local folder or an object-store URI), or None when it has none (a dataset
    read as before)."""
    path = as_location(folder, "the dataset folder") / REGISTRATION_FILE
    if not path.is_file():
        return None
    fix = f"delete it or write it again with `smart dataset register {folder}`"
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise RegistrationError(f"{path}: not readable JSON ({exc}); {fix}") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT or data.get("version") != VERSION:
        raise RegistrationError(f"{path}: not a {FORMAT} file of version {VERSION}; {fix}")
    try:
        areas = tuple(_area(a) for a in data["areas"])
    except (KeyError, TypeError, ValueError) as exc:
        raise RegistrationError(f"{path}: an area entry is malformed ({type(exc).__name__}: {exc}); {fix}") from None
    extra = {k: v for k, v in data.items() if k not in ("format", "version", "split", "frames_per_area", "areas")}
    return DatasetRegistration(areas, data.get("split"), int(data.get("frames_per_area", 0)), extra)


def _pair(v: object) -> tuple[float, float]:
    if not isinstance(v, (list, tuple)) or len(v) != 2:
        raise ValueError(f"expected [east m, north m], got {v!r}")
    return float(v[0]), float(v[1])


def _area(a: dict) -> AreaRegistration:
    method = str(a.get("method", "estimated"))
    if method not in METHODS:
        raise ValueError(f"method {method!r} is not one of {METHODS}")
    return AreaRegistration(
        city=str(a["city"]),
        sat_source=str(a["sat_source"]),
        offset_m=None if a.get("offset_m") is None else _pair(a["offset_m"]),
        applied_m=_pair(a.get("applied_m", (0.0, 0.0))),
        method=method,
        n_frames=int(a.get("n_frames", 0)),
        peak_sharpness=a.get("peak_sharpness"),
        halves_m=a.get("halves_m"),
        bootstrap_m=a.get("bootstrap_m"),
        note=str(a.get("note", "")),
    )
