"""The SD geometry field over the batch's valid polylines only equals the field over every slot, ties included."""

import torch

from smartmodel.model.positional import bev_grid_positions
from smartmodel.model.sd_field import sd_geometry, valid_polylines_first


def test_compact_field_equals_the_full_one():
    g = torch.Generator().manual_seed(3)
    b, m = 4, 64
    points = torch.rand(b, m, 11, 2, generator=g) * 2 - 1
    attrs = torch.rand(b, m, 13, generator=g)
    mask = torch.zeros(b, m, dtype=torch.bool)
    mask[0, [3, 17, 40]] = True  # scattered valid slots
    mask[1, 5] = True  # fewer valid polylines than K = 2
    mask[2, [1, 2, 9, 60]] = True
    points[2, 9] = points[2, 2].flip(0)  # a road drawn twice (both directions): a tie for the nearest
    # frame 3: no SD at all
    cells = bev_grid_positions(50, 25)
    full = sd_geometry(points, attrs, mask, cells, compact=False)
    fast = sd_geometry(points, attrs, mask, cells)
    assert full.shape == fast.shape == (b, 50 * 25, 2 * 18)
    assert torch.equal(full, fast)
    assert (full[3] == 0).all() and full[1, :, 18:].eq(0).all()  # no polyline, and no second nearest one
    pts, att, keep = valid_polylines_first(points, attrs, mask, 2)
    assert pts.shape[1] == 4 and keep.sum(1).tolist() == [3, 1, 4, 0]  # cut to the fullest frame's count
    assert torch.equal(pts[0, :3], points[0, [3, 17, 40]])  # valid ones first, in their own order
