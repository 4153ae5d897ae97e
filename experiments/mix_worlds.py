"""A training dataset that mixes several worlds of ``experiments.run`` (issue 29: more layouts, and both kinds of OSM,
per CPU-minute than one world gives).

    python -m experiments.mix_worlds tune11 tune12 tune13 tune14 --name tune_mix4 [--out out/heldout] [--val-every 4]

writes OUT/<name>/ds: every world's training frames as ``train``, every ``--val-every``-th of each world's validation
frames (frame-id order) as ``val`` (what ``smart calibrate`` reads: about one world's worth, so that calibration costs
what it costs on one world), one manifest, and one ``registration.json`` holding each world's own imagery offset.

Every simulated world is city ``SIM`` with the imagery source ``simulated:folder:tiles``, so their areas would share
one (city, sat_source) key and one offset, though each world draws its own (``smartdata.sim.imagery``). The shards are
therefore copied with the world's name appended to ``sat_source`` (``simulated:folder:tiles@tune12``), and each
world's registration area renamed to match: every crop is corrected by its own world's offset, exactly as when that
world is trained on alone. Nothing else in a row changes. The validation frames of the mixture are tuning worlds'
validation frames: score on the worlds themselves (``experiments.run --eval-worlds``), never on the mixture.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

from smartdata.atomic import atomic_write_text

from .dataset_view import view_manifest


class MixError(Exception):
    """Worlds that cannot be mixed; the message names the dataset."""


def _area_source(source: str, world: str) -> str:
    return f"{source}@{world}"


def mix(out: Path, worlds: list[str], name: str, val_every: int) -> Path:
    dst = out / name / "ds"
    (dst / "shards").mkdir(parents=True, exist_ok=True)
    for old in (dst / "shards").iterdir():
        old.unlink()
    shards, areas, train, val, first, seen = [], [], [], [], None, set()
    for world in worlds:
        src = out / world / "ds"
        manifest = json.loads((src / "manifest.json").read_text())
        first = first or manifest
        splits = json.loads((src / "splits.json").read_text())
        world_val = sorted(splits["val"])[::val_every]
        keep = set(splits["train"]) | set(world_val)
        if seen & keep:
            raise MixError(f"{src}: frame ids also in an earlier world (e.g. {min(seen & keep)}); mix distinct worlds")
        seen |= keep
        train += splits["train"]
        val += world_val
        for entry in manifest["shards"]:
            table = pq.read_table(src / entry["path"])
            ids = table.column("frame_id").to_pylist()
            rows = [i for i, fid in enumerate(ids) if fid in keep]
            if not rows:
                continue
            table = table.take(pa.array(rows))
            col = table.schema.get_field_index("sat_source")
            renamed = pa.array([_area_source(s, world) for s in table.column(col).to_pylist()], pa.string())
            table = table.set_column(col, table.schema.field(col), renamed)
            path = dst / "shards" / f"{world}-{Path(entry['path']).name}"
            pq.write_table(table, path, row_group_size=64)
            shards.append({"path": f"shards/{path.name}", "rows": table.num_rows, "bytes": path.stat().st_size})
        reg = json.loads((src / "registration.json").read_text())
        areas += [{**a, "sat_source": _area_source(a["sat_source"], world)} for a in reg["areas"]]
    assert first is not None
    frames = sum(s["rows"] for s in shards)
    note = "several worlds' frames, each sat_source tagged with its world (experiments/mix_worlds.py)"
    manifest = view_manifest(first, name, shards, frames, worlds, note)
    registration = {**reg, "areas": areas}
    atomic_write_text(dst / "registration.json", json.dumps(registration, indent=1) + "\n")
    atomic_write_text(dst / "splits.json", json.dumps({"train": train, "val": val, "test": []}) + "\n")
    atomic_write_text(dst / "manifest.json", json.dumps(manifest, indent=1) + "\n")
    print(f"{dst}: {len(train)} train frames, {len(val)} val frames from {', '.join(worlds)}; {len(areas)} areas")
    return dst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.mix_worlds", description=__doc__.splitlines()[0])
    ap.add_argument("worlds", nargs="+", help="world folders of OUT (each with ds/ and its registration.json)")
    ap.add_argument("--name", required=True, help="the mixture's folder: OUT/NAME/ds")
    ap.add_argument("--out", type=Path, default=Path("out/heldout"))
    ap.add_argument("--val-every", type=int, default=4, help="every k-th validation frame of each world (default 4)")
    args = ap.parse_args(argv)
    missing = [w for w in args.worlds if not (args.out / w / "ds" / "registration.json").is_file()]
    if missing:
        print(f"error: no registered dataset {', '.join(missing)} in {args.out}", file=sys.stderr)
        return 2
    try:
        mix(args.out, args.worlds, args.name, args.val_every)
    except MixError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
