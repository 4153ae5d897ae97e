"""The aerial-imagery renderer: a ``Scene`` → web-mercator tiles that look like 0.1–0.15 m/px imagery.

Per render block (``block_tiles`` × ``block_tiles`` tiles), one affine map city (x, y) → block pixels is
fitted through exactly projected control points (city → WGS84 → global pixels); the world is drawn
shifted by the per-world georegistration offset (``offset_m``, 0–2 m, as real imagery has). Layers:
ground (grass and soil noise), sidewalks with curbs, building shadows and roofs, asphalt with colour
variation, bike-lane paint, lane markings with wear, crosswalks, car shadows and cars, trees with
shadows (some over the lanes); then a slight optical blur and JPEG compression per tile.

Two styles (``RenderConfig.style``): ``"clean"`` (the renderer as it was first written) and ``"real_stats"``, drawn
towards what the real aerial tiles measure (docs/real_imagery.md, experiment 3): the world's asphalt grey drawn
from the real cities' range (65–125, not one 88), lane-wide irregular shadows, building shadows twice as long, lane
paint at 0.55 of its opacity, and paint stretches of about 12 m removed. Measured on world 11 (renderer_gap.py):
road in shadow 5.3 → 13.7 %, dark 7.2 → 27.5 %, 12 m stretches without paint 8 → 34 %, marking contrast 53 → 12
grey levels (the real tiles: 22–30, so the contrast overshoots).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import cv2
import numpy as np
import numpy.typing as npt
import shapely
import shapely.prepared
from shapely.geometry.base import BaseGeometry
from shapely.ops import unary_union

from ..atomic import atomic_write_bytes
from ..tiles.sources import write_mbtiles
from ..tiles.tile_math import TileId, global_px_to_lonlat, lonlat_to_global_px
from .noise import fractal_noise, value_noise
from .scene import Scene


class Georef(Protocol):
    """What the renderer needs of a georeference: ``CityGeoref``, or a map's local frame (``LocalFrameGeoref``)."""

    def city_to_wgs84(self, x_m: npt.ArrayLike, y_m: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]: ...

    def wgs84_to_city(self, lat_deg: npt.ArrayLike, lon_deg: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]: ...


SHIFT = 4  # sub-pixel precision of cv2 drawing (1/16 px)
SUN_DIR = np.array([0.55, -0.45])  # shadow direction per metre of height (towards south-east)


@dataclass(frozen=True)
class RenderConfig:
    zoom: int = 20
    tile_size_px: int = 256
    block_tiles: int = 4
    jpeg_quality: int = 82
    offset_m: tuple[float, float] = (
        0.0,
        0.0,
    )  # georegistration error of the imagery (east-ish, north-ish in city axes)
    seed: int = 0
    blur_sigma_px: float = 0.6
    style: str = "clean"  # clean | real_stats (see the module)

    def __post_init__(self) -> None:
        if self.style not in RENDER_STYLES:
            raise ValueError(f"render style {self.style!r}: use one of {RENDER_STYLES}")


RENDER_STYLES = ("clean", "real_stats")


class _Block:
    def __init__(self, georef: Georef, cfg: RenderConfig, gx0: int, gy0: int, size: int) -> None:
        self.gx0, self.gy0, self.size = gx0, gy0, size
        u = np.array([0.0, size / 2, size, 0, size / 2, size, 0, size / 2, size])
        v = np.array([0.0, 0, 0, size / 2, size / 2, size / 2, size, size, size])
        lon, lat = global_px_to_lonlat(gx0 + u, gy0 + v, cfg.zoom, cfg.tile_size_px)
        x, y = georef.wgs84_to_city(lat, lon)
        x, y = np.asarray(x) - cfg.offset_m[0], np.asarray(y) - cfg.offset_m[1]
        design = np.stack([x, y, np.ones_like(x)], axis=1)
        coef, *_ = np.linalg.lstsq(design, np.stack([u, v], axis=1), rcond=None)
        self.affine = coef.T  # [2, 3]: city → block pixel coordinates (corner-based)
        self.m_per_px = float(np.hypot(*self.affine[0, :2]) ** -1)
        inv = np.linalg.inv(np.vstack([self.affine, [0, 0, 1]]))
        corners = inv @ np.array([[0, size, 0, size], [0, 0, size, size], [1, 1, 1, 1]])
        self.city_box = shapely.box(corners[0].min(), corners[1].min(), corners[0].max(), corners[1].max())

    def px(self, xy: np.ndarray) -> np.ndarray:
        p = np.asarray(xy)[:, :2] @ self.affine[:, :2].T + self.affine[:, 2]
        return np.round(p * (1 << SHIFT)).astype(np.int32)

    def rings(self, geom: BaseGeometry) -> list[np.ndarray]:
        out = []
        for g in getattr(geom, "geoms", [geom]):
            if g.is_empty or g.geom_type != "Polygon":
                if hasattr(g, "geoms"):
                    out.extend(self.rings(g))
                continue
            out.append(self.px(np.asarray(g.exterior.coords)))
            out.extend(self.px(np.asarray(r.coords)) for r in g.interiors)
        return out

    def mask(self, geoms: Iterable[BaseGeometry]) -> np.ndarray:
        m = np.zeros((self.size, self.size), dtype=np.uint8)
        rings = [r for g in geoms for r in self.rings(g)]
        if rings:
            cv2.fillPoly(m, rings, 255, cv2.LINE_AA, SHIFT)
        return m


def _bbox(mask: np.ndarray) -> tuple[slice, slice] | None:
    x, y, w, h = cv2.boundingRect(mask)
    return (slice(y, y + h), slice(x, x + w)) if w and h else None


def _blend(img: np.ndarray, mask: np.ndarray, color: np.ndarray) -> None:
    """img ← img·(1 − α) + color·α with α = mask/255, only inside the mask's bounding box."""
    box = _bbox(mask)
    if box is None:
        return
    a = (mask[box].astype(np.float32) / 255.0)[..., None]
    c = color[box] if np.ndim(color) == 3 else color
    img[box] = img[box] * (1 - a) + c * a


def _darken(img: np.ndarray, mask: np.ndarray, amount: float) -> None:
    box = _bbox(mask)
    if box is not None:
        img[box] *= 1 - amount * (mask[box].astype(np.float32) / 255.0)[..., None]


def _tex(
    block: _Block,
    base_rgb: tuple[float, float, float],
    amp: float,
    seed: int,
    cells: tuple[int, ...] = (64, 16, 4),
    gains: tuple[float, ...] = (0.5, 0.3, 0.2),
) -> np.ndarray:
    n = fractal_noise(block.gx0, block.gy0, block.size, block.size, seed, cells, gains) - 0.5
    return np.clip(np.asarray(base_rgb, np.float32)[None, None, :] + amp * n[..., None] * 2, 0, 255)


def render_block(
    scene: Scene, georef: Georef, cfg: RenderConfig, gx0: int, gy0: int, size: int, trees_index: object = None
) -> np.ndarray:
    b = _Block(georef, cfg, gx0, gy0, size)
    s = cfg.seed
    real = cfg.style == "real_stats"
    shadow_len = 1.2 if real else 0.6
    # the world's asphalt: one grey, or (real_stats) a grey drawn from the real cities' medians
    asphalt_rgb = (88.0, 89.0, 92.0)
    if real:
        grey = 65.0 + 60.0 * float(np.random.default_rng((s, 4242)).random())
        asphalt_rgb = (grey, grey + 1.0, grey + 4.0)
    near = b.city_box.buffer(5)
    q = lambda name, area=b.city_box: scene.query(name, area)  # noqa: E731
    # ground: grass with soil patches
    soil = value_noise(gx0, gy0, size, size, 256, s, 11)[..., None]
    grass = _tex(b, (92, 118, 66), 26, s + 1, (128, 32, 8), (0.5, 0.3, 0.2))
    dirt = _tex(b, (132, 118, 92), 18, s + 2)
    img = (grass * (1 - soil * 0.7) + dirt * soil * 0.7).astype(np.float32)
    # sidewalks and curbs
    walks = q("sidewalk", near)
    if walks:
        _blend(img, b.mask([w.intersection(near) for w in walks]), _tex(b, (178, 176, 170), 14, s + 3))
    # buildings: shadows, then roofs (one colour fill per roof, one shared texture)
    blds = q("buildings", b.city_box.buffer(30))
    if blds:
        shadows = [
            shapely.union(
                bd.polygon, shapely.affinity.translate(bd.polygon, *(SUN_DIR * bd.height_m * shadow_len))
            ).convex_hull
            for bd in blds
        ]
        _darken(img, b.mask(shadows), 0.45)
        roof_rgb = np.zeros_like(img)
        for bd in blds:
            cv2.fillPoly(roof_rgb, b.rings(bd.polygon), tuple(float(v) for v in bd.color), cv2.LINE_AA, SHIFT)
        grain = 0.9 + 0.2 * fractal_noise(gx0, gy0, size, size, s + 4, (16, 4), (0.6, 0.4))[..., None]
        _blend(img, b.mask([bd.polygon for bd in blds]), roof_rgb * grain)
        _darken(img, b.mask([bd.polygon.exterior.buffer(0.3) for bd in blds]), 0.2)
    # asphalt with colour variation and patches
    parts = q("asphalt", near)
    if parts:
        area = unary_union([p.intersection(near) for p in parts])
        patches = value_noise(gx0, gy0, size, size, 128, s, 21)[..., None]
        asph = _tex(b, asphalt_rgb, 20, s + 5, (32, 8, 2), (0.3, 0.4, 0.3)) * (0.85 + 0.3 * patches)
        _blend(img, b.mask([area]), asph)
        _blend(
            img,
            b.mask(
                [area.exterior.buffer(0.12)]
                if isinstance(area, shapely.Polygon)  # geom_type "Polygon"
                else [g.exterior.buffer(0.12) for g in getattr(area, "geoms", [])]
            ),
            np.array([200, 198, 192], np.float32),
        )
    bikes = q("bike", near)
    if bikes:
        _blend(img, (b.mask(bikes) * 0.6).astype(np.uint8), np.array([70, 140, 85], np.float32))
    # markings with wear
    wear = np.clip(0.35 + value_noise(gx0, gy0, size, size, 8, s, 31) * 0.9, 0, 1)
    if real:  # weaker paint, and stretches of about 12 m (96 px) without it
        stretch = value_noise(gx0, gy0, size, size, 96, s, 33)
        wear = wear * 0.55 * np.clip((stretch - 0.36) * 8.0, 0, 1)
    marks = q("markings")
    for color, rgb in (("white", (236, 236, 230)), ("yellow", (228, 186, 62))):
        polys = [mk.polygon for mk in marks if mk.color == color]
        if polys:
            _blend(img, (b.mask(polys) * wear).astype(np.uint8), np.array(rgb, np.float32))
    cw = q("crosswalks")
    if cw:
        _blend(img, (b.mask(cw) * wear).astype(np.uint8), np.array([232, 232, 226], np.float32))
    # cars with shadows
    cars = q("cars")
    if cars:
        _darken(img, b.mask([shapely.affinity.translate(c.polygon, *(SUN_DIR * 1.2)) for c in cars]), 0.5)
        car_rgb = np.zeros_like(img)
        for c in cars:
            cv2.fillPoly(car_rgb, b.rings(c.polygon), tuple(float(v) for v in c.color), cv2.LINE_AA, SHIFT)
        _blend(img, b.mask([c.polygon for c in cars]), car_rgb)
        screens = []
        for c in cars:
            cx, cy = c.polygon.centroid.x, c.polygon.centroid.y
            screens.append(
                shapely.affinity.rotate(
                    shapely.box(cx + 0.4, cy - 0.75, cx + 1.3, cy + 0.75),
                    c.heading_rad,
                    origin=(cx, cy),
                    use_radians=True,
                )
            )
        _blend(img, b.mask(screens), np.array([40, 48, 58], np.float32))
    # trees: shadows, then canopy
    trees = q("trees")
    if trees:
        _darken(
            img,
            b.mask(
                [
                    shapely.Point(t.x_m + SUN_DIR[0] * 6, t.y_m + SUN_DIR[1] * 6).buffer(t.radius_m, quad_segs=6)
                    for t in trees
                ]
            ),
            0.4,
        )
        crown = b.mask([shapely.Point(t.x_m, t.y_m).buffer(t.radius_m, quad_segs=6) for t in trees])
        leaf = _tex(b, (58, 86, 44), 40, s + 7, (16, 4, 2), (0.4, 0.4, 0.2))
        _blend(img, crown, leaf)
    if real:  # lane-wide irregular shadows (buildings and trees off the scene)
        field = fractal_noise(gx0, gy0, size, size, s + 9, (192, 48, 12), (0.6, 0.3, 0.1))
        shade = np.clip((field - 0.56) * 6.0, 0, 1)
        _darken(img, (shade * 255).astype(np.uint8), 0.55)
    img = img.astype(np.uint8)
    if cfg.blur_sigma_px > 0:
        img = cv2.GaussianBlur(img, (0, 0), cfg.blur_sigma_px)
    return img


def tiles_covering_city_bounds(
    georef: Georef, bounds_m: tuple[float, float, float, float], zoom: int, tile_size_px: int = 256
) -> tuple[int, int, int, int]:
    """(tx0, ty0, tx1, ty1) inclusive tile range covering a city-frame box."""
    x0, y0, x1, y1 = bounds_m
    lat, lon = georef.city_to_wgs84(np.array([x0, x1, x0, x1]), np.array([y0, y0, y1, y1]))
    gx, gy = lonlat_to_global_px(lon, lat, zoom, tile_size_px)
    return (
        int(gx.min() // tile_size_px),
        int(gy.min() // tile_size_px),
        int(gx.max() // tile_size_px),
        int(gy.max() // tile_size_px),
    )


def needed_tiles(scene: Scene, georef: Georef, cfg: RenderConfig) -> set[tuple[int, int]]:
    """(x, y) of the tiles that touch the scene's zone (the roads and their surroundings)."""
    t = cfg.tile_size_px
    tx0, ty0, tx1, ty1 = tiles_covering_city_bounds(georef, scene.bounds_m, cfg.zoom, t)
    xs, ys = np.meshgrid(np.arange(tx0, tx1 + 2), np.arange(ty0, ty1 + 2))
    lon, lat = global_px_to_lonlat(xs * t, ys * t, cfg.zoom, t)
    cx, cy = georef.wgs84_to_city(lat, lon)
    zone = shapely.prepared.prep(scene.zone if scene.zone is not None else shapely.box(*scene.bounds_m))
    out = set()
    for j in range(ys.shape[0] - 1):
        for i in range(xs.shape[1] - 1):
            quad = shapely.Polygon(
                [
                    (cx[j, i], cy[j, i]),
                    (cx[j, i + 1], cy[j, i + 1]),
                    (cx[j + 1, i + 1], cy[j + 1, i + 1]),
                    (cx[j + 1, i], cy[j + 1, i]),
                ]
            )
            if zone.intersects(quad):
                out.add((tx0 + i, ty0 + j))
    return out


def render_tiles(scene: Scene, georef: Georef, cfg: RenderConfig, out: str | Path, fmt: str = "folder") -> int:
    """Render every tile over the scene's bounds to ``out`` (folder ``<z>/<x>/<y>.jpg`` or an .mbtiles file)."""
    t = cfg.tile_size_px
    tx0, ty0, tx1, ty1 = tiles_covering_city_bounds(georef, scene.bounds_m, cfg.zoom, t)
    out = Path(out)
    mb: dict[TileId, bytes] = {}
    count = 0
    step = cfg.block_tiles
    needed = needed_tiles(scene, georef, cfg)
    for by in range(ty0, ty1 + 1, step):
        for bx in range(tx0, tx1 + 1, step):
            if not any((bx + i, by + j) in needed for i in range(step) for j in range(step)):
                continue
            img = render_block(scene, georef, cfg, bx * t, by * t, step * t)
            bgr = cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
            for j in range(step):
                for i in range(step):
                    x, y = bx + i, by + j
                    if (x, y) not in needed:
                        continue
                    tile = bgr[j * t : (j + 1) * t, i * t : (i + 1) * t]
                    data = cv2.imencode(".jpg", tile, [cv2.IMWRITE_JPEG_QUALITY, cfg.jpeg_quality])[1].tobytes()
                    tid = TileId(cfg.zoom, x, y)
                    if fmt == "mbtiles":
                        mb[tid] = data
                    else:
                        atomic_write_bytes(out / str(cfg.zoom) / str(x) / f"{y}.jpg", data)
                    count += 1
    if fmt == "mbtiles":
        write_mbtiles(
            out, mb, "jpg", "smart simulated imagery", {"description": "simulated aerial imagery (smart sim)"}
        )
    return count
