"""The compact binary form of lane sets: one uncompressed ``.npz`` (NumPy arrays, no pickle), read in a blink.

Arrays (F frames, L lanes in all, frame after frame, lanes in list order):

| name | dtype, shape | meaning |
| --- | --- | --- |
| ``format`` | str, () | ``"smart-lanes-npz-v1"`` |
| ``frame_keys`` | str, [F] | frame keys |
| ``lane_counts`` | int64, [F] | N_f lanes per frame |
| ``point_counts`` | int64, [L] | points per lane (11 for OpenLane-V2 lanes) |
| ``points`` | float32, [Σ point_counts, 3] | ego frame, metres |
| ``topology`` | float32 / float64 (scores) or int8 (GT), [Σ N_f²] | each frame's ``[N_f, N_f]`` matrix, row-major |
| ``confidence`` | float64, [L] | prediction scores; absent for ground truth |
| ``meta_json`` | str, [F] | optional: per-frame JSON objects (``{"city": "ATX"}``) for ``--by city`` |

Points are the evaluator's float32 and confidences stay float64, so both read back exactly. Topology scores are
stored as float32 (the model's precision, and the official submission's): a float64 score comes back rounded to
float32, which keeps the order of scores rounded to 4 decimals (what ``smart predict`` writes in JSON) and their ties.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import zipfile
from pathlib import Path

import numpy as np

from smartdata.atomic import CloseOrAbort

from ..errors import EvaluationInputError
from .frame_data import LaneSet

NPZ_FORMAT = "smart-lanes-npz-v1"


class NpzLaneWriter(CloseOrAbort):
    """Writes the ``.npz`` frame by frame with bounded memory: each array is streamed to a temporary file beside the
    target, and ``close()`` assembles them into the archive (atomically: temporary name, then rename)."""

    def __init__(self, path: str | Path, is_gt: bool) -> None:
        self.path, self.is_gt = Path(path), is_gt
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._dir = Path(tempfile.mkdtemp(prefix=f".tmp-{self.path.name}.", dir=self.path.parent))
        self._columns = {
            name: _Column(self._dir / name, dtype, tail) for name, (dtype, tail) in _columns(is_gt).items()
        }
        self._keys: list[str] = []
        self._meta: list[str] = []

    @property
    def count(self) -> int:
        return len(self._keys)

    def write(self, frame_key: str, lanes: LaneSet) -> None:
        if (lanes.confidence is None) != self.is_gt:
            kind = "ground truth (no confidences)" if self.is_gt else "predictions (with confidences)"
            raise EvaluationInputError(f"{self.path}: frame {frame_key!r} is not {kind} like the file")
        pts = lanes.points
        c = self._columns
        c["lane_counts"].append(np.array([len(lanes)]))
        if isinstance(pts, np.ndarray):
            c["point_counts"].append(np.full(len(pts), pts.shape[1]))
            c["points"].append(pts.reshape(-1, 3))
        else:
            c["point_counts"].append(np.array([len(p) for p in pts]))
            for p in pts:
                c["points"].append(p)
        c["topology"].append(lanes.topology_lclc.reshape(-1))
        if lanes.confidence is not None:  # not self.is_gt (checked above)
            c["confidence"].append(lanes.confidence)
        self._keys.append(frame_key)
        self._meta.append(json.dumps(lanes.meta or {}))

    def close(self) -> None:
        tmp = self._dir / "archive.npz"
        with zipfile.ZipFile(tmp, "w", compression=zipfile.ZIP_STORED, allowZip64=True) as zf:
            _put(zf, "format", np.array(NPZ_FORMAT))
            _put(zf, "frame_keys", np.array(self._keys, dtype=str))
            if any(m != "{}" for m in self._meta):
                _put(zf, "meta_json", np.array(self._meta, dtype=str))
            for name, col in self._columns.items():
                col.copy_into(zf, name)
        with open(tmp, "rb") as fh:
            os.fsync(fh.fileno())
        os.replace(tmp, self.path)
        shutil.rmtree(self._dir, ignore_errors=True)

    def abort(self) -> None:
        for col in self._columns.values():
            col.fh.close()
        shutil.rmtree(self._dir, ignore_errors=True)


def _columns(is_gt: bool) -> dict[str, tuple[np.dtype, tuple[int, ...]]]:
    cols = {
        "lane_counts": (np.int64, ()),
        "point_counts": (np.int64, ()),
        "points": (np.float32, (3,)),
        "topology": (np.int8 if is_gt else np.float32, ()),
    }
    if not is_gt:
        cols["confidence"] = (np.float64, ())
    return {k: (np.dtype(d), t) for k, (d, t) in cols.items()}


class _Column:
    """One array of the archive, appended to a raw temporary file."""

    def __init__(self, path: Path, dtype: np.dtype, tail: tuple[int, ...]) -> None:
        self.fh, self.dtype, self.tail, self.rows = open(path, "w+b"), dtype, tail, 0

    def append(self, values: np.ndarray) -> None:
        v = np.ascontiguousarray(values, dtype=self.dtype)
        self.fh.write(v.tobytes())
        self.rows += len(v)

    def copy_into(self, zf: zipfile.ZipFile, name: str) -> None:
        header = {
            "descr": np.lib.format.dtype_to_descr(self.dtype),
            "fortran_order": False,
            "shape": (self.rows, *self.tail),
        }
        self.fh.flush()
        self.fh.seek(0)
        with zf.open(f"{name}.npy", "w", force_zip64=True) as out:
            np.lib.format.write_array_header_2_0(out, header)
            shutil.copyfileobj(self.fh, out, 1 << 22)
        self.fh.close()


def _put(zf: zipfile.ZipFile, name: str, array: np.ndarray) -> None:
    with zf.open(f"{name}.npy", "w", force_zip64=True) as out:
        np.lib.format.write_array(out, array, allow_pickle=False)


def read_lanes_npz(path: str | Path, is_gt: bool) -> dict[str, LaneSet]:
    p = Path(path)
    try:
        with np.load(p, allow_pickle=False) as z:
            arrays = {k: z[k] for k in z.files}
    except (OSError, ValueError, EOFError) as exc:
        raise EvaluationInputError(f"{p}: cannot read as .npz ({type(exc).__name__}: {exc})") from None
    fmt = str(arrays.get("format", ""))
    if fmt != NPZ_FORMAT:
        raise EvaluationInputError(
            f"{p}: not a lane-set file (format {fmt!r}, need {NPZ_FORMAT!r}); "
            "write it with smartmodel.evaluation.write.write_predictions"
        )
    if not is_gt and "confidence" not in arrays:
        raise EvaluationInputError(f"{p}: has no 'confidence' array: these are ground-truth lanes, not predictions")
    keys, lane_counts, point_counts = arrays["frame_keys"], arrays["lane_counts"], arrays["point_counts"]
    points, topology = arrays["points"], arrays["topology"]
    conf = None if is_gt else arrays["confidence"]
    meta = arrays.get("meta_json")
    if (
        len(point_counts) != lane_counts.sum()
        or len(points) != point_counts.sum()
        or len(topology) != (lane_counts**2).sum()
        or (conf is not None and len(conf) != len(point_counts))
    ):
        raise EvaluationInputError(f"{p}: array lengths disagree with lane_counts / point_counts (truncated file?)")
    lane_start = np.concatenate([[0], np.cumsum(lane_counts)])
    point_start = np.concatenate([[0], np.cumsum(point_counts)])
    topo_start = np.concatenate([[0], np.cumsum(lane_counts**2)])
    out: dict[str, LaneSet] = {}
    for f, key in enumerate(keys.tolist()):
        l0, l1 = lane_start[f], lane_start[f + 1]
        n = int(l1 - l0)
        counts = point_counts[l0:l1]
        pts = points[point_start[l0] : point_start[l1]]
        if n and np.all(counts == counts[0]):
            lanes = pts.reshape(n, int(counts[0]), 3)
        else:
            lanes = np.split(pts, np.cumsum(counts)[:-1]) if n else np.zeros((0, 11, 3), np.float32)
        topo = topology[topo_start[f] : topo_start[f + 1]].reshape(n, n)
        frame_meta = json.loads(str(meta[f])) if meta is not None else {}
        try:
            out[key] = LaneSet.from_arrays(key, lanes, topo, None if conf is None else conf[l0:l1], frame_meta)
        except EvaluationInputError as exc:
            raise EvaluationInputError(f"{p}: {exc}") from None
    return out
