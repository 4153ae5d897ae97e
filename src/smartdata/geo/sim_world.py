"""The SIM city frame of a simulated world: registered from the world's ``world.json``.

A world written by ``smart sim city`` stores its georeference (UTM zone and the UTM coordinates of its
city-frame origin). Readers that meet city ``SIM`` look for ``world.json`` in the folders above the file
and register the SIM frame from it, so the real readers consume simulated worlds unchanged.
"""

from __future__ import annotations

import json
from pathlib import Path

from ..errors import InputFileError, UnknownCityError
from .cities import CITIES, City, register_city

WORLD_FILE = "world.json"


def find_world_file(path: str | Path) -> Path | None:
    p = Path(path).resolve()
    for folder in [p] + list(p.parents):
        candidate = folder / WORLD_FILE
        if candidate.is_file():
            return candidate
    return None


def sim_city_from_world(world: dict) -> City:
    g = world["georeference"]
    return City("SIM", "sim", int(g["utm_zone"]), float(g["origin_easting_m"]), float(g["origin_northing_m"]))


def ensure_sim_city(path: str | Path) -> City:
    """Register the SIM frame of the world that holds ``path`` (one SIM world per process)."""
    wf = find_world_file(path)
    if wf is None:
        raise UnknownCityError(
            f"{path}: city SIM but no {WORLD_FILE} in any folder above it; keep the world folder intact"
        )
    try:
        city = sim_city_from_world(json.loads(wf.read_text()))
    except (ValueError, KeyError) as exc:
        raise InputFileError(wf, f"malformed world file ({exc})") from None
    old = CITIES.get("SIM")
    if old is not None and old != city:
        raise UnknownCityError(
            f"{wf}: a different simulated world is already in use in this run; build one world per run"
        )
    if old is None:
        register_city(city)
    return city
