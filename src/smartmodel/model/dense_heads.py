"""Dense auxiliary heads and their loss: lane heatmap, direction and offset maps (``dense_targets``), as MapTRv2
adds segmentation heads beside its vector decoder. They only train (their outputs are not part of the prediction)
and give the features they read a dense gradient from the first step:

* on the satellite branch's finest level (stride 4 of the image), when the model sees the satellite: the pixels
  must say where the lanes are;
* else on the BEV features (SD only).

    heat logits [B, 1, H, W], direction [B, 2, H, W] (unit after normalisation), offset [B, 2, H, W] metres,
    ends logits [B, 1, H, W] (lane start / end points)

Loss (``dense_loss``), with targets from ``dense_targets.rasterise_lanes`` on the same grid:

    L = BCE_pos-weighted(heat, y) + mean_band |d̂ − d|₁ + mean_band |o − o*|₁ / band_m + BCE_pos-weighted(ends, e)

With ``[model] sat_proposals`` the maps are also computed at inference: ``lane_tracing`` traces lanes in them,
which seed decoder queries (the satellite branch's own proposals).
"""

from __future__ import annotations

import torch
import torch.nn.functional as F
from torch import nn

from ..data.dense_targets import DenseTargetConfig


class DenseHeads(nn.Module):
    def __init__(self, in_channels: int, hidden: int = 64) -> None:
        super().__init__()
        self.trunk = nn.Sequential(
            nn.Conv2d(in_channels, hidden, 3, padding=1),
            nn.GroupNorm(8, hidden),
            nn.ReLU(),
            nn.Conv2d(hidden, hidden, 3, padding=1),
            nn.GroupNorm(8, hidden),
            nn.ReLU(),
        )
        self.heat = nn.Conv2d(hidden, 1, 1)
        self.direction = nn.Conv2d(hidden, 2, 1)
        self.offset = nn.Conv2d(hidden, 2, 1)
        self.ends = nn.Conv2d(hidden, 1, 1)
        assert self.heat.bias is not None and self.ends.bias is not None  # convolutions with a bias
        nn.init.constant_(self.heat.bias, -2.0)  # lanes cover a few per cent of the cells
        nn.init.constant_(self.ends.bias, -3.0)  # lane ends even fewer

    def forward(self, feats: torch.Tensor, out_hw: tuple[int, int]) -> dict:
        """``feats`` [B, C, h, w] → the three maps on the target grid ``out_hw`` (bilinear when h, w differ)."""
        if tuple(feats.shape[-2:]) != tuple(out_hw):
            feats = F.interpolate(feats, size=out_hw, mode="bilinear", align_corners=False)
        x = self.trunk(feats)
        return {
            "heat": self.heat(x),
            "direction": F.normalize(self.direction(x), dim=1),
            "offset": self.offset(x),
            "ends": self.ends(x),
        }


def dense_loss(
    pred: dict, targets: list[dict], cfg: DenseTargetConfig = DenseTargetConfig(), pos_weight: float = 10.0
) -> dict:
    """The three terms, averaged over the batch (band terms over band cells)."""
    heat_t = torch.stack([t["dense"]["heat"] for t in targets]).unsqueeze(1).to(pred["heat"])  # [B, 1, H, W]
    band = torch.stack([t["dense"]["band"] for t in targets]).unsqueeze(1).to(pred["heat"])
    dir_t = torch.stack([t["dense"]["direction"] for t in targets]).to(pred["heat"])
    off_t = torch.stack([t["dense"]["offset"] for t in targets]).to(pred["heat"])
    ends_t = torch.stack([t["dense"]["ends"] for t in targets]).unsqueeze(1).to(pred["heat"])
    weight = 1.0 + (pos_weight - 1.0) * heat_t
    heat = F.binary_cross_entropy_with_logits(pred["heat"], heat_t, weight=weight)
    ends = F.binary_cross_entropy_with_logits(pred["ends"], ends_t, weight=1.0 + (pos_weight - 1.0) * ends_t)
    n_band = band.sum().clamp(min=1.0)
    direction = ((pred["direction"] - dir_t).abs() * band).sum() / n_band
    offset = ((pred["offset"] - off_t).abs() * band).sum() / (n_band * cfg.band_m)
    return {"loss_dense_heat": heat, "loss_dense_dir": direction, "loss_dense_offset": offset, "loss_dense_ends": ends}
