"""City frame ↔ WGS84 and ENU headings against the values stated in the sample READMEs."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pyproj import Geod

from smartdata.av2.frames import SamplingConfig, sample_frames
from smartdata.av2.inputs import discover_inputs
from smartdata.errors import UnknownCityError
from smartdata.geo.cities import CITIES, city_from_any
from smartdata.geo.georef import CityGeoref
from tests.conftest import FORECAST_DIR, SENSOR_DIR

# (timestep, lat, lon) from data/samples/av2/README.md
FORECAST_REF = [
    (0, 30.2866527, -97.7448016),
    (55, 30.2868212, -97.7447865),
    (49, 30.2868109, -97.7447875),
    (109, 30.2871466, -97.7447422),
]
SENSOR_REF = [
    (315973157899927214, 40.4435351, -79.9955979),
    (315973165872412940, 40.4435577, -79.9955141),
    (315973173842441186, 40.4436574, -79.9951503),
]


def test_forecasting_ego_latlon_matches_readme():
    frames = {f.timestep: f for f in sample_frames(discover_inputs(FORECAST_DIR)[0], SamplingConfig(10.0))}
    for ts, lat, lon in FORECAST_REF:
        assert abs(frames[ts].lat_deg - lat) < 1e-6 and abs(frames[ts].lon_deg - lon) < 1e-6, ts


def test_sensor_log_ego_latlon_matches_readme():
    from smartdata.av2.frames import frame_at
    from smartdata.av2.hd_map import HDMap

    item = discover_inputs(SENSOR_DIR)[0]
    hd_map = HDMap.from_json_file(item.map_path)
    for t, lat, lon in SENSOR_REF:
        f = frame_at(item, hd_map, timestamp_ns=t)
        assert f.timestamp_ns == t
        assert abs(f.lat_deg - lat) < 1e-6 and abs(f.lon_deg - lon) < 1e-6
        assert f.city == "PIT"


@pytest.mark.parametrize(
    "city,lat,lon,gamma_deg", [("ATX", 30.2866527, -97.7448016, 0.633), ("PIT", 40.4435351, -79.9955979, 0.652)]
)
def test_convergence_matches_readme(city, lat, lon, gamma_deg):
    assert math.degrees(CityGeoref.for_city(city).convergence_rad(lat, lon)) == pytest.approx(gamma_deg, abs=5e-4)


def test_washington_convergence_is_negative():
    assert math.degrees(CityGeoref.for_city("WDC").convergence_rad(38.9, -77.03)) == pytest.approx(-1.3, abs=0.05)


def test_enu_heading_is_the_true_bearing_of_the_heading():
    """Walk 20 m along the city heading, measure the geodesic azimuth: it is the ENU heading."""
    geod = Geod(ellps="WGS84")
    for f in sample_frames(discover_inputs(FORECAST_DIR)[0], SamplingConfig(0.5)):
        geo = CityGeoref.for_city(f.city)
        x2 = f.city_x_m + 20 * math.cos(f.city_heading_rad)
        y2 = f.city_y_m + 20 * math.sin(f.city_heading_rad)
        lat2, lon2 = geo.city_to_wgs84(x2, y2)
        az, _, _ = geod.inv(f.lon_deg, f.lat_deg, float(lon2), float(lat2))
        enu = math.radians(90.0 - az)
        diff = (enu - f.heading_enu_rad + math.pi) % (2 * math.pi) - math.pi
        assert abs(diff) < 1e-5
        # and it differs from the city heading by the convergence, not by nothing
        assert abs(f.city_heading_rad - f.heading_enu_rad - math.radians(0.633)) < math.radians(0.01)


@settings(max_examples=60, deadline=None)
@given(code=st.sampled_from(sorted(CITIES)), x=st.floats(-20000, 20000), y=st.floats(-20000, 20000))
def test_city_wgs84_round_trip(code, x, y):
    geo = CityGeoref.for_city(code)
    lat, lon = geo.city_to_wgs84(x, y)
    x2, y2 = geo.wgs84_to_city(lat, lon)
    assert abs(float(x2) - x) < 1e-6 and abs(float(y2) - y) < 1e-6


def test_city_names_and_codes():
    assert city_from_any("austin").code == "ATX"
    assert city_from_any("washington-dc").code == "WDC"
    assert city_from_any("pit").code == "PIT"
    with pytest.raises(UnknownCityError, match="unknown city 'gotham'"):
        city_from_any("gotham")


def test_city_origin_maps_to_av2_origin_latlon():
    # av2 CITY_ORIGIN_LATLONG_DICT for PIT (as quoted in av2_sdplusplus/README.md)
    lat, lon = CityGeoref.for_city("PIT").city_to_wgs84(0.0, 0.0)
    assert abs(float(lat) - 40.44177902989321) < 1e-7 and abs(float(lon) - -80.01294377242584) < 1e-7
    assert np.isfinite(lat)
