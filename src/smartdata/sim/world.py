"""``smart sim city``: a whole simulated world on disk, in the real formats.

    DIR/world.json                              seed, parameters, georeference, imagery offset, counts
    DIR/map/log_map_archive_SIM_world.json      the whole HD map
    DIR/scenarios/<id>/scenario_<id>.parquet    AV2 scenarios: ego (track AV) + other vehicles, 110 steps at 10 Hz
    DIR/scenarios/<id>/log_map_archive_<id>.json  the local map around the scenario (≈ 120 m), as AV2 ships it
    DIR/osm/world.osm.pbf                       the roads as OSM ways, degraded like real OSM
    DIR/tiles/20/<x>/<y>.jpg  (or DIR/tiles.mbtiles)  simulated aerial imagery at zoom 20
    DIR/pipeline.toml                           a ready pipeline for ``smart dataset build``

The city frame is ``SIM``: UTM of the world's zone, origin at (lat0, lon0). Everything is labelled
simulated. Deterministic for a seed.

OSM degradation (what real OSM looks like next to an HD map), ``osm_degradation``: by default (``light``)
every way is shifted sideways by 1–4 m, simplified (Douglas–Peucker, 1.5 m), its nodes jittered by 0.3 m; 20 %
of ways lose their ``lanes`` tag and 10 % carry a wrong count (±1); one-way streets carry ``oneway=yes``. The
``real_sample`` profile adds unmapped service ways and the real sample's lane-tag coverage.
"""

from __future__ import annotations

import json
import os
import shutil
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import osmium
import pyarrow as pa
import pyarrow.parquet as pq
from pyproj import Transformer
from shapely.geometry import LineString

from ..atomic import atomic_write_json, atomic_write_text, default_file_mode, make_temp
from ..av2.hd_map import HDMap
from ..errors import ConfigError, InputFileError
from ..geo.cities import CITIES
from ..geo.georef import CityGeoref, _georef_cached
from ..geo.sim_world import WORLD_FILE, ensure_sim_city
from . import SIMULATED_LABEL
from .aerial_renderer import RenderConfig, render_tiles
from .imagery import offset_for_seed
from .osm_degradation import PROFILES, OsmDegradation, insert_vertices, profile, service_spurs
from .road_network import RoadNetwork, generate_network
from .scene import build_scene
from .trajectories import STEPS, trajectory
from .world_map import build_world_map

DEFAULT_LAT0, DEFAULT_LON0 = 30.2900, -97.7000  # about 4 km NE of the AV2 Austin (ATX) origin


@dataclass(frozen=True)
class WorldParams:
    seed: int = 0
    size_m: float = 2000.0
    lat0_deg: float = DEFAULT_LAT0
    lon0_deg: float = DEFAULT_LON0
    scenarios: int = 100
    zoom: int = 20
    tiles_format: str = "folder"  # or "mbtiles"
    max_offset_m: float = 2.0
    local_map_radius_m: float = 120.0
    osm_profile: str = "light"  # see osm_degradation: "light" or "real_sample"
    render_style: str = "clean"  # the aerial renderer's style: clean or real_stats (aerial_renderer)


def _utm_zone(lon: float) -> int:
    return int((lon + 180) // 6) + 1


def write_osm(
    net: RoadNetwork,
    georef: CityGeoref,
    rng: np.random.Generator,
    path: Path,
    degradation: OsmDegradation = PROFILES["light"],
) -> int:
    """The roads as OSM ways (``osm_degradation`` says how they differ from the HD map); the number of ways."""
    half = max(np.abs(np.array(list(net.nodes.values()))).max(), 1.0) + 300.0
    la, lo = georef.city_to_wgs84(np.array([-half, half]), np.array([-half, half]))
    header = osmium.io.Header()
    header.add_box(
        osmium.osm.Box(osmium.osm.Location(float(lo[0]), float(la[0])), osmium.osm.Location(float(lo[1]), float(la[1])))
    )
    header.set("generator", "smart sim city (simulated)")
    node_ids: dict[int, int] = {}
    next_node = 1
    jitter = {k: rng.normal(0, 0.3, 2) for k in net.nodes}
    locs = []
    for k, p in sorted(net.nodes.items()):
        node_ids[k] = next_node
        locs.append((next_node, p + jitter[k]))
        next_node += 1
    ways = []
    service_ways: list[tuple[list[int], dict]] = []
    for s in net.streets:
        shift = rng.uniform(1.0, 4.0) * rng.choice([-1, 1])
        line = s.polyline.copy()
        if len(line) > 2:  # a sideways shift of the interior; the ends stay on their junction nodes
            d = line[-1] - line[0]
            nrm = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-9)
            w = np.sin(np.linspace(0, np.pi, len(line)))
            line = line + nrm * shift * w[:, None]
        else:  # straight street: one interior node, shifted
            mid = 0.5 * (line[0] + line[1])
            d = line[1] - line[0]
            nrm = np.array([-d[1], d[0]]) / max(np.linalg.norm(d), 1e-9)
            line = np.stack([line[0], mid + nrm * shift, line[1]])
        simplified = np.asarray(LineString(line).simplify(1.5).coords)
        if len(simplified) < 3:
            simplified = line
        interior = [p + rng.normal(0, 0.3, 2) for p in simplified[1:-1]]
        spurs: list[tuple[int, np.ndarray]] = []
        at: list[int] = []  # each spur's start vertex in the street's polyline
        if degradation.service_per_km > 0:
            line_m = np.array([net.nodes[s.a] + jitter[s.a], *interior, net.nodes[s.b] + jitter[s.b]])
            spurs = service_spurs(line_m, degradation, rng)
            line_m, at = insert_vertices(line_m, spurs)
            interior = list(line_m[1:-1])
        ids = [node_ids[s.a]]
        for p in interior:
            locs.append((next_node, p))
            ids.append(next_node)
            next_node += 1
        ids.append(node_ids[s.b])
        for (_, spur), k in zip(spurs, at):
            spur_ids = [ids[k]]
            for p in spur[1:]:
                locs.append((next_node, p))
                spur_ids.append(next_node)
                next_node += 1
            kind = "parking_aisle" if len(spur) > 2 else "driveway"
            service_ways.append((spur_ids, {"highway": "service", "service": kind}))
        lanes = s.lanes_fwd + s.lanes_bwd
        hw = "primary" if s.major and lanes >= 6 else "secondary" if s.major else "residential"
        tags = {"highway": hw, "name": s.name, "surface": "asphalt"}
        if degradation.name == "light":  # the draws of every world made before the profiles, unchanged
            u = rng.random()
            if u >= 0.3:
                tags["lanes"] = str(lanes)
            elif u >= 0.2:
                tags["lanes"] = str(max(1, lanes + int(rng.choice([-1, 1]))))
        elif rng.random() < degradation.lanes_known.get(hw, 0.0):
            wrong = rng.random() < degradation.lanes_wrong_share
            tags["lanes"] = str(max(1, lanes + int(rng.choice([-1, 1])))) if wrong else str(lanes)
        if s.oneway:
            tags["oneway"] = "yes"
        ways.append((1000 + s.id, ids, tags))
    first_service = 1000 + max((s.id for s in net.streets), default=0) + 1000
    ways += [(first_service + k, ids, tags) for k, (ids, tags) in enumerate(service_ways)]
    xs = np.array([p[0] for _, p in locs])
    ys = np.array([p[1] for _, p in locs])
    lat, lon = georef.city_to_wgs84(xs, ys)
    fd, tmp = make_temp(path)  # written beside the target and renamed over it: a killed rewrite keeps the old OSM
    os.close(fd)
    try:
        writer = osmium.SimpleWriter(osmium.io.File(tmp, "pbf"), 0, header, overwrite=True)
        for (nid, _), la, lo in zip(locs, lat, lon):
            writer.add_node(
                osmium.osm.mutable.Node(id=nid, location=osmium.osm.Location(float(lo), float(la)), tags={})
            )
        for wid, ids, tags in ways:
            writer.add_way(osmium.osm.mutable.Way(id=wid, nodes=ids, tags=tags))
        writer.close()
        os.chmod(tmp, default_file_mode())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return len(ways)


def _scenario_table(sid: str, tracks: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]], t0_ns: int) -> pa.Table:
    rows: dict[str, list[Any]] = {
        k: []
        for k in (
            "observed",
            "track_id",
            "object_type",
            "object_category",
            "timestep",
            "position_x",
            "position_y",
            "heading",
            "velocity_x",
            "velocity_y",
            "scenario_id",
            "start_timestamp",
            "end_timestamp",
            "num_timestamps",
            "focal_track_id",
            "city",
        )
    }
    focal = tracks[1][0] if len(tracks) > 1 else "AV"
    for tid, pos, head, vel in tracks:
        for k in range(STEPS):
            rows["observed"].append(k < 50)
            rows["track_id"].append(tid)
            rows["object_type"].append("vehicle")
            rows["object_category"].append(1 if tid == "AV" else (3 if tid == focal else 2))
            rows["timestep"].append(k)
            rows["position_x"].append(float(pos[k, 0]))
            rows["position_y"].append(float(pos[k, 1]))
            rows["heading"].append(float(head[k]))
            rows["velocity_x"].append(float(vel[k, 0]))
            rows["velocity_y"].append(float(vel[k, 1]))
            rows["scenario_id"].append(sid)
            rows["start_timestamp"].append(float(t0_ns))
            rows["end_timestamp"].append(float(t0_ns + (STEPS - 1) * 100_000_000))
            rows["num_timestamps"].append(STEPS)
            rows["focal_track_id"].append(focal)
            rows["city"].append("SIM")
    return pa.table(rows)


def _register_sim_city(world_dir: Path) -> CityGeoref:
    """The SIM frame of the world in ``world_dir`` (whose world.json is written), replacing any earlier world's
    in this process."""
    CITIES.pop("SIM", None)
    _georef_cached.cache_clear()
    ensure_sim_city(world_dir)
    return CityGeoref.for_city("SIM")


def _osm_rng(seed: int) -> np.random.Generator:
    """The OSM draws of a non-light profile: their own stream, so ``rewrite_osm`` on a world gives the OSM that
    ``make_world`` writes with that profile, and the rest of the world does not depend on the profile."""
    return np.random.default_rng([seed, 0x05A])


def rewrite_osm(world_dir: str | Path, profile_name: str) -> dict:
    """Replace the OSM extract of an existing world by one with another degradation profile (HD map, scenarios
    and imagery unchanged, so the satellite inputs and targets stay the same); world.json records the profile."""
    deg = profile(profile_name)
    if deg.name == "light":
        raise ConfigError("the light profile's draws follow the scenarios' in make_world: remake the world instead")
    world_dir = Path(world_dir)
    world_file = world_dir / WORLD_FILE
    if not world_file.is_file():
        raise InputFileError(world_file, "not a simulated world (make one with `smart sim city`)")
    world = json.loads(world_file.read_text())
    params = world["parameters"]
    georef = _register_sim_city(world_dir)
    net = generate_network(int(params["seed"]), float(params["size_m"]))
    n_ways = write_osm(net, georef, _osm_rng(int(params["seed"])), world_dir / "osm" / "world.osm.pbf", deg)
    world["parameters"]["osm_profile"] = deg.name
    world["counts"]["osm_ways"] = n_ways
    atomic_write_json(world_file, world)
    return world


def make_world(params: WorldParams, out: str | Path) -> dict:
    t_start = time.perf_counter()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rng = np.random.default_rng(params.seed)
    zone = _utm_zone(params.lon0_deg)
    e0, n0 = Transformer.from_crs(
        "EPSG:4326", f"+proj=utm +zone={zone} +north +ellps=WGS84 +units=m", always_xy=True
    ).transform(params.lon0_deg, params.lat0_deg)
    offset = offset_for_seed(params.seed, params.max_offset_m)
    world: dict[str, Any] = {  # world.json
        "label": SIMULATED_LABEL,
        "simulated": True,
        "generator": "smart sim city",
        "seed": params.seed,
        "parameters": asdict(params),
        "georeference": {
            "city": "SIM",
            "lat0_deg": params.lat0_deg,
            "lon0_deg": params.lon0_deg,
            "utm_zone": zone,
            "origin_easting_m": e0,
            "origin_northing_m": n0,
            "note": "SIM city frame: UTM grid axes, origin at (lat0, lon0)",
        },
        "imagery": {
            "zoom": params.zoom,
            "georegistration_offset_m": list(offset),
            "format": params.tiles_format,
            "render_style": params.render_style,
            "path": "tiles" if params.tiles_format == "folder" else "tiles.mbtiles",
        },
    }
    atomic_write_json(out / WORLD_FILE, world)  # first: readers find the SIM frame while the rest is written
    georef = _register_sim_city(out)
    net = generate_network(params.seed, params.size_m)
    map_dict = build_world_map(net)
    atomic_write_text(out / "map" / "log_map_archive_SIM_world.json", json.dumps(map_dict))
    hd_map = HDMap.from_dict(map_dict, str(out / "map" / "log_map_archive_SIM_world.json"))
    # scenarios
    starts = sorted(k for k, ls in hd_map.lane_segments.items() if ls.lane_type == "VEHICLE" and not ls.is_intersection)
    seg_items = list(map_dict["lane_segments"].items())
    seg_pts = [np.array([[p["x"], p["y"]] for p in v["centerline"]]) for _, v in seg_items]
    seg_center = np.array([p.mean(axis=0) for p in seg_pts])
    scen_dir = out / "scenarios"
    if scen_dir.exists():
        shutil.rmtree(scen_dir)
    for k in range(params.scenarios):
        sid = f"sim{params.seed:03d}-{k:05d}"
        tracks = [("AV", *trajectory(hd_map, rng, int(rng.choice(starts)), stop=bool(rng.random() < 0.3)))]
        for j in range(int(rng.integers(2, 6))):
            tracks.append(
                (f"{k * 10 + j + 1}", *trajectory(hd_map, rng, int(rng.choice(starts)), stop=bool(rng.random() < 0.2)))
            )
        ego = tracks[0][1]
        near = (
            np.min(np.linalg.norm(seg_center[:, None, :] - ego[None, ::10, :], axis=-1), axis=1)
            < params.local_map_radius_m
        )
        local = {
            "lane_segments": {kk: v for (kk, v), keep in zip(seg_items, near) if keep},
            "drivable_areas": {
                kk: v
                for kk, v in map_dict["drivable_areas"].items()
                if np.min(
                    np.linalg.norm(
                        np.array([[p["x"], p["y"]] for p in v["area_boundary"]])[:, None] - ego[None, ::10], axis=-1
                    )
                )
                < params.local_map_radius_m
            },
            "pedestrian_crossings": {
                kk: v
                for kk, v in map_dict["pedestrian_crossings"].items()
                if np.min(
                    np.linalg.norm(np.array([[p["x"], p["y"]] for p in v["edge1"]])[:, None] - ego[None, ::10], axis=-1)
                )
                < params.local_map_radius_m
            },
        }
        d = scen_dir / sid
        atomic_write_text(d / f"log_map_archive_{sid}.json", json.dumps(local))
        pq.write_table(
            _scenario_table(sid, tracks, 1_700_000_000_000_000_000 + k * 20_000_000_000), d / f"scenario_{sid}.parquet"
        )
    deg = profile(params.osm_profile)
    osm_rng = rng if deg.name == "light" else _osm_rng(params.seed)
    n_ways = write_osm(net, georef, osm_rng, out / "osm" / "world.osm.pbf", deg)
    t_tiles = time.perf_counter()
    scene = build_scene(hd_map, params.seed)
    tiles_path = out / world["imagery"]["path"]
    if tiles_path.exists():
        shutil.rmtree(tiles_path) if tiles_path.is_dir() else tiles_path.unlink()
    n_tiles = render_tiles(
        scene,
        georef,
        RenderConfig(zoom=params.zoom, offset_m=offset, seed=params.seed, style=params.render_style),
        tiles_path,
        params.tiles_format,
    )
    world["counts"] = {
        "streets": len(net.streets),
        "nodes": len(net.nodes),
        "lane_segments": len(map_dict["lane_segments"]),
        "scenarios": params.scenarios,
        "osm_ways": n_ways,
        "tiles": n_tiles,
    }
    world["timing_s"] = {
        "total": round(time.perf_counter() - t_start, 1),
        "imagery": round(time.perf_counter() - t_tiles, 1),
    }
    atomic_write_json(out / WORLD_FILE, world)
    atomic_write_text(
        out / "pipeline.toml",
        f"""# A ready pipeline over this simulated world (everything labelled simulated).
[dataset]
name = "sim-{params.seed}"
cache_root = "cache"
[inputs]
roots = ["scenarios"]
[sampling]
rate_hz = 0.5
[sd]
source = "osm/world.osm.pbf"
[imagery]
source = "{world["imagery"]["path"]}"
zoom = {params.zoom}
[output]
inputs_per_task = 16
""",
    )
    return world
