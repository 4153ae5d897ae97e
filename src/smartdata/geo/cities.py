"""The six Argoverse 2 cities: codes, names, UTM zones and city-frame origins.

Each AV2 city frame is a fixed offset of UTM (northern hemisphere, WGS84): city (x, y) = UTM (E, N) − origin.
The origins are the UTM coordinates of av2's ``CITY_ORIGIN_LATLONG_DICT`` in each city's zone, as listed
in the SD++ ``city_utm.json`` (they agree with av2's ``convert_city_coords_to_wgs84`` to < 0.1 mm).
"""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import UnknownCityError


@dataclass(frozen=True)
class City:
    code: str  # ATX, DTW, MIA, PAO, PIT, WDC (SIM for simulated worlds)
    name: str  # the name in AV2 scenario parquet files: "austin", ...
    utm_zone: int
    origin_easting_m: float
    origin_northing_m: float


CITIES: dict[str, City] = {
    c.code: c
    for c in (
        City("ATX", "austin", 14, 621150.0274805943, 3349889.999564846),
        City("DTW", "dearborn", 17, 320669.93464632105, 4685369.998813102),
        City("MIA", "miami", 17, 580560.0087868234, 2850959.9998887307),
        City("PAO", "palo-alto", 10, 576480.0005919499, 4141379.935333304),
        City("PIT", "pittsburgh", 17, 583710.0070315006, 4477259.999832617),
        City("WDC", "washington-dc", 18, 323459.99969330523, 4306469.987038729),
    )
}

_BY_NAME = {c.name: c for c in CITIES.values()}
_ALIASES = {"washington": "WDC", "washingtondc": "WDC", "paloalto": "PAO", "palo_alto": "PAO", "washington_dc": "WDC"}


def city_from_any(value: str) -> City:
    """The city for a code (``ATX``), an AV2 name (``austin``) or a common alias, case-insensitive."""
    key = value.strip()
    if key.upper() in CITIES:
        return CITIES[key.upper()]
    if key.lower() in _BY_NAME:
        return _BY_NAME[key.lower()]
    if key.lower() in _ALIASES:
        return CITIES[_ALIASES[key.lower()]]
    raise UnknownCityError(f"unknown city {value!r}: use one of {', '.join(CITIES)} or {', '.join(sorted(_BY_NAME))}")


def register_city(city: City) -> None:
    """Add a city frame (simulated worlds register ``SIM`` with their own zone and origin)."""
    CITIES[city.code] = city
    _BY_NAME[city.name] = city
