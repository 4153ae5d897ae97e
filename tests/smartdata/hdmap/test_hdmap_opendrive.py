"""OpenDRIVE: reference-line geometry against closed forms, lane offsets and widths, links, georeference."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pyproj import Transformer
from scipy.integrate import quad

from smartdata.hdmap.errors import HDMapError
from smartdata.hdmap.opendrive import read_opendrive
from smartdata.hdmap.opendrive_geometry import PlanGeometry, Poly3, piecewise_poly3
from tests.hdmap_fixtures import opendrive_fixture as fx


@pytest.fixture(scope="module")
def od(tmp_path_factory):
    m = read_opendrive(fx.write_opendrive(tmp_path_factory.mktemp("od") / "fixture.xodr"))
    by_native = {v: m.hd_map.lane_segments[k] for k, v in m.native_ids.items()}
    return m, by_native


def _heading_integral(theta, ds):
    return (
        np.array([quad(lambda s: math.cos(theta(s)), 0, d)[0] for d in ds]),
        np.array([quad(lambda s: math.sin(theta(s)), 0, d)[0] for d in ds]),
    )


def test_spiral_matches_numerical_integration_and_curvature_is_linear():
    g = PlanGeometry(0.0, 3.0, -2.0, 0.4, 60.0, "spiral", (-0.02, 0.05))
    ds = np.linspace(0.0, 60.0, 13)
    x, y, h = g.evaluate(ds)
    c = 0.07 / 60.0
    ix, iy = _heading_integral(lambda s: 0.4 - 0.02 * s + 0.5 * c * s * s, ds)
    assert np.allclose(x, 3.0 + ix, atol=1e-9) and np.allclose(y, -2.0 + iy, atol=1e-9)
    fine = np.linspace(0.0, 60.0, 601)
    xf, yf, _ = g.evaluate(fine)
    p0, p1, p2 = (np.stack([xf, yf], 1)[k : len(fine) - 2 + k] for k in range(3))
    cross = (p1 - p0)[:, 0] * (p2 - p0)[:, 1] - (p1 - p0)[:, 1] * (p2 - p0)[:, 0]
    norm = lambda v: np.linalg.norm(v, axis=1)  # noqa: E731
    menger = 2 * cross / (norm(p1 - p0) * norm(p2 - p1) * norm(p2 - p0))
    assert np.allclose(menger, -0.02 + c * fine[1:-1], atol=1e-6)  # curvature (from the points) linear in s


def test_arc_line_and_piecewise_polynomials():
    x, y, h = PlanGeometry(0, 1.0, 2.0, math.pi / 2, 10.0, "arc", (-0.1,)).evaluate(np.array([0.0, 5.0, 10.0]))
    centre = np.array([1.0 + 10.0, 2.0])  # turning right from heading north: centre 10 m to the east
    assert np.allclose(np.hypot(x - centre[0], y - centre[1]), 10.0) and h[-1] == pytest.approx(math.pi / 2 - 1.0)
    recs = [Poly3(0.0, 1.0, 0.5), Poly3(10.0, 2.0, 0.0, 0.1)]
    assert np.allclose(piecewise_poly3(recs, np.array([0.0, 4.0, 10.0, 12.0])), [1.0, 3.0, 2.0, 2.4])


def test_line_and_arc_lanes_at_r_plus_minus_offset(od):
    _, lanes = od
    right_line, right_arc = lanes["1_0_-1"], lanes["1_1_-1"]
    assert np.allclose(right_line.centerline()[:, 1], -fx.W_RIGHT_M / 2)
    c = right_arc.centerline_given
    r = np.hypot(c[:, 0] - 50.0, c[:, 1] - fx.R_M)
    assert np.allclose(r, fx.R_M + fx.W_RIGHT_M / 2, atol=1e-9)  # right of a left turn: outside
    left_arc = lanes["1_1_1"].centerline_given
    assert np.allclose(np.hypot(left_arc[:, 0] - 50.0, left_arc[:, 1] - fx.R_M), fx.R_M - fx.W_LEFT_M / 2, atol=1e-9)
    outer = lanes["1_1_1"].right_boundary
    assert np.allclose(np.hypot(outer[:, 0] - 50.0, outer[:, 1] - fx.R_M), fx.R_M - fx.W_LEFT_M, atol=1e-9)
    # elevation z = z0 + dz·s, s along the reference line (s = 50 + arc angle · R)
    s = 50.0 + np.arctan2(c[:, 0] - 50.0, fx.R_M - c[:, 1]) * fx.R_M
    assert np.allclose(c[:, 2], fx.Z0_M + fx.DZ * s, atol=1e-9)
    assert np.allclose(right_arc.centerline()[:, 2], fx.Z0_M + fx.DZ * s, atol=1e-6)


def test_lane_direction_by_side(od):
    _, lanes = od
    assert lanes["1_0_-1"].centerline()[-1, 0] > lanes["1_0_-1"].centerline()[0, 0]  # right lane along s
    assert lanes["1_0_1"].centerline()[-1, 0] < lanes["1_0_1"].centerline()[0, 0]  # left lane against s
    assert np.allclose(lanes["1_0_1"].left_boundary[:, 1], 0.0)  # its left (in travel) is the centre line


def test_spiral_lane_is_the_reference_line_offset(od):
    _, lanes = od
    c = lanes["2_0_-1"].centerline_given
    s = np.linspace(0.0, fx.SPIRAL_M, len(c))
    theta = lambda t: fx.K0 * t + 0.5 * (fx.K1 - fx.K0) / fx.SPIRAL_M * t * t  # noqa: E731
    ix, iy = _heading_integral(theta, s)
    h = theta(s)
    t = -fx.W_RIGHT_M / 2
    assert np.allclose(c[:, 0], ix - t * np.sin(h), atol=1e-9)
    assert np.allclose(c[:, 1], -100.0 + iy + t * np.cos(h), atol=1e-9)


def test_width_polynomial_and_lane_offset(od):
    _, lanes = od
    ln = lanes["3_0_-1"]
    c, right = ln.centerline_given, ln.right_boundary
    a, b, cc, d = fx.WIDTH_POLY
    w = a + b * c[:, 0] + cc * c[:, 0] ** 2 + d * c[:, 0] ** 3
    assert np.allclose(c[:, 1] + 200.0, fx.OFFSET_M - w / 2, atol=1e-12)
    assert np.allclose(right[:, 1] + 200.0, fx.OFFSET_M - w, atol=1e-12)
    assert np.allclose(ln.left_boundary[:, 1] + 200.0, fx.OFFSET_M)


def test_poly3_and_param_poly3_reference_lines(od):
    _, lanes = od
    inner = lanes["4_0_-1"].left_boundary  # the lane's inner border is the reference line
    u, v = inner[:, 0], inner[:, 1] + 300.0
    a, b, c, d = fx.POLY3
    assert np.allclose(v, a + b * u + c * u**2 + d * u**3, atol=1e-9)
    assert u[-1] == pytest.approx(fx.POLY3_U_M, abs=1e-3)  # the arc length reaches the end of the curve
    for road, y0 in (("5", -400.0), ("9", -500.0)):
        ref = lanes[f"{road}_0_-1"].left_boundary
        p = ref[:, 0] / fx.PP_U
        assert np.allclose(ref[:, 1] - y0, fx.PP_V * p**2, atol=1e-9), road
        assert ref[-1, 0] == pytest.approx(fx.PP_U, abs=1e-3)
        seg = np.linalg.norm(np.diff(ref[:, :2], axis=0), axis=1)
        assert np.allclose(seg, seg.mean(), rtol=2e-3), road  # evenly spaced in arc length, not in p


def test_links_across_sections_and_through_a_junction(od):
    m, lanes = od
    ids = {v: k for k, v in m.native_ids.items()}
    succ = lambda n: {m.native_ids[s] for s in lanes[n].successors}  # noqa: E731
    assert succ("1_0_-1") == {"1_1_-1"} and succ("1_1_1") == {"1_0_1"}
    assert succ("6_0_-1") == {"7_0_-1"} and succ("7_0_-1") == {"8_0_1"}  # contactPoint end on road 8
    assert succ("8_0_-1") == {"7_0_1"} and succ("7_0_1") == {"6_0_1"}
    assert lanes["7_0_1"].is_intersection and not lanes["6_0_1"].is_intersection
    assert ids["6_0_-1"] in lanes["7_0_-1"].predecessors
    assert "1_0_-2" not in ids  # a sidewalk is no lane
    for a, ls in m.hd_map.lane_segments.items():  # every link joins an end to a start
        for s in ls.successors:
            assert np.linalg.norm(ls.centerline()[-1, :2] - m.hd_map.lane_segments[s].centerline()[0, :2]) < 1e-6


def test_georeference_and_offset(tmp_path):
    m = read_opendrive(fx.write_opendrive(tmp_path / "off.xodr", offset=(1000.0, 2000.0, 0.5)))
    lat, lon = m.georef.local_to_wgs84(10.0, 0.0)
    x, y = 1000.0 + 10.0 * math.cos(0.5), 2000.0 + 10.0 * math.sin(0.5)
    lon2, lat2 = Transformer.from_crs(fx.GEO_REFERENCE, "EPSG:4326", always_xy=True).transform(x, y)
    assert (float(lat), float(lon)) == pytest.approx((lat2, lon2), abs=1e-12)


def test_missing_georeference_is_one_error(tmp_path):
    p = fx.write_opendrive(tmp_path / "nogeo.xodr", geo_reference=None)
    with pytest.raises(HDMapError, match=r"nogeo\.xodr: bad OpenDRIVE map: the header has no <geoReference>"):
        read_opendrive(p)


def test_road_without_geometry_and_truncated_file(tmp_path):
    text = fx.opendrive_xml()
    start = text.index('<planView><geometry s="0" x="0" y="-100"')
    p = tmp_path / "nogeom.xodr"
    p.write_text(text[:start] + "<planView>" + text[text.index("</planView>", start) :])
    with pytest.raises(HDMapError, match="road 2 has no planView geometry"):
        read_opendrive(p)
    p.write_text(text[: len(text) // 2])
    with pytest.raises(HDMapError, match="malformed or truncated OpenDRIVE XML"):
        read_opendrive(p)
