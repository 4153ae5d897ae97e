"""``[imagery] register = "auto"`` and ``[imagery] offsets_m``: crops cut registered to the HD map at build time.

Two passes. Pass 1 (here, in the build's process, before any task): for each city, the rows of its first inputs
(sorted, as the tasks take them) up to ``FIRST_FRAMES`` frames are built with the crops as the imagery has them,
and the city's offset is estimated from them (``registration.estimator``: the GT lanes against the crops'
markings). Pass 2 (the tasks): every crop of a city with an offset o is cut at the pose moved by R(−yaw)·o
(``task.registered_pose``): the crop's affine is fitted through the moved control points, so the tiles are
resampled once, never a cut JPEG again. Offsets given by hand (``offsets_m``, per city code) are applied the same
way and not estimated. A city whose first frames do not determine the offset is built as the imagery has it, with
one line saying why.

Every row records what it was cut with (``sat_offset_east_m``, ``sat_offset_north_m``), and ``registration.json``
records each area's offset with ``applied_m`` equal to it (readers then have nothing left to correct). A build that
appends inputs keeps the offsets the dataset was first built with.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from rich.console import Console

from ..errors import SmartDataError
from ..registration.estimator import AreaEstimate, estimate_areas
from ..registration.registration_file import (
    AreaRegistration,
    DatasetRegistration,
    read_registration,
    write_registration,
)
from ..storage.object_path import ObjectPath
from .inputs import BuildInput, input_key
from .pipeline_config import PipelineConfig
from .plan import FramePlan
from .sd_extracts import SDPlan
from .task import ImageryPlan, build_rows_for_input

FIRST_FRAMES = 200  # frames per city that pass 1 estimates on


def first_rows(
    cfg: PipelineConfig, items: list[BuildInput], imagery: ImageryPlan, sd: SDPlan, limit: int = FIRST_FRAMES
) -> list[dict]:
    """The rows of ``items`` in order, crops as the imagery has them, until ``limit`` (inputs that fail are skipped:
    the tasks report them)."""
    rows: list[dict] = []
    plain = replace(imagery, offset_by_city={})
    for item in items:
        try:
            rows.extend(build_rows_for_input(item, cfg, plain, [], False, sd))
        except SmartDataError:
            continue
        if len(rows) >= limit:
            break
    return rows[:limit]


def register_at_build(
    cfg: PipelineConfig,
    inputs: list[BuildInput],
    plan: FramePlan,
    imagery: ImageryPlan,
    sd: SDPlan,
    out: str | Path | ObjectPath,
    console: Console,
) -> ImageryPlan:
    """``imagery`` with the offset of every city that has one (pass 1 done); ``registration.json`` written."""
    given = cfg.imagery.offset_by_city()
    if cfg.imagery.register == "off" and not given:
        return imagery
    earlier = read_registration(out)
    kept = {a.city: a for a in (earlier.areas if earlier else ()) if a.method == "auto" and a.offset_m is not None}
    by_city: dict[str, list[BuildInput]] = {}
    for item in inputs:
        city = plan.city_by_input.get(input_key(item))
        if city is not None:
            by_city.setdefault(city, []).append(item)
    offsets: dict[str, tuple[float, float]] = {}
    areas: list[AreaRegistration] = []
    for city in sorted(by_city):
        label = imagery.for_city(city)[1]
        if city in given:
            o = given[city]
            offsets[city] = o
            areas.append(AreaRegistration(city, label, o, o, "given", note="[imagery] offsets_m"))
        elif cfg.imagery.register == "auto" and city in kept:  # an append: the crops already built keep theirs
            offsets[city] = kept[city].applied_m
            areas.append(kept[city])
        elif cfg.imagery.register == "auto":
            console.print(f"registering the imagery of {city} on its first {FIRST_FRAMES} frames (pass 1)")
            for est in estimate_areas(first_rows(cfg, by_city[city], imagery, sd)):
                areas.append(_area(est, offsets, console))
    write_registration(
        out, DatasetRegistration(tuple(areas), None, FIRST_FRAMES, {"written_by": "smart dataset build"})
    )
    return replace(imagery, offset_by_city=offsets)


def _area(est: AreaEstimate, offsets: dict[str, tuple[float, float]], console: Console) -> AreaRegistration:
    if est.east_m is None or est.north_m is None:
        console.print(
            f"[yellow]{est.city}: imagery not registered[/yellow] ({est.reason}); its crops are cut as the imagery has "
            "them (set [imagery] offsets_m for it by hand if you know it)",
            highlight=False,
        )
        return AreaRegistration.from_estimate(est, (0.0, 0.0), "auto")
    o = (est.east_m, est.north_m)
    offsets.setdefault(est.city, o)  # one offset per city (a city with several imagery sources: the first)
    console.print(
        f"{est.city}: imagery sits {o[0]:+.2f} m east, {o[1]:+.2f} m north of the HD map ({est.n_frames} frames, "
        f"sharpness {est.peak_sharpness:.2f}); crops are cut registered",
        highlight=False,
    )
    return AreaRegistration.from_estimate(est, offsets[est.city], "auto")
