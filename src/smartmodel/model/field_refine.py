"""Predicted lanes moved onto the dense fields' centrelines and lane ends, a prediction-time step
(``[model] field_refine``, or ``smart predict --field-refine``).

DET_l's 1 m threshold is a Fréchet distance: every point of a lane, its two ends included, must lie within 1 m of
the GT lane. The decoder regresses 11 points per lane from 100 queries and gets them to 1–2 m; the dense heads
(``dense_heads``) are supervised on every cell and their offset field points from a cell to the nearest centreline
to a few decimetres, their ends field peaks where lanes start and end. On world 11's val frames, of the GT lanes a
satellite-only model's best lane matches at 1–2 m but not at 1 m, about three in five miss on an end only.

For every predicted lane (metres, ``dense_targets`` grid convention):

1. **across**: each point p_k whose heat says it lies within ``LATERAL_REACH_M`` of a centreline
   (σ·√(−2 ln heat) ≤ reach) and whose tangent runs with the direction field's axis (|cos| ≥ ``MIN_AXIS_COS``)
   moves by the offset's component along the lane's normal: onto the centreline, without sliding along it;
2. **ends**: from each end, the ends field is sampled along the lane's end tangent over ±``END_REACH_M``; where
   it peaks above ``END_MIN`` (the peak refined between cells by a parabola) the lane is extended or trimmed to it;
3. the lane is resampled evenly by arc length between its new ends (``num_points`` points, as the evaluator's).

Ends within ``END_REACH_M`` of the crop's border, and ends that would leave a lane shorter than ``MIN_LENGTH_M``,
stay. Batched in torch on the fields the model
computed anyway (``dense_aux``); a lane away from every field (no heat, no peak) is unchanged.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from smartdata.geometry.region import DEFAULT_REGION, EgoRegion

from ..dense_targets import DenseTargetConfig
from ..point_norm import denormalise_points, normalise_points
from .field_sampling import sample_fields

LATERAL_REACH_M = 1.5
MIN_AXIS_COS = 0.8
END_REACH_M = 2.0
END_STEP_M = 0.2
END_MIN = 0.4  # as ``lane_tracing.TraceSettings.end_min``
MIN_LENGTH_M = 2.0


def _tangents(pts: torch.Tensor) -> torch.Tensor:
    """[..., P, 2] → unit tangents per point (central differences, one-sided at the ends)."""
    d = torch.cat(
        [
            pts[..., 1:2, :] - pts[..., 0:1, :],
            pts[..., 2:, :] - pts[..., :-2, :],
            pts[..., -1:, :] - pts[..., -2:-1, :],
        ],
        dim=-2,
    )
    return F.normalize(d, dim=-1)


def _move_across(pts: torch.Tensor, dense: dict, cfg: DenseTargetConfig, region: EgoRegion) -> torch.Tensor:
    f = sample_fields(pts, dense, cfg, region)
    t = _tangents(pts)
    normal = torch.stack([-t[..., 1], t[..., 0]], dim=-1)
    ok = (f["heat_m"] <= LATERAL_REACH_M) & ((t * f["direction"]).sum(-1).abs() >= MIN_AXIS_COS)
    shift = (f["offset"] * normal).sum(-1, keepdim=True) * normal
    return pts + shift * ok[..., None]


def _end_shift_m(end: torch.Tensor, tangent: torch.Tensor, dense: dict, region: EgoRegion) -> torch.Tensor:
    """How far along ``tangent`` (metres, signed) from ``end`` [B, Q, 2] the ends field peaks above ``END_MIN``
    within ±``END_REACH_M`` (0 where it does not). A bilinear field peaks on a cell centre, so the best probe is
    refined by a parabola through it and the field one cell length either side of it."""
    s = torch.arange(-END_REACH_M, END_REACH_M + 1e-6, END_STEP_M, device=end.device)  # [S]

    def ends_at(offsets_m: torch.Tensor) -> torch.Tensor:  # offsets [B, Q, S'] along the tangent → probabilities
        probe = end[..., None, :] + offsets_m[..., None] * tangent[..., None, :]
        inside = (
            (probe[..., 0] >= region.x_min_m)
            & (probe[..., 0] <= region.x_max_m)
            & (probe[..., 1] >= region.y_min_m)
            & (probe[..., 1] <= region.y_max_m)
        )  # the field does not go on past the crop (grid_sample would repeat its border)
        return sample_fields(probe, dense, region=region, only=("ends",))["ends"].sigmoid() * inside

    best, idx = ends_at(s.expand(*end.shape[:-1], -1)).max(dim=-1)
    s_best = s[idx]
    cell_m = region.length_m / dense["ends"].shape[-2]
    f = ends_at(torch.stack([s_best - cell_m, s_best, s_best + cell_m], dim=-1))
    curv = f[..., 0] - 2 * f[..., 1] + f[..., 2]
    vertex = torch.where(curv < -1e-6, 0.5 * (f[..., 0] - f[..., 2]) / curv.clamp(max=-1e-6), torch.zeros_like(curv))
    s_peak = s_best + vertex.clamp(-0.5, 0.5) * cell_m
    x, y = end[..., 0], end[..., 1]
    to_border_m = torch.stack([region.x_max_m - x, x - region.x_min_m, region.y_max_m - y, y - region.y_min_m]).amin(0)
    move = (best >= END_MIN) & (to_border_m > END_REACH_M)  # ends at the border: GT lanes are clipped there, the
    # ends field peaks on the last cell's centre half a cell inside (``border_snap`` carries such ends out instead)
    return torch.where(move, s_peak.clamp(-END_REACH_M, END_REACH_M), torch.zeros_like(best))


def _resample(pts: torch.Tensor, s_start: torch.Tensor, s_end: torch.Tensor, num_points: int) -> torch.Tensor:
    """``pts`` [B, Q, P, C] extended on both sides along its end segments, sampled at ``num_points`` evenly spaced
    arc lengths from ``s_start`` (0: its first point; < 0: before it) to L + ``s_end``."""
    seg = (pts[..., 1:, :2] - pts[..., :-1, :2]).norm(dim=-1)
    arc = torch.cat([torch.zeros_like(seg[..., :1]), seg.cumsum(-1)], dim=-1)  # [B, Q, P]
    length = arc[..., -1:]
    head = pts[..., 0, :] - END_REACH_M * F.normalize(pts[..., 1, :] - pts[..., 0, :], dim=-1)
    tail = pts[..., -1, :] + END_REACH_M * F.normalize(pts[..., -1, :] - pts[..., -2, :], dim=-1)
    ext = torch.cat([head[..., None, :], pts, tail[..., None, :]], dim=-2)  # [B, Q, P + 2, C]
    ext_arc = torch.cat([arc[..., :1] - END_REACH_M, arc, length + END_REACH_M], dim=-1)
    w = torch.linspace(0, 1, num_points, device=pts.device)
    target = s_start[..., None] + w * (length + s_end[..., None] - s_start[..., None])  # [B, Q, num_points]
    hi = torch.searchsorted(ext_arc.contiguous(), target.contiguous()).clamp(1, ext_arc.shape[-1] - 1)
    lo = hi - 1
    a0, a1 = ext_arc.gather(-1, lo), ext_arc.gather(-1, hi)
    frac = ((target - a0) / (a1 - a0).clamp(min=1e-6)).clamp(0, 1)[..., None]
    c = pts.shape[-1]
    p0 = ext.gather(-2, lo[..., None].expand(*lo.shape, c))
    p1 = ext.gather(-2, hi[..., None].expand(*hi.shape, c))
    return p0 + frac * (p1 - p0)


def refine_lanes(
    points01: torch.Tensor,
    dense: dict,
    cfg: DenseTargetConfig = DenseTargetConfig(),
    region: EgoRegion = DEFAULT_REGION,
) -> torch.Tensor:
    """``points01`` [B, Q, P, 3] normalised lanes → the same lanes moved onto the fields (normalised)."""
    pts = denormalise_points(points01.float())  # [B, Q, P, 3] metres
    xy = _move_across(pts[..., :2], dense, cfg, region)
    moved = torch.cat([xy, pts[..., 2:]], dim=-1)
    t_start = F.normalize(xy[..., 1, :] - xy[..., 0, :], dim=-1)
    t_end = F.normalize(xy[..., -1, :] - xy[..., -2, :], dim=-1)
    s_start = _end_shift_m(xy[..., 0, :], t_start, dense, region)  # > 0: the peak lies inside (trim)
    s_end = _end_shift_m(xy[..., -1, :], t_end, dense, region)  # > 0: beyond the end (extend)
    length = (xy[..., 1:, :] - xy[..., :-1, :]).norm(dim=-1).sum(-1)
    keep = (length + s_end - s_start) >= MIN_LENGTH_M
    s_start, s_end = s_start * keep, s_end * keep
    out = _resample(moved, s_start, s_end, points01.shape[-2])
    return normalise_points(out).to(points01.dtype)
