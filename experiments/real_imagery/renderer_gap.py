"""Experiment 3 of issue 35: what the simulated renderer lacks, measured on crops with the GT lanes as reference.

Every statistic is read from the crops the model sees (the shards' ``sat_jpeg``, 0.2 m/px, ego frame) and their GT
lane centrelines (``lane_points``; lanes flagged ``lane_is_intersection`` are left out of the marking statistics,
junctions carry no lane lines). Per group of datasets (real tiles per city, a rendered world, …):

* **marking contrast**: at a sample every 1 m along each GT lane, the grey profile across the lane (±3 m, 0.05 m
  steps, bilinear) is read; the road level is its median within ±0.7 m of the centreline (between the wheels),
  each lane boundary is searched within ±0.5 m of its expected place (half the distance to the neighbouring
  parallel lane, else 1.75 m), and the contrast is the profile's maximum there minus the road level (grey levels,
  0–255; the median and the 25/75 % quantiles over all boundary samples).
* **marking width**: the width of that peak at half its height above the road level (a top-hat profile's width),
  over the boundaries whose contrast reaches the "present" threshold.
* **marking absent**: the fraction of boundary samples (so of GT lane length, per side) whose contrast is below
  ``--present-grey`` (20 grey levels): worn, unpainted or hidden (trees, cars, shadows).
* **shadow / darkness** over the road (pixels within 1.2 m of any GT centreline): the fraction darker than 0.6 ×
  the frame's road median (cast shadows), the fraction darker than grey 60 (dark at all), and the coefficient of
  variation of the road's grey level.
* **vegetation over lanes**: the fraction of the pixels within 1 m of the GT centrelines that are green-dominant
  (2G − R − B > 25 with G the largest channel).
* **cars on lanes**: blobs on the road mask (within 1.5 m of a centreline) that differ from the road's median
  colour (|grey − median| > 45 or chroma > 60), opened by 3 × 3, of car size (3–16 m²); per km of GT lane.
* **lane width** (GT): at a sample every 2 m along each lane (within |x| < 30 m, |y| < 10 m of the ego), the
  distance to the nearest parallel GT lane crossed by the normal within 2–6 m; **lanes per road**: the number of
  parallel lanes in the cross-section chained by gaps under 5.5 m.

Research-only imagery: the script reads crops and prints numbers only.

    .venv/bin/python experiments/real_imagery/renderer_gap.py \
        --group Boston=out/real_tiles/tile0,out/real_tiles/tile1 --group rendered=out/real_imagery/simworld_ds \
        [--group miami=out/real_imagery/miami_real@-0.86,-0.51] \
        [--frames 300] [--json out/real_imagery/renderer_gap.json]
    .venv/bin/python experiments/real_imagery/renderer_gap.py --default   # the groups of docs/real_imagery.md
"""

from __future__ import annotations

import argparse
import json
import random
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
import pyarrow.parquet as pq

ROOT = Path(__file__).resolve().parents[2]
RES_M = 0.2
HALF_LANE_M = 1.75
STEP_M = 0.05  # across-lane profile step
MAX_LINE_M = 1.0  # a marking is a line: its half-height region lies within ± MAX_LINE_M / 2 of its peak
DASH_CYCLE_M = 12  # US dashed lines: 3 m dash + 9 m gap
COLUMNS = ["frame_id", "city", "sat_source", "city_heading_rad", "sat_jpeg", "lane_points", "lane_is_intersection"]
REG_COLUMNS = ["sat_res_m_per_px", "sat_offset_east_m", "sat_offset_north_m"]


@dataclass
class Stats:
    contrast: list[float] = field(default_factory=list)
    width_m: list[float] = field(default_factory=list)
    shadow_frac: list[float] = field(default_factory=list)
    dark_frac: list[float] = field(default_factory=list)
    road_cv: list[float] = field(default_factory=list)
    green_frac: list[float] = field(default_factory=list)
    cars: int = 0
    lane_km: float = 0.0
    lane_width_m: list[float] = field(default_factory=list)
    lanes_per_road: list[int] = field(default_factory=list)
    frames: int = 0
    road_grey: list[float] = field(default_factory=list)
    present: dict[int, list[bool | None]] = field(default_factory=lambda: {1: [], -1: []})


def line_width_m(prof: np.ndarray, jj: int, level: float, con: float) -> float | None:
    """Width at half height of the peak at ``jj`` above ``level`` (profile steps of ``STEP_M``); None when the
    half-height region runs past ``MAX_LINE_M`` / 2 on either side (an edge or a bright plateau, not a line)."""
    if con <= 0:
        return None
    above = prof > level + con / 2
    lo = hi = jj
    while lo > 0 and above[lo - 1]:
        lo -= 1
    while hi < len(prof) - 1 and above[hi + 1]:
        hi += 1
    reach = MAX_LINE_M / 2 / STEP_M
    if jj - lo > reach or hi - jj > reach or lo == 0 or hi == len(prof) - 1:
        return None
    return float((hi - lo + 1) * STEP_M)


def absent_fraction(flags: list[bool | None], window: int) -> float:
    """Fraction of ``window``-sample stretches (1 m samples, per lane side) with no present marking sample."""
    n = absent = 0
    run: list[bool] = []
    for f in [*flags, None]:
        if f is None:
            for i in range(0, len(run) - window // 2, window):
                n += 1
                absent += not any(run[i : i + window])
            run = []
        else:
            run.append(f)
    return absent / n if n else float("nan")


def ego_to_px(xy: np.ndarray) -> np.ndarray:
    """Ego metres (x fwd, y left) → continuous (col, row) of the BEV raster (DESIGN.md: pixel i covers [i, i+1))."""
    return np.stack([(25.0 - xy[..., 1]) / RES_M, (50.0 - xy[..., 0]) / RES_M], axis=-1)


def resample(xy: np.ndarray, step_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Points every ``step_m`` along a polyline and their unit tangents."""
    seg = np.hypot(*np.diff(xy, axis=0).T)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] < step_m:
        return np.zeros((0, 2)), np.zeros((0, 2))
    t = np.arange(step_m / 2, s[-1], step_m)
    p = np.stack([np.interp(t, s, xy[:, 0]), np.interp(t, s, xy[:, 1])], axis=1)
    i = np.clip(np.searchsorted(s, t) - 1, 0, len(seg) - 1)
    d = (xy[i + 1] - xy[i]) / np.maximum(seg[i], 1e-9)[:, None]
    return p, d


def normal_crossings(
    p: np.ndarray, n: np.ndarray, d: np.ndarray, segs: np.ndarray, own: np.ndarray
) -> list[np.ndarray]:
    """For each sample (p, normal n, tangent d): signed offsets along n where the normal line crosses a segment of
    another lane whose direction is parallel (|cos| > 0.95); ``segs`` [S, 2, 2], ``own`` [S] lane index masks."""
    out = []
    a, b = segs[:, 0], segs[:, 1]
    e = b - a
    elen = np.maximum(np.hypot(e[:, 0], e[:, 1]), 1e-9)
    for k in range(len(p)):
        # p + u n = a + v e  → solve [n, -e] [u, v]ᵀ = a − p
        det = n[k, 0] * (-e[:, 1]) - n[k, 1] * (-e[:, 0])
        rhs = a - p[k]
        with np.errstate(divide="ignore", invalid="ignore"):
            u = (rhs[:, 0] * (-e[:, 1]) - rhs[:, 1] * (-e[:, 0])) / det
            v = (n[k, 0] * rhs[:, 1] - n[k, 1] * rhs[:, 0]) / det
        par = np.abs((e @ d[k]) / elen) > 0.95
        ok = (np.abs(det) > 1e-9) & (v >= 0) & (v <= 1) & par & ~own[k] & (np.abs(u) < 20)
        out.append(np.sort(u[ok]))
    return out


def bilinear(img: np.ndarray, px: np.ndarray) -> np.ndarray:
    """Sample a float image at continuous (col, row) (pixel centres at i + 0.5)."""
    m = px - 0.5
    return cv2.remap(img, m[..., 0].astype(np.float32), m[..., 1].astype(np.float32), cv2.INTER_LINEAR,
                     borderMode=cv2.BORDER_CONSTANT, borderValue=np.nan)  # fmt: skip


def frame_stats(row: dict, st: Stats, present_grey: float) -> None:
    bgr = cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR)
    if bgr is None:
        return
    h, w = bgr.shape[:2]
    grey = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(np.float32)
    dx, dy = row.get("_gt_shift_m", (0.0, 0.0))
    lanes = [np.asarray(p, dtype=np.float64)[:, :2] + (dx, dy) for p in row["lane_points"]]
    inter = list(row["lane_is_intersection"])
    if not lanes:
        return
    st.frames += 1
    # road masks from all GT centrelines
    masks = {}
    for r_m in (1.0, 1.2, 1.5):
        m = np.zeros((h, w), np.uint8)
        for ln in lanes:
            px = ego_to_px(ln) - 0.5
            thick = max(1, int(round(2 * r_m / RES_M)))
            cv2.polylines(m, [np.round(px * 4).astype(np.int32)], False, 1, thick, cv2.LINE_8, shift=2)
        masks[r_m] = m.astype(bool)
    road = grey[masks[1.2]]
    if road.size < 50:
        return
    med = float(np.median(road))
    st.road_grey.append(med)
    st.shadow_frac.append(float(np.mean(road < 0.6 * med)))
    st.dark_frac.append(float(np.mean(road < 60)))
    st.road_cv.append(float(np.std(road) / max(np.mean(road), 1e-6)))
    b, g, r = (bgr[..., i].astype(np.int32) for i in range(3))
    green = (2 * g - r - b > 25) & (g >= r) & (g >= b)
    st.green_frac.append(float(np.mean(green[masks[1.0]])))
    # car-sized blobs of off-road colour on the road
    med_bgr = np.median(bgr[masks[1.5]], axis=0)
    chroma = bgr.max(axis=2).astype(np.int32) - bgr.min(axis=2).astype(np.int32)
    odd = (np.abs(grey - med) > 45) | ((chroma > 60) & (np.abs(bgr.astype(np.int32) - med_bgr).max(axis=2) > 40))
    odd &= masks[1.5]
    odd = cv2.morphologyEx(odd.astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
    n_cc, _, stats, _ = cv2.connectedComponentsWithStats(odd, connectivity=8)
    area_m2 = stats[1:, cv2.CC_STAT_AREA] * RES_M * RES_M
    st.cars += int(np.sum((area_m2 >= 3) & (area_m2 <= 16)))
    # segments of every lane, for the neighbours across
    seg_list, seg_lane = [], []
    for i, ln in enumerate(lanes):
        if len(ln) >= 2:
            seg_list.append(np.stack([ln[:-1], ln[1:]], axis=1))
            seg_lane.append(np.full(len(ln) - 1, i))
    segs, seg_of = np.concatenate(seg_list), np.concatenate(seg_lane)
    offs = np.arange(-3.0, 3.0 + 1e-9, STEP_M)
    for i, ln in enumerate(lanes):
        if inter[i] or len(ln) < 2:
            continue
        st.lane_km += float(np.hypot(*np.diff(ln, axis=0).T).sum()) / 1000.0
        p, d = resample(ln, 1.0)
        if not len(p):
            continue
        n = np.stack([-d[:, 1], d[:, 0]], axis=1)  # left normal
        cross = normal_crossings(p, n, d, segs, np.broadcast_to(seg_of == i, (len(p), len(segs))))
        prof_xy = p[:, None, :] + offs[None, :, None] * n[:, None, :]
        prof = bilinear(grey, ego_to_px(prof_xy))  # [K, O]
        centre = np.abs(offs) <= 0.7
        for k in range(len(p)):
            if np.isnan(prof[k]).any():
                continue
            level = float(np.median(prof[k, centre]))
            for side in (1, -1):
                c = cross[k]
                near = c[(c * side > 2.0) & (c * side < 6.0)]
                half = float(np.min(np.abs(near))) / 2 if len(near) else HALF_LANE_M
                win = (offs * side > half - 0.5) & (offs * side < half + 0.5)
                j = np.flatnonzero(win)
                jj = j[int(np.argmax(prof[k, j]))]
                con = float(prof[k, jj]) - level
                width = line_width_m(prof[k], jj, level, con)
                st.contrast.append(con)
                present = con >= present_grey and width is not None
                st.present[side].append(present)
                if present:
                    st.width_m.append(width)
        for side in (1, -1):
            st.present[side].append(None)  # a lane's end: windows do not run across lanes
        # GT lane width and lanes per road (central samples only, so the normal stays inside the crop)
        p2, d2 = resample(ln, 2.0)
        keep = (np.abs(p2[:, 0]) < 30) & (np.abs(p2[:, 1]) < 10)
        p2, d2 = p2[keep], d2[keep]
        if not len(p2):
            continue
        n2 = np.stack([-d2[:, 1], d2[:, 0]], axis=1)
        for c in normal_crossings(p2, n2, d2, segs, np.broadcast_to(seg_of == i, (len(p2), len(segs)))):
            c = c[np.abs(c) > 0.5]
            near = np.abs(c[(np.abs(c) >= 2.0) & (np.abs(c) <= 6.0)])
            if len(near):
                st.lane_width_m.append(float(near.min()))
            count = 1
            for sgn in (1, -1):
                side = np.sort(c[c * sgn > 0] * sgn)
                cur = 0.0
                for o in side:
                    if o - cur > 5.5:
                        break
                    count, cur = count + 1, o
            st.lanes_per_road.append(count)


def rows_of(datasets: list[Path], frames: int, seed: int) -> list[dict]:
    """Up to ``frames`` rows drawn at random (seeded) from the datasets together."""
    ids: list[tuple[Path, int, int]] = []
    for ds in datasets:
        m = json.loads((ds / "manifest.json").read_text())
        for s in m["shards"]:
            pf = pq.ParquetFile(ds / s["path"])
            for g in range(pf.num_row_groups):
                ids += [(ds / s["path"], g, r) for r in range(pf.metadata.row_group(g).num_rows)]
    random.Random(seed).shuffle(ids)
    take = ids[:frames] if frames > 0 else ids
    by_group: dict[tuple[Path, int], list[int]] = defaultdict(list)
    for path, g, r in take:
        by_group[(path, g)].append(r)
    rows = []
    for (path, g), rs in sorted(by_group.items()):
        pf = pq.ParquetFile(path)
        t = pf.read_row_group(g, columns=COLUMNS + [c for c in REG_COLUMNS if c in pf.schema_arrow.names])
        rows += [t.slice(r, 1).to_pylist()[0] for r in rs]
    return rows


def register(
    rows: list[dict], given: tuple[float, float] | None = None
) -> dict[tuple[str, str], tuple[float, float] | None]:
    """The imagery's offset against the GT per area (city, imagery source), by the project's estimator
    (``smartdata.registration``, gates relaxed: every estimate is taken); each row's GT lanes are then moved by
    R(−yaw)·(o − applied) so that the statistics read the markings where the imagery shows them."""
    from smartdata.registration.estimator import EstimatorSettings, estimate_areas
    from smartdata.registration.marking_correlation import ego_shift_m

    for r in rows:
        r.setdefault("sat_res_m_per_px", RES_M)
    if given is not None:
        offsets: dict[tuple[str, str], tuple[float, float] | None] = {
            (str(r.get("city", "")), str(r.get("sat_source", ""))): given for r in rows
        }
    else:
        est = estimate_areas(rows, EstimatorSettings(min_sharpness=0.0, max_halves_m=1e9, min_frames=5))
        offsets = {(a.city, a.sat_source): (a.east_m, a.north_m) if a.determined else None for a in est}
    for r in rows:
        o = offsets.get((str(r.get("city", "")), str(r.get("sat_source", ""))))
        if o is not None:
            e = o[0] - float(r.get("sat_offset_east_m") or 0.0)
            n = o[1] - float(r.get("sat_offset_north_m") or 0.0)
            r["_gt_shift_m"] = ego_shift_m(e, n, float(r["city_heading_rad"]))
    return offsets


def summary(st: Stats, present_grey: float) -> dict:
    def q(v: list[float], p: float) -> float:
        return float(np.quantile(v, p)) if v else float("nan")

    lpr = np.asarray(st.lanes_per_road)
    return {
        "frames": st.frames,
        "road_grey_median": q(st.road_grey, 0.5),
        "contrast_median": q(st.contrast, 0.5),
        "contrast_q25": q(st.contrast, 0.25),
        "contrast_q75": q(st.contrast, 0.75),
        "marking_width_median_m": q(st.width_m, 0.5),
        "marking_width_q25_m": q(st.width_m, 0.25),
        "marking_width_q75_m": q(st.width_m, 0.75),
        "marking_absent_frac": 1 - float(np.mean([f for v in st.present.values() for f in v if f is not None]))
        if st.contrast
        else float("nan"),
        "marking_absent_12m_frac": float(np.nanmean([absent_fraction(v, DASH_CYCLE_M) for v in st.present.values()])),
        "shadow_frac": float(np.mean(st.shadow_frac)) if st.shadow_frac else float("nan"),
        "dark_frac": float(np.mean(st.dark_frac)) if st.dark_frac else float("nan"),
        "road_cv": q(st.road_cv, 0.5),
        "green_on_lanes_frac": float(np.mean(st.green_frac)) if st.green_frac else float("nan"),
        "car_blobs_per_km": st.cars / st.lane_km if st.lane_km else float("nan"),
        "lane_width_median_m": q(st.lane_width_m, 0.5),
        "lane_width_q10_m": q(st.lane_width_m, 0.1),
        "lane_width_q90_m": q(st.lane_width_m, 0.9),
        "lanes_per_road_mean": float(lpr.mean()) if len(lpr) else float("nan"),
        "lanes_per_road_frac": {str(k): float(np.mean(np.minimum(lpr, 6) == k)) for k in range(1, 7)}
        if len(lpr)
        else {},
    }


def parse_group(spec: str) -> tuple[str, list[Path], tuple[float, float] | None]:
    """``NAME=DS[,DS…][@EAST,NORTH]``: the offset, when given, replaces the estimate."""
    name, rest = spec.split("=", 1)
    given = None
    if "@" in rest:
        rest, o = rest.split("@", 1)
        e, n = (float(v) for v in o.split(","))
        given = (e, n)
    return name, [Path(p) for p in rest.split(",")], given


def default_groups() -> list[tuple[str, list[Path], tuple[float, float] | None]]:
    tiles = json.loads((ROOT.parent / "shared/data/imagery/research_only/laneextraction/tiles.json").read_text())
    names = {"BOS": "real Boston", "Phoenix": "real Phoenix", "SEA": "real Seattle", "MIA": "real Miami"}
    groups: dict[str, list[Path]] = defaultdict(list)
    for t in tiles:
        p = ROOT / "out/real_tiles" / f"tile{t['tile']}"
        if (p / "manifest.json").exists():
            groups[names.get(t["city"], t["city"])].append(p)
    out: list[tuple[str, list[Path], tuple[float, float] | None]] = [(k, v, None) for k, v in groups.items()]
    # the two Miami AV2 datasets hold one drive (22 frames): their offsets are given, not estimated (the real
    # tiles' from miami_offset.py, the rendered imagery's from its seed: smartdata.sim.imagery.offset_for_seed(0))
    for name, rel, given in (
        ("rendered world", "out/real_imagery/simworld_ds", None),
        ("AV2 Miami, real", "out/real_imagery/miami_real", (-0.86, -0.51)),
        ("AV2 Miami, rendered", "out/real_imagery/miami_rendered", (-1.553, -1.066)),
    ):
        if (ROOT / rel / "manifest.json").exists():
            out.append((name, [ROOT / rel], given))
    return out


def print_table(results: dict[str, dict]) -> None:
    rows = [
        ("frames", "frames", "{:.0f}"),
        ("road grey level (median)", "road_grey_median", "{:.0f}"),
        ("marking contrast, grey levels: median (q25–q75)", None, None),
        ("marking width at half height, m: median (q25–q75)", None, None),
        ("lane-boundary samples (1 m) without a line of ≥ 20 grey", "marking_absent_frac", "{:.0%}"),
        ("lane-boundary 12 m stretches without any (worn / unpainted / hidden)", "marking_absent_12m_frac", "{:.0%}"),
        ("road pixels in shadow (< 0.6 × road median)", "shadow_frac", "{:.1%}"),
        ("road pixels dark (grey < 60)", "dark_frac", "{:.1%}"),
        ("road grey coefficient of variation (median)", "road_cv", "{:.2f}"),
        ("lane pixels green-dominant (vegetation)", "green_on_lanes_frac", "{:.1%}"),
        ("car-sized blobs on lanes per km of lane", "car_blobs_per_km", "{:.0f}"),
        ("GT lane width, m: median (q10–q90)", None, None),
        ("GT lanes per road (cross-section): mean", "lanes_per_road_mean", "{:.2f}"),
        ("GT lanes per road: share 1 / 2 / 3 / 4 / 5+", None, None),
    ]
    names = list(results)
    print("| statistic | " + " | ".join(names) + " |")
    print("| --- |" + " --- |" * len(names))
    for label, key, fmt in rows:
        cells = []
        for n in names:
            r = results[n]
            if key:
                cells.append(fmt.format(r[key]))
            elif label.startswith("marking contrast"):
                cells.append(f"{r['contrast_median']:.0f} ({r['contrast_q25']:.0f}–{r['contrast_q75']:.0f})")
            elif label.startswith("marking width"):
                cells.append(
                    f"{r['marking_width_median_m']:.2f} ({r['marking_width_q25_m']:.2f}–{r['marking_width_q75_m']:.2f})"
                )
            elif label.startswith("GT lane width"):
                cells.append(
                    f"{r['lane_width_median_m']:.2f} ({r['lane_width_q10_m']:.2f}–{r['lane_width_q90_m']:.2f})"
                )
            else:
                f = r["lanes_per_road_frac"]
                five = sum(f.get(str(k), 0.0) for k in (5, 6))
                cells.append(
                    " / ".join(f"{100 * f.get(str(k), 0):.0f}" for k in (1, 2, 3, 4)) + f" / {100 * five:.0f} %"
                )
        print(f"| {label} | " + " | ".join(cells) + " |")
    cells = []
    for n in names:
        offs = [o for o in results[n].get("imagery_offsets_m", {}).values() if o is not None]
        cells.append("; ".join(f"{o[0]:+.1f}, {o[1]:+.1f}" for o in offs[:3]) + (" …" if len(offs) > 3 else "") or "—")
    print("| imagery offset vs GT (east, north m; estimated, GT moved by it) | " + " | ".join(cells) + " |")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--group", action="append", default=[], help="NAME=DS[,DS…]")
    ap.add_argument("--default", action="store_true", help="the real tiles per city, the rendered world, Miami AV2")
    ap.add_argument("--frames", type=int, default=300, help="frames drawn per group (0: all)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--present-grey", type=float, default=20.0)
    ap.add_argument("--no-register", action="store_true", help="measure at the GT as it is (no offset estimate)")
    ap.add_argument("--json", type=Path)
    args = ap.parse_args()
    groups = [parse_group(g) for g in args.group]
    if args.default:
        groups += default_groups()
    if not groups:
        raise SystemExit("no group: --group NAME=DS[,DS…] or --default")
    results = {}
    for name, datasets, given in groups:
        st = Stats()
        rows = rows_of(datasets, args.frames, args.seed)
        offsets = {} if args.no_register else register(rows, given)
        for row in rows:
            frame_stats(row, st, args.present_grey)
        results[name] = summary(st, args.present_grey)
        results[name]["imagery_offsets_m"] = {f"{c} {src}": o for (c, src), o in offsets.items()}
    if args.json:
        args.json.write_text(json.dumps(results, indent=1) + "\n")
    print_table(results)


if __name__ == "__main__":
    main()
