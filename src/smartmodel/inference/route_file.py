"""The route-prior file: one file per route, read one pose at a time (NumPy only, no torch).

Layout (all integers little-endian)::

    0        b"SMARTRP1"                          magic and format version 1
    8        record 0, record 1, …                 one per precomputed pose, back to back
    T        pose table                            a NumPy structured array, N rows (``POSE_DTYPE``)
    F        footer                                UTF-8 JSON: route, local frame, grid, feature coding, model, sources
    end−24   uint64 F, uint64 footer bytes, b"SMARTRP1"

A reader reads the last 24 bytes, the footer and the pose table (≈ 90 bytes a pose), then any one record by its
offset (``os.pread``): never the whole file. A record has two sections, each raw or zlib-compressed
(``footer.compression``), so that the lane graph can be read without the features:

* lanes: ``points float32 [N, P, 3]`` (metres, the pose's ego frame), ``confidence float32 [N]`` (σ of the lane
  logit), ``topology float16 [N, N]`` (σ(logit − logit(t)), t the run's calibrated threshold): the evaluator's
  form (``LaneSet.from_arrays``), lanes by descending confidence, as ``smart predict`` writes them;
* features: the BEV prior ``[D, H, W]`` (H along x, row 0 = front; W along y, column 0 = left), optionally
  average-pooled by ``feature_stride``; ``int8``: ``scale float32 [D]`` then codes ``int8 [D, H, W]`` with
  feature ≈ code · scale[d] (symmetric, per pose and channel: scale = max |f| / 127); ``float16``: the values.

The file is written to a temporary beside the target and renamed when complete (``smartdata.atomic``).
"""

from __future__ import annotations

import json
import os
import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from smartdata.atomic import default_file_mode, make_temp

from ..errors import DataError

MAGIC = b"SMARTRP1"
FORMAT = "smart-route-priors"
VERSION = 1
TRAILER = struct.Struct("<QQ8s")
FEATURE_DTYPES = ("int8", "float16")
COMPRESSIONS = ("zlib", "none")
POSE_DTYPE = np.dtype(
    [
        ("pose_index", "<u4"),  # k of the sampled pose (frame id <route_id>_<k:05d>); skipped poses leave gaps
        ("s_m", "<f8"),  # arc length along the route
        ("lat_deg", "<f8"),
        ("lon_deg", "<f8"),
        ("heading_enu_rad", "<f8"),
        ("x_m", "<f8"),  # the route's local frame (footer.local_frame)
        ("y_m", "<f8"),
        ("heading_local_rad", "<f8"),
        ("lateral_offset_m", "<f4"),
        ("n_lanes", "<u4"),
        ("lanes_offset", "<u8"),
        ("lanes_nbytes", "<u4"),
        ("features_offset", "<u8"),
        ("features_nbytes", "<u4"),
    ]
)


@dataclass(frozen=True)
class PoseRecord:
    """One precomputed pose as stored (the pose's own ego frame)."""

    lane_points: np.ndarray  # [N, P, 3] float32
    lane_confidence: np.ndarray  # [N] float32
    topology: np.ndarray  # [N, N] float16
    features: np.ndarray | None  # [D, h, w]: int8 codes or float16 values (None: not read)
    scale: np.ndarray | None  # [D] float32 (int8 only)

    def features_f32(self) -> np.ndarray:
        """The stored features as float32 ``[D, h, w]`` (codes · scale)."""
        if self.features is None:
            raise ValueError("the record was read without its features")
        f = self.features.astype(np.float32)
        return f * self.scale[:, None, None] if self.scale is not None else f


def encode_features(features: np.ndarray, dtype: str, stride: int = 1) -> bytes:
    """``[D, H, W]`` float → the features section (before compression)."""
    f = np.asarray(features, np.float32)
    if stride > 1:
        d, h, w = f.shape
        if h % stride or w % stride:
            raise ValueError(f"feature_stride {stride} does not divide the BEV grid {h} × {w}")
        f = f.reshape(d, h // stride, stride, w // stride, stride).mean(axis=(2, 4))
    if dtype == "float16":
        return np.ascontiguousarray(f.astype("<f2")).tobytes()
    peak = np.abs(f).reshape(len(f), -1).max(axis=1)
    scale = np.where(peak > 0, peak / 127.0, 1.0).astype("<f4")
    codes = np.clip(np.rint(f / scale[:, None, None]), -127, 127).astype(np.int8)
    return scale.tobytes() + codes.tobytes()


def encode_lanes(points: np.ndarray, confidence: np.ndarray, topology: np.ndarray) -> bytes:
    p = np.ascontiguousarray(points, "<f4")
    return (
        p.tobytes()
        + np.ascontiguousarray(confidence, "<f4").tobytes()
        + np.ascontiguousarray(topology, "<f2").tobytes()
    )


class RouteFileWriter:
    """Streams records into a temporary file; ``close(footer)`` appends the pose table and footer and publishes."""

    def __init__(self, path: str | Path, feature_dtype: str = "int8", compression: str = "zlib", stride: int = 1):
        if feature_dtype not in FEATURE_DTYPES:
            raise ValueError(f"feature dtype must be one of {FEATURE_DTYPES}, got {feature_dtype!r}")
        if compression not in COMPRESSIONS:
            raise ValueError(f"compression must be one of {COMPRESSIONS}, got {compression!r}")
        self.path = Path(path)
        self.feature_dtype, self.compression, self.stride = feature_dtype, compression, stride
        fd, self._tmp = make_temp(self.path)
        self._fh = os.fdopen(fd, "wb")
        self._fh.write(MAGIC)
        self._poses: list[tuple] = []
        self._shape: tuple[int, ...] | None = None  # stored features [D, h, w]
        self._points_per_lane = 11

    def _section(self, raw: bytes) -> tuple[int, int]:
        data = zlib.compress(raw, 6) if self.compression == "zlib" else raw
        offset = self._fh.tell()
        self._fh.write(data)
        return offset, len(data)

    def add(
        self, pose: dict, points: np.ndarray, confidence: np.ndarray, topology: np.ndarray, features: np.ndarray
    ) -> None:
        """One pose (``pose``: the ``POSE_DTYPE`` fields but the offsets), its lane graph and its ``[D, H, W]``."""
        lo, ln = self._section(encode_lanes(points, confidence, topology))
        d, h, w = np.shape(features)
        self._shape = (d, h // self.stride, w // self.stride)
        self._points_per_lane = int(np.shape(points)[1]) if len(points) else self._points_per_lane
        fo, fn = self._section(encode_features(features, self.feature_dtype, self.stride))
        row = {**pose, "n_lanes": len(points), "lanes_offset": lo, "lanes_nbytes": ln}
        row.update(features_offset=fo, features_nbytes=fn)
        names = POSE_DTYPE.names or ()  # never None for a structured dtype
        self._poses.append(tuple(row[name] for name in names))

    def close(self, footer: dict) -> int:
        """Publish the file; returns its size in bytes."""
        try:
            table = np.array(self._poses, dtype=POSE_DTYPE)
            t_off = self._fh.tell()
            self._fh.write(table.tobytes())
            footer = {
                "format": FORMAT,
                "version": VERSION,
                **footer,
                "features": {
                    **footer.get("features", {}),
                    "dtype": self.feature_dtype,
                    "stride": self.stride,
                    "shape": list(self._shape or (0, 0, 0)),
                },
                "lanes": {**footer.get("lanes", {}), "points_per_lane": self._points_per_lane},
                "compression": self.compression,
                "pose_table": {"offset": t_off, "rows": len(table), "dtype": POSE_DTYPE.descr},
            }
            data = json.dumps(footer, separators=(",", ":")).encode()
            f_off = self._fh.tell()
            self._fh.write(data)
            self._fh.write(TRAILER.pack(f_off, len(data), MAGIC))
            self._fh.flush()
            os.fsync(self._fh.fileno())
            size = self._fh.tell()
            self._fh.close()
            os.chmod(self._tmp, default_file_mode())
            os.replace(self._tmp, self.path)
            return size
        except BaseException:
            self.abort()
            raise

    def abort(self) -> None:
        if not self._fh.closed:
            self._fh.close()
        Path(self._tmp).unlink(missing_ok=True)


class RouteFile:
    """An open route-prior file: footer and pose table in memory, records read one at a time."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._fd = os.open(self.path, os.O_RDONLY)
        except OSError as exc:
            raise DataError(f"{self.path}: cannot open the route-prior file ({exc.strerror}); "
                            "write one with `smart priors route`") from None  # fmt: skip
        try:
            self.size = os.fstat(self._fd).st_size
            if self.size < len(MAGIC) + TRAILER.size or os.pread(self._fd, 8, 0) != MAGIC:
                raise DataError(f"{self.path}: not a route-prior file (no {MAGIC.decode()} header)")
            f_off, f_len, magic = TRAILER.unpack(os.pread(self._fd, TRAILER.size, self.size - TRAILER.size))
            if magic != MAGIC or f_off + f_len > self.size - TRAILER.size:
                raise DataError(f"{self.path}: truncated route-prior file (no trailer); write it again")
            try:
                self.footer = json.loads(os.pread(self._fd, f_len, f_off))
            except ValueError:
                raise DataError(f"{self.path}: the footer is not JSON; write the file again") from None
            if self.footer.get("format") != FORMAT or self.footer.get("version") != VERSION:
                raise DataError(f"{self.path}: format {self.footer.get('format')!r} version "
                                f"{self.footer.get('version')!r}, this reader reads {FORMAT} {VERSION}")  # fmt: skip
            t = self.footer["pose_table"]
            raw = os.pread(self._fd, t["rows"] * POSE_DTYPE.itemsize, t["offset"])
            self.poses = np.frombuffer(raw, dtype=POSE_DTYPE, count=t["rows"])
        except BaseException:
            os.close(self._fd)
            raise
        feats = self.footer["features"]
        self.feature_dtype: str = feats["dtype"]
        self.feature_shape: tuple[int, int, int] = tuple(feats["shape"])  # stored [D, h, w]
        self.points_per_lane: int = self.footer["lanes"]["points_per_lane"]
        self._zlib = self.footer["compression"] == "zlib"

    def __len__(self) -> int:
        return len(self.poses)

    def close(self) -> None:
        if self._fd >= 0:
            os.close(self._fd)
            self._fd = -1

    def __enter__(self) -> "RouteFile":
        return self

    def __exit__(self, *_: object) -> None:
        self.close()

    def _read(self, offset: int, nbytes: int) -> bytes:
        data = os.pread(self._fd, int(nbytes), int(offset))
        return zlib.decompress(data) if self._zlib else data

    def frame_id(self, i: int) -> str:
        return f"{self.footer['route']['route_id']}_{int(self.poses[i]['pose_index']):05d}"

    def record(self, i: int, features: bool = True) -> PoseRecord:
        """Record ``i`` (row of the pose table); ``features=False`` reads only the lane graph."""
        row = self.poses[i]
        n, p = int(row["n_lanes"]), self.points_per_lane
        lanes = self._read(row["lanes_offset"], row["lanes_nbytes"])
        a, b = n * p * 3 * 4, n * 4
        points = np.frombuffer(lanes, "<f4", n * p * 3).reshape(n, p, 3)
        conf = np.frombuffer(lanes, "<f4", n, offset=a)
        topo = np.frombuffer(lanes, "<f2", n * n, offset=a + b).reshape(n, n)
        codes = scale = None
        if features:
            raw = self._read(row["features_offset"], row["features_nbytes"])
            d = self.feature_shape[0]
            if self.feature_dtype == "int8":
                scale = np.frombuffer(raw, "<f4", d)
                codes = np.frombuffer(raw, np.int8, offset=4 * d).reshape(self.feature_shape)
            else:
                codes = np.frombuffer(raw, "<f2").reshape(self.feature_shape)
        return PoseRecord(points, conf, topo, codes, scale)
