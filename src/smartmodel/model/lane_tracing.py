"""Lanes traced in the dense maps: the satellite branch's own lane proposals (``[model] sat_proposals``).

The dense heads (``dense_heads``) say for every stride-4 cell of the crop how likely a centreline passes (heat),
which way it runs (direction), where it is (offset, metres) and how likely a lane starts or ends there (ends).
``trace_lanes`` turns one frame's maps into lane polylines in ego metres:

1. every cell with heat ≥ ``heat_min`` has a centreline point p = cell centre + offset and a direction;
2. from the strongest unused cell, walk forward and backward along the direction map one cell length at a time,
   snapping to the next cell's centreline point, while the heat stays ≥ ``heat_min``, the direction turns by less
   than ``acos(min_turn_cos)`` per step, and the cell is unused and inside the grid;
3. the cells whose centreline points lie within ``consume_m`` of the path are used up, so a lane is traced once and
   the lane beside it (≈ 3.5 m away) is not;
4. the path is cut where the ends map peaks (≥ ``end_min``, refined between cells by a parabola): lanes start and
   end at junction borders, and a path overshoots a lane's end by up to a cell. Every piece of at least
   ``min_length_m`` becomes a lane of ``num_points`` points resampled by arc length; its confidence is the mean
   heat along it; consecutive pieces of one path are linked (predecessor → successor).

With ``axis_walk`` (``[model] trace_axis``) step 2 follows the direction map's axis and ignores its sign, and the
whole path is then oriented by the vote of its cells (the sum of their directions along the path's tangent). The
image shows where a lane runs better than which way: on world 11's val frames 10.6 % of the lane cells of a trained
satellite-only model point backwards, and each such cell used to stop the walk (a break every few cells, or a lane
traced backwards); the vote gives the whole lane the sign most of its cells agree on.

Pure NumPy on the maps (no gradient): a few milliseconds per frame at ``smart_small``'s 62 × 31 grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from smartdata.geometry.region import DEFAULT_REGION, EgoRegion

from ..data.contracts import PROPOSAL_KEYS
from ..data.dense_targets import cell_centres
from ..data.proposal_slots import proposal_slots


@dataclass(frozen=True)
class TraceSettings:
    heat_min: float = 0.5  # a cell is on a lane above this heat
    end_min: float = 0.4  # a path is cut where the ends map peaks above this
    consume_m: float = 1.5  # cells whose centreline points lie this close to a traced path are used up
    min_length_m: float = 4.0  # shorter pieces are dropped
    min_turn_cos: float = 0.5  # the walk stops where the direction turns more than 60° in one step
    axis_walk: bool = False  # walk the map's axis (a flipped sign does not stop it), orient each path by vote


@dataclass(frozen=True)
class TracedLanes:
    points_m: np.ndarray  # [K, P, 3] ego metres (z = 0), in the direction of travel
    confidence: np.ndarray  # [K] mean heat along the lane
    topology: np.ndarray  # [K, K] 1 where lane i's end is lane j's start (consecutive pieces of one path)

    def __len__(self) -> int:
        return len(self.confidence)


def _arc_length(path_m: np.ndarray) -> np.ndarray:
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path_m, axis=0), axis=1))])


def _resample(path_m: np.ndarray, s: np.ndarray, s0: float, s1: float, num_points: int) -> np.ndarray:
    """``num_points`` points evenly spaced by arc length between ``s0`` and ``s1`` along ``path_m`` (z = 0)."""
    t = np.linspace(s0, s1, num_points)
    out = np.zeros((num_points, 3))
    out[:, 0] = np.interp(t, s, path_m[:, 0])
    out[:, 1] = np.interp(t, s, path_m[:, 1])
    return out


class _Fields:
    """One frame's maps on the grid, with the walk and the bookkeeping of used cells."""

    def __init__(
        self, heat: np.ndarray, direction: np.ndarray, offset: np.ndarray, settings: TraceSettings, region: EgoRegion
    ) -> None:
        self.h, self.w = heat.shape
        self.s, self.region = settings, region
        self.dx, self.dy = region.length_m / self.h, region.width_m / self.w
        self.step_m = max(self.dx, self.dy)
        self.points = cell_centres(self.h, self.w, region) + np.moveaxis(offset, 0, -1)  # [H, W, 2]
        d = np.moveaxis(direction, 0, -1)
        self.dirs = d / np.maximum(np.linalg.norm(d, axis=-1, keepdims=True), 1e-6)
        self.free = heat >= settings.heat_min

    def cell_of(self, p: np.ndarray) -> tuple[int, int] | None:
        r = int(np.floor((self.region.x_max_m - p[0]) / self.dx))
        c = int(np.floor((self.region.y_max_m - p[1]) / self.dy))
        return (r, c) if 0 <= r < self.h and 0 <= c < self.w else None

    def walk(self, start: tuple[int, int], sign: float) -> list[tuple[int, int]]:
        """Cells visited from ``start`` (excluded) along ``sign`` × direction, in walking order."""
        cells, seen = [], {start}
        cur = start
        p, d = self.points[start], self.dirs[start] * sign
        for _ in range(self.h + self.w):
            for reach in (1.0, 1.5):  # a step that stays in the current cell goes half a cell further
                nxt = self.cell_of(p + reach * self.step_m * d)
                if nxt != cur:
                    break
            if nxt is None or nxt == cur or nxt in seen or not self.free[nxt]:
                break
            nd = self.dirs[nxt] * sign
            if self.s.axis_walk and float(nd @ d) < 0.0:
                nd = -nd  # the axis, whichever way the map points here: the path is oriented afterwards
            q = self.points[nxt]
            if float(nd @ d) < self.s.min_turn_cos or float((q - p) @ d) <= 0.0:
                break
            cells.append(nxt)
            seen.add(nxt)
            cur, p, d = nxt, q, nd
        return cells

    def consume(self, path_m: np.ndarray) -> None:
        r = self.s.consume_m
        lo = path_m.min(axis=0) - r
        hi = path_m.max(axis=0) + r
        r0 = max(0, int((self.region.x_max_m - hi[0]) / self.dx))
        r1 = min(self.h, int((self.region.x_max_m - lo[0]) / self.dx) + 1)
        c0 = max(0, int((self.region.y_max_m - hi[1]) / self.dy))
        c1 = min(self.w, int((self.region.y_max_m - lo[1]) / self.dy) + 1)
        window = self.points[r0:r1, c0:c1]  # [h, w, 2]
        d2 = ((window[:, :, None, :] - path_m[None, None]) ** 2).sum(-1).min(axis=-1)
        self.free[r0:r1, c0:c1] &= d2 > r * r


def _direction_vote(dirs: np.ndarray, path_m: np.ndarray) -> float:
    """Σ over the path's cells of their direction along the path's tangent: > 0 when most of the path's length
    agrees that it runs the way it was walked."""
    return float((dirs * np.gradient(path_m, axis=0)).sum())


def _end_positions(e: np.ndarray, s: np.ndarray, end_min: float) -> list[float]:
    """Arc lengths where the ends map ``e`` (sampled at the path points ``s``) peaks above ``end_min``, refined
    between points by a parabola through the peak and its neighbours (the first point of a plateau counts)."""
    out = []
    n = len(e)
    for i in range(n):
        left = e[i - 1] if i else -np.inf
        right = e[i + 1] if i + 1 < n else -np.inf
        if e[i] < end_min or not (e[i] > left and e[i] >= right):
            continue
        pos = s[i]
        if 0 < i < n - 1:
            curv = e[i - 1] - 2 * e[i] + e[i + 1]
            if curv < 0:
                delta = float(np.clip(0.5 * (e[i - 1] - e[i + 1]) / curv, -0.5, 0.5))
                pos = s[i] + delta * (s[i + 1] - s[i] if delta > 0 else s[i] - s[i - 1])
        out.append(float(pos))
    return out


def trace_lanes(
    heat: np.ndarray,
    ends: np.ndarray,
    direction: np.ndarray,
    offset: np.ndarray,
    num_points: int = 11,
    settings: TraceSettings = TraceSettings(),
    region: EgoRegion = DEFAULT_REGION,
) -> TracedLanes:
    """``heat``, ``ends`` [H, W] probabilities, ``direction`` [2, H, W] unit (x, y), ``offset`` [2, H, W] metres →
    the traced lanes, strongest first."""
    f = _Fields(heat, direction, offset, settings, region)
    lanes: list[np.ndarray] = []
    conf: list[float] = []
    links: list[tuple[int, int]] = []
    for flat in np.argsort(-heat, axis=None):
        start = divmod(int(flat), f.w)
        if heat[start] < settings.heat_min:
            break
        if not f.free[start]:
            continue
        cells = f.walk(start, -1.0)[::-1] + [start] + f.walk(start, 1.0)
        rows, cols = np.array(cells).T
        path = f.points[rows, cols]
        if settings.axis_walk and len(path) > 1 and _direction_vote(f.dirs[rows, cols], path) < 0.0:
            rows, cols, path = rows[::-1], cols[::-1], path[::-1]
        f.consume(path)
        f.free[start] = False
        arc = _arc_length(path)
        cuts = [0.0] + _end_positions(ends[rows, cols], arc, settings.end_min) + [float(arc[-1])]
        prev = None
        for s0, s1 in zip(cuts[:-1], cuts[1:]):  # the pieces between lane ends (an overshoot past one is dropped)
            if s1 - s0 < settings.min_length_m:
                prev = None
                continue
            if prev is not None:
                links.append((prev, len(lanes)))
            prev = len(lanes)
            inside = (arc >= s0) & (arc <= s1)
            lanes.append(_resample(path, arc, s0, s1, num_points))
            conf.append(float(heat[rows[inside], cols[inside]].mean()) if inside.any() else settings.heat_min)
    n = len(lanes)
    topology = np.zeros((n, n), np.float32)
    for i, j in links:
        topology[i, j] = 1.0
    points = np.stack(lanes).astype(np.float32) if n else np.zeros((0, num_points, 3), np.float32)
    return TracedLanes(points, np.asarray(conf, np.float32), topology)


@torch.no_grad()
def traced_proposals(
    dense: dict,
    k: int,
    num_points: int = 11,
    settings: TraceSettings = TraceSettings(),
) -> dict:
    """The dense heads' outputs for a batch → the ``k`` most confident traced lanes per frame as decoder
    proposals: ``proposals [B, k, P, 3]`` (normalised; 0.5 where empty), ``proposal_mask [B, k]``,
    ``proposal_conf [B, k]``, ``proposal_topology [B, k, k]``, on the maps' device."""
    heat = dense["heat"].detach().float().sigmoid()[:, 0].cpu().numpy()
    ends = dense["ends"].detach().float().sigmoid()[:, 0].cpu().numpy()
    direction = dense["direction"].detach().float().cpu().numpy()
    offset = dense["offset"].detach().float().cpu().numpy()
    slots = []
    for i in range(len(heat)):
        lanes = trace_lanes(heat[i], ends[i], direction[i], offset[i], num_points, settings)
        slots.append(proposal_slots(lanes.points_m, lanes.confidence, lanes.topology, k, num_points))
    device = dense["heat"].device
    return {key: torch.stack([s[key] for s in slots]).to(device) for key in PROPOSAL_KEYS}
