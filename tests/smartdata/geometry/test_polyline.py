"""The polyline toolbox: resampling and clipping."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from smartdata.geometry.polyline import (
    clip_to_region,
    clip_to_region_with_arcs,
    cumulative_length_m,
    inside_region,
    length_m,
    resample_by_arc_length,
)
from smartdata.geometry.region import DEFAULT_REGION, EgoRegion
from smartdata.geometry.se2 import SE2


def test_resample_is_even_and_keeps_ends():
    line = np.array([[0.0, 0, 0], [10, 0, 1], [10, 10, 2]])
    out = resample_by_arc_length(line, 11)
    assert out.shape == (11, 3)
    np.testing.assert_allclose(out[0], line[0])
    np.testing.assert_allclose(out[-1], line[-1])
    steps = np.linalg.norm(np.diff(out, axis=0), axis=1)
    np.testing.assert_allclose(steps[:5], steps[0], rtol=1e-9)
    assert length_m(out) <= length_m(line) + 1e-9


def test_clip_leaving_and_reentering_gives_two_pieces():
    line = np.array([[-40.0, 0.0], [0.0, 40.0], [40.0, 0.0]])  # arc out through the left edge y=25 and back
    pieces = clip_to_region(line, DEFAULT_REGION)
    assert len(pieces) == 2
    for p in pieces:
        assert inside_region(p, DEFAULT_REGION).all()
    arcs = clip_to_region_with_arcs(line, DEFAULT_REGION)
    assert arcs[0][1] == 0.0 and arcs[1][2] == length_m(line)


def test_clip_interpolates_z():
    line = np.array([[-100.0, 0.0, 0.0], [100.0, 0.0, 20.0]])
    (piece,) = clip_to_region(line, DEFAULT_REGION)
    np.testing.assert_allclose(piece, [[-50, 0, 5], [50, 0, 15]])


def test_se2_inverse_round_trip():
    t = SE2(0.7, 3.0, -2.0)
    pts = np.random.default_rng(0).normal(size=(5, 2))
    np.testing.assert_allclose(t.inverse().transform_points(t.transform_points(pts)), pts, atol=1e-12)
    np.testing.assert_allclose(t.compose(t.inverse()).transform_points(pts), pts, atol=1e-12)


coords = st.floats(-120, 120, allow_nan=False)


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(coords, coords), min_size=2, max_size=12))
def test_clip_pieces_lie_inside_and_preserve_inside_length(vertices):
    line = np.array(vertices, dtype=float)
    region = EgoRegion()
    arcs = clip_to_region_with_arcs(line, region, min_length_m=0.0)
    total_inside = 0.0
    for piece, a, b in arcs:
        assert inside_region(piece, region, tol_m=1e-6).all()
        assert abs(length_m(piece) - (b - a)) < 1e-6
        total_inside += b - a
    # reference: sample densely along the line and measure the inside fraction
    cum = cumulative_length_m(line)
    if cum[-1] == 0:
        return
    from smartdata.geometry.polyline import interpolate_at_fractions

    fr = (np.arange(20000) + 0.5) / 20000
    inside = inside_region(interpolate_at_fractions(line, fr), region, tol_m=0).mean() * cum[-1]
    assert abs(inside - total_inside) < cum[-1] * 2e-3 + 1e-6
