"""A training dataset where the frames with a one-way road are seen more often (issue 29: satellite only draws
one-way roads as two-way, and 2.6 % of world 11's training lanes are one-way; docs/experiments.md, "One-way roads").

    python -m experiments.oversample_oneway tune11 --repeat 3 --name tune11_ow3 [--out out/heldout]

writes OUT/<name>/ds: the world's shards as they are, plus one shard holding ``repeat - 1`` more copies of every
training frame that has a one-way lane (``diagnostics.oneway_precision.gt_lane_kinds``), their frame ids suffixed
``~r1``, ``~r2``, …; the training split lists them beside the originals, the validation split is the world's own, and
the registration is the world's (the copies keep their ``sat_source``, so their crops are corrected as the
originals). A row trained with ``--world <name>`` then sees those frames ``repeat`` times as often in its steps.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from smartdata.atomic import atomic_write_text

from .dataset_view import view_manifest
from .diagnostics.oneway_precision import gt_lane_kinds, resampled


def has_one_way_lane(lane_points: list) -> bool:
    lanes = [np.asarray(p, np.float64)[:, :2] for p in lane_points]
    return bool(lanes) and "one_way" in gt_lane_kinds(np.asarray([resampled(p) for p in lanes]))


def oversample(out: Path, world: str, name: str, repeat: int) -> Path:
    src, dst = out / world / "ds", out / name / "ds"
    (dst / "shards").mkdir(parents=True, exist_ok=True)
    for old in (dst / "shards").iterdir():
        old.unlink()
    manifest = json.loads((src / "manifest.json").read_text())
    splits = json.loads((src / "splits.json").read_text())
    train = set(splits["train"])
    shards, copies, extra_ids = [], [], []
    for entry in manifest["shards"]:
        path = dst / "shards" / Path(entry["path"]).name
        path.symlink_to((src / entry["path"]).resolve())
        shards.append({**entry, "path": f"shards/{path.name}"})
        table = pq.read_table(src / entry["path"])
        ids = table.column("frame_id").to_pylist()
        lanes = table.column("lane_points").to_pylist()
        rows = [i for i, (fid, pts) in enumerate(zip(ids, lanes)) if fid in train and has_one_way_lane(pts)]
        for r in range(1, repeat):
            if not rows:
                break
            copy = table.take(pa.array(rows))
            new_ids = [f"{ids[i]}~r{r}" for i in rows]
            col = copy.schema.get_field_index("frame_id")
            copy = copy.set_column(col, copy.schema.field(col), pa.array(new_ids, pa.string()))
            copies.append(copy)
            extra_ids += new_ids
    if copies:
        path = dst / "shards" / "oneway-repeats.parquet"
        pq.write_table(pa.concat_tables(copies), path, row_group_size=64)
        digest = hashlib.sha256(path.read_bytes()).hexdigest()
        entry = {"path": f"shards/{path.name}", "rows": len(extra_ids), "bytes": path.stat().st_size, "sha256": digest}
        shards.append(entry)
    frames = sum(int(s["rows"]) for s in shards)
    note = (
        f"{world} with its training frames that have a one-way lane {repeat} times (experiments/oversample_oneway.py)"
    )
    new_splits = {**splits, "train": splits["train"] + extra_ids}
    atomic_write_text(dst / "registration.json", (src / "registration.json").read_text())
    atomic_write_text(dst / "splits.json", json.dumps(new_splits) + "\n")
    atomic_write_text(dst / "manifest.json", json.dumps(view_manifest(manifest, name, shards, frames, [world], note)))
    frames_with = len(extra_ids) // (repeat - 1)
    print(
        f"{dst}: {len(splits['train'])} training frames + {len(extra_ids)} copies "
        f"of the {frames_with} with a one-way lane"
    )
    return dst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.oversample_oneway", description=__doc__.splitlines()[0])
    ap.add_argument("world", help="a world folder of OUT with ds/ and its registration.json")
    ap.add_argument("--name", required=True, help="the new dataset's folder: OUT/NAME/ds")
    ap.add_argument("--repeat", type=int, default=3, help="times each frame with a one-way lane is seen (default 3)")
    ap.add_argument("--out", type=Path, default=Path("out/heldout"))
    args = ap.parse_args(argv)
    if not (args.out / args.world / "ds" / "registration.json").is_file():
        print(f"error: no registered dataset {args.world} in {args.out}", file=sys.stderr)
        return 2
    if args.repeat < 2:
        ap.error("--repeat must be at least 2")
    oversample(args.out, args.world, args.name, args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
