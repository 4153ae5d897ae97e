"""How a simulated world's OSM differs from its HD map: the named degradation profiles.

``light`` (the default, every world made before 2026-12-16): each way shifted sideways by 1–4 m, simplified
(Douglas–Peucker, 1.5 m), its nodes jittered by 0.3 m; 20 % of ways lose their ``lanes`` tag and 10 % carry a
wrong count (±1).

``real_sample``: ``light``'s geometry, with the two things the real sample's OSM has and ``light`` lacks, measured
by ``experiments/diagnostics/osm_fidelity.py`` on ``out/sample`` (176 frames of real AV2 HD maps beside real OSM):

- **service ways that no HD lane follows.** In the real sample 38 % of the SD polylines in a frame are
  ``highway=service`` (driveways, parking aisles; 1.8 a frame) and 82 % of those have no HD lane within 8 m: AV2
  maps no parking lot or driveway. The profile adds driveways (a straight spur of 20–60 m off a street, at a node
  the street way shares) and parking aisles (the same with a 90° bend), tagged ``highway=service`` with
  ``service=driveway`` / ``parking_aisle``, and puts nothing in the HD map for them.
- **far fewer lane counts.** The real sample's OSM gives ``lanes`` on 79 % of secondary, 50 % of tertiary and
  43 % of residential ways, and never on service or unclassified ones; ``light`` gives it on 80 % of every way.

The imagery is not changed: the simulated aerial renderer draws no driveway or parking lot (the real ones carry
no lane either, so the satellite targets are the same).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import ConfigError


@dataclass(frozen=True)
class OsmDegradation:
    name: str
    lanes_known: dict[str, float] = field(default_factory=dict)  # highway → share of ways with a lanes tag
    lanes_wrong_share: float = 0.125  # of the ways with a tag, the share whose count is off by one
    service_per_km: float = 0.0  # service ways per km of street (both sides)
    service_length_m: tuple[float, float] = (20.0, 60.0)
    parking_aisle_share: float = 0.4  # of the service ways, the share with a 90° bend
    service_clearance_m: float = 20.0  # no service way closer than this to either end of a street


# ``light`` keeps the single uniform draw per way of the worlds made before the profiles (tag if u ≥ 0.2, wrong
# count if u < 0.3), which is what its lanes_known 0.8 and lanes_wrong_share 0.125 describe; the other profiles draw
# "tagged" and "wrong" separately.
PROFILES = {
    "light": OsmDegradation("light", {"primary": 0.8, "secondary": 0.8, "residential": 0.8}),
    "real_sample": OsmDegradation(
        "real_sample", {"primary": 0.8, "secondary": 0.79, "residential": 0.43}, service_per_km=14.0
    ),
}


def profile(name: str) -> OsmDegradation:
    try:
        return PROFILES[name]
    except KeyError:
        raise ConfigError(f"unknown OSM degradation profile {name!r}; use one of {sorted(PROFILES)}") from None


def service_spurs(line_m: np.ndarray, deg: OsmDegradation, rng: np.random.Generator) -> list[tuple[int, np.ndarray]]:
    """Service ways off one street's OSM polyline [N, 2]: (index of the street vertex they start from, after the
    street's polyline gained that vertex, the spur's [M, 2]), as ``insert_vertices`` expects. The spurs leave the
    street at right angles on a random side; a parking aisle bends by 90° half-way."""
    seg = np.linalg.norm(np.diff(line_m, axis=0), axis=1)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    length = arc[-1]
    lo, hi = deg.service_clearance_m, length - deg.service_clearance_m
    if deg.service_per_km <= 0 or hi <= lo:
        return []
    n = int(rng.poisson(deg.service_per_km * length / 1000.0))
    out = []
    for t in np.sort(rng.uniform(lo, hi, n)):
        k = int(np.clip(np.searchsorted(arc, t) - 1, 0, len(seg) - 1))
        u = (t - arc[k]) / max(seg[k], 1e-9)
        start = line_m[k] + u * (line_m[k + 1] - line_m[k])
        tangent = (line_m[k + 1] - line_m[k]) / max(seg[k], 1e-9)
        side = float(rng.choice([-1.0, 1.0]))
        normal = side * np.array([-tangent[1], tangent[0]])
        spur_len = rng.uniform(*deg.service_length_m)
        if rng.random() < deg.parking_aisle_share:
            mid = start + normal * spur_len * 0.5
            turn = tangent * float(rng.choice([-1.0, 1.0]))
            spur = np.stack([start, mid, mid + turn * spur_len * 0.5])
        else:
            spur = np.stack([start, start + normal * spur_len])
        out.append((k + 1, spur))  # the new street vertex goes after vertex k
    return out


def insert_vertices(line_m: np.ndarray, spurs: list[tuple[int, np.ndarray]]) -> tuple[np.ndarray, list[int]]:
    """The street polyline with every spur's start inserted, and each spur's vertex index in the new polyline.
    ``spurs`` are sorted along the street (as ``service_spurs`` returns them)."""
    points = list(line_m)
    at = []
    shift = 0
    for k, spur in spurs:
        points.insert(k + shift, spur[0])
        at.append(k + shift)
        shift += 1
    return np.array(points), at
