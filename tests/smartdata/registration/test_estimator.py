"""Each area's imagery offset to the HD map (``registration.estimator``): recovered from crops whose markings are
drawn a known offset away in frames of many headings; refused, with the reason, where the frames do not determine
it (too few, or one heading only); the corrected crop lines up with the lanes."""

import cv2
import numpy as np
import pytest

from smartdata.errors import RegistrationError
from smartdata.registration.crop_correction import CropCorrection, shift_crop
from smartdata.registration.estimator import estimate_areas
from smartdata.registration.marking_correlation import ego_shift_m, frame_correlation
from tests.smartdata.registration.synthetic_crops import OFFSET_M, RES_M, SOURCE, row, rows_of_many_headings


def test_the_offset_is_recovered_from_frames_of_many_headings_with_its_confidence():
    rows = rows_of_many_headings(40, 1) + rows_of_many_headings(40, 1, "PIT", (0.0, 0.0))
    pit, sim = estimate_areas(rows)  # sorted by city
    assert (sim.city, sim.sat_source, sim.n_frames) == ("SIM", SOURCE, 40) and sim.determined
    assert sim.east_m == pytest.approx(OFFSET_M[0], abs=0.15)
    assert sim.north_m == pytest.approx(OFFSET_M[1], abs=0.15)
    assert sim.peak_sharpness > 0.3 and sim.halves_m < 0.5 and sim.bootstrap_m < 0.5
    assert pit.determined and abs(pit.east_m) <= 0.15 and abs(pit.north_m) <= 0.15


def test_frames_that_do_not_determine_the_offset_get_a_reason_not_a_guess():
    (few,) = estimate_areas(rows_of_many_headings(10, 1))
    assert not few.determined and few.east_m is None and "fewer than the 20" in few.reason
    one_heading = [row(0.3, i) for i in range(24)]  # one drive: along the lanes nothing fixes the offset
    (ridge,) = estimate_areas(one_heading)
    assert not ridge.determined and ridge.n_frames == 24 and "not distinct" in ridge.reason


def test_crops_cut_with_an_offset_are_estimated_against_the_map_itself():
    """Rows that record the offset the build cut them with: the estimate is the total offset."""
    rows = [{**r, "sat_offset_east_m": 0.5, "sat_offset_north_m": 0.25} for r in rows_of_many_headings(30, 3)]
    residual = (OFFSET_M[0] - 0.5, OFFSET_M[1] - 0.25)
    rows = [{**r, **_recut(r, residual)} for r in rows]
    (area,) = estimate_areas(rows)
    assert area.east_m == pytest.approx(OFFSET_M[0], abs=0.15) and area.north_m == pytest.approx(OFFSET_M[1], abs=0.15)


def _recut(r: dict, offset_m: tuple[float, float]) -> dict:
    from tests.smartdata.registration.synthetic_crops import crop

    ok, jpeg = cv2.imencode(".jpg", crop(r["city_heading_rad"], offset_m, int(r["frame_id"][1:])))
    return {"sat_jpeg": jpeg.tobytes()}


def test_the_corrected_crop_lines_up_with_the_lanes_and_other_areas_are_untouched():
    r = row(0.7, 0)
    before = frame_correlation(r)
    assert before is not None
    s = (before.shape[0] - 1) // 2
    _, j = np.unravel_index(before.argmax(), before.shape)
    _, dy = ego_shift_m(*OFFSET_M, 0.7)
    assert abs((j - s) * RES_M + dy) <= 2 * RES_M  # the markings sit −dy / res columns off (the lanes run along x)
    img = cv2.imdecode(np.frombuffer(r["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR)
    fix = CropCorrection(by_area={("SIM", SOURCE): OFFSET_M})
    fixed = fix.apply(img, r)
    ok, jpeg = cv2.imencode(".jpg", fixed, [cv2.IMWRITE_JPEG_QUALITY, 90])
    after = frame_correlation({**r, "sat_jpeg": jpeg.tobytes()})
    assert after is not None
    _, j = np.unravel_index(after.argmax(), after.shape)
    assert abs(j - s) <= 1  # now on the template
    assert fix.apply(img, {**r, "city": "MIA"}) is img
    assert fix.apply(img, {**r, "sat_source": "another source"}) is img
    assert np.array_equal(CropCorrection(by_city={"SIM": OFFSET_M}).apply(img, r), fixed)  # old checkpoints: by city
    with pytest.raises(RegistrationError, match="city_heading_rad"):
        shift_crop(img, {k: v for k, v in r.items() if k != "city_heading_rad"}, OFFSET_M)
