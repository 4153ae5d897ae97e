"""``smart dataset register``: one offset per area (city, imagery source) of a dataset, estimated from the first
``frames`` frames of each area in a split (file order), recorded in ``registration.json`` beside the manifest.

Crops the build already cut with an offset (``[imagery] register`` / ``offsets_m``; the rows'
``sat_offset_east_m`` / ``sat_offset_north_m``) are estimated against the map itself: the result is the total
offset, and readers apply only what is left (``registration_file``).
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator
from pathlib import Path

from ..dataset.split_file import split_ids
from ..errors import InputFileError
from ..shards.reader import DatasetReader
from ..storage.location import open_parquet
from .estimator import AreaEstimate, EstimatorSettings, area_key, estimate_areas
from .registration_file import AreaRegistration, DatasetRegistration, read_registration, write_registration

FRAMES_PER_AREA = 400  # frames read per area by default (file order)
COLUMNS = [
    "frame_id",
    "city",
    "sat_source",
    "city_heading_rad",
    "sat_jpeg",
    "sat_res_m_per_px",
    "lane_points",
    "lane_is_intersection",
]
OFFSET_COLUMNS = ["sat_offset_east_m", "sat_offset_north_m"]  # shards of earlier versions have none


def area_rows(
    data_dir: str | Path, split: str | None, frames: int = FRAMES_PER_AREA, splits_file: str | Path | None = None
) -> Iterator[dict]:
    """The first ``frames`` rows of every area in ``split`` (None: every frame), file order, one row group at a
    time (only the columns the estimate reads)."""
    reader = DatasetReader(data_dir)
    keep = split_ids(data_dir, split, splits_file)
    taken: Counter[tuple[str, str]] = Counter()
    for shard in reader.shard_paths:
        try:
            pf = open_parquet(shard)
            names = set(pf.schema_arrow.names)
            cols = COLUMNS + [c for c in OFFSET_COLUMNS if c in names]
            for g in range(pf.num_row_groups):
                ids = pf.read_row_group(g, columns=["frame_id", "city", "sat_source"]).to_pylist()
                want = [
                    i
                    for i, r in enumerate(ids)
                    if (keep is None or r["frame_id"] in keep) and taken[area_key(r)] < frames
                ]
                if not want:
                    continue
                rows = pf.read_row_group(g, columns=cols).to_pylist()
                for i in want:
                    key = area_key(rows[i])
                    if taken[key] < frames:
                        taken[key] += 1
                        yield rows[i]
        except (OSError, ValueError, KeyError) as exc:
            raise InputFileError(
                shard, f"unreadable shard for imagery registration ({type(exc).__name__}: {str(exc)[:200]}); rebuild it"
            ) from None


def applied_by_area(rows: list[dict]) -> dict[tuple[str, str], tuple[float, float]]:
    """The offset the build cut each area's crops with (the most common of its rows'; 0 for shards without it)."""
    counts: dict[tuple[str, str], Counter[tuple[float, float]]] = {}
    for r in rows:
        pair = (float(r.get("sat_offset_east_m") or 0.0), float(r.get("sat_offset_north_m") or 0.0))
        counts.setdefault(area_key(r), Counter())[pair] += 1
    return {k: c.most_common(1)[0][0] for k, c in counts.items()}


def register_dataset(
    data_dir: str | Path,
    split: str | None = None,
    frames: int = FRAMES_PER_AREA,
    splits_file: str | Path | None = None,
    settings: EstimatorSettings | None = None,
    write: bool = True,
) -> tuple[DatasetRegistration, list[AreaEstimate]]:
    """Estimate every area of ``split`` and (``write``) record it in ``<data_dir>/registration.json``; areas of
    an earlier registration that this split does not hold are kept. Returns (registration, estimates)."""
    rows = list(area_rows(data_dir, split, frames, splits_file))
    applied = applied_by_area(rows)
    estimates = estimate_areas(rows, settings)
    del rows
    fresh = [
        AreaRegistration.from_estimate(e, applied.get((e.city, e.sat_source), (0.0, 0.0)), "estimated")
        for e in estimates
    ]
    old = read_registration(data_dir)
    seen = {(a.city, a.sat_source) for a in fresh}
    kept = [a for a in (old.areas if old else ()) if (a.city, a.sat_source) not in seen]
    reg = DatasetRegistration(tuple(sorted(kept + fresh, key=lambda a: (a.city, a.sat_source))), split, frames)
    if write:
        write_registration(data_dir, reg)
    return reg, estimates
