"""A small Apollo ``base_map.bin`` written with a hand-made protobuf wire encoder (independent of the reader's
descriptors, so a wrong field number in either shows up).

UTM zone 10 (``PROJ``), origin ``(E0, N0)``. Lanes:

- "a": straight east for 50 m from (E0, N0), CITY_DRIVING, successor "b", boundaries ±1.75 m.
- "b": straight east 50 → 100 m, successor "c", in junction "j1".
- "c": a left quarter circle of radius ``R_M`` (centre (E0 + 100, N0 + R)), no boundaries, successor none;
  "d" names "c" as its predecessor only.
- "d": north from the end of "c" for 30 m.
- "walk": SIDEWALK (not a lane); "bike": BIKING beside "a".
"""

from __future__ import annotations

import math
import struct
from pathlib import Path

PROJ = "+proj=utm +zone=10 +ellps=WGS84 +datum=WGS84 +units=m +no_defs"
E0, N0 = 587000.0, 4141000.0
R_M = 20.0
CITY_DRIVING, BIKING, SIDEWALK = 2, 3, 4


def _varint(v: int) -> bytes:
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        out.append(b | (0x80 if v else 0))
        if not v:
            return bytes(out)


def _key(field: int, wire: int) -> bytes:
    return _varint(field << 3 | wire)


def f_bytes(field: int, payload: bytes) -> bytes:
    return _key(field, 2) + _varint(len(payload)) + payload


def f_double(field: int, v: float) -> bytes:
    return _key(field, 1) + struct.pack("<d", v)


def f_enum(field: int, v: int) -> bytes:
    return _key(field, 0) + _varint(v)


def _id(field: int, s: str) -> bytes:
    return f_bytes(field, f_bytes(1, s.encode()))


def _curve(points: list[tuple[float, float, float]]) -> bytes:
    line = b"".join(f_bytes(1, f_double(1, x) + f_double(2, y) + f_double(3, z)) for x, y, z in points)
    return f_bytes(1, f_bytes(1, line) + f_double(6, 0.0))  # Curve.segment{line_segment, s}


def lane_points() -> dict[str, list[tuple[float, float, float]]]:
    a = [(E0 + x, N0, 1.0) for x in range(0, 51, 5)]
    b = [(E0 + x, N0, 1.0) for x in range(50, 101, 5)]
    c = [
        (E0 + 100 + R_M * math.sin(t), N0 + R_M - R_M * math.cos(t), 1.0)
        for t in [k * math.pi / 2 / 12 for k in range(13)]
    ]
    d = [(E0 + 100 + R_M, N0 + R_M + y, 1.0) for y in range(0, 31, 5)]
    bike = [(E0 + x, N0 - 3.5, 1.0) for x in range(0, 51, 5)]
    walk = [(E0 + x, N0 - 6.0, 1.0) for x in range(0, 51, 5)]
    return {"a": a, "b": b, "c": c, "d": d, "bike": bike, "walk": walk}


def _lane(lid: str, pts, kind: int, succ=(), pred=(), junction: str | None = None, bounds: bool = True) -> bytes:
    out = _id(1, lid) + f_bytes(2, _curve(pts))
    if bounds:
        out += f_bytes(3, f_bytes(1, _curve([(x, y + 1.75, z) for x, y, z in pts])))
        out += f_bytes(4, f_bytes(1, _curve([(x, y - 1.75, z) for x, y, z in pts])))
    out += b"".join(_id(8, p) for p in pred) + b"".join(_id(9, s) for s in succ) + f_enum(12, kind)
    if junction:
        out += _id(16, junction)
    return out


def apollo_map_bytes(proj: str | None = PROJ, lanes: bool = True) -> bytes:
    pts = lane_points()
    header = f_bytes(1, b"1.500") + f_bytes(2, b"2026-01-01")
    if proj is not None:
        header += f_bytes(3, f_bytes(1, proj.encode()))
    header += f_bytes(12, b"smart fixture")
    body = f_bytes(1, header)
    if lanes:
        body += f_bytes(4, _lane("a", pts["a"], CITY_DRIVING, succ=("b",)))
        body += f_bytes(4, _lane("b", pts["b"], CITY_DRIVING, succ=("c",), junction="j1"))
        body += f_bytes(4, _lane("c", pts["c"], CITY_DRIVING, bounds=False))
        body += f_bytes(4, _lane("d", pts["d"], CITY_DRIVING, pred=("c",)))
        body += f_bytes(4, _lane("bike", pts["bike"], BIKING))
        body += f_bytes(4, _lane("walk", pts["walk"], SIDEWALK))
    return body


def write_apollo(path: str | Path, **kwargs) -> Path:
    p = Path(path)
    p.write_bytes(apollo_map_bytes(**kwargs))
    return p
