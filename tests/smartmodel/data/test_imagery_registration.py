"""Each city's imagery offset to the HD map (``imagery_registration``): estimated from crops whose markings are drawn
a known offset away, in frames of many headings; the corrected crop lines up with the lanes; the setting travels in
the model configuration and only touches frames of its city."""

import cv2
import numpy as np
import pytest

from smartmodel.config import get_config
from smartmodel.data.imagery_registration import (
    ego_shift_m,
    estimate_offsets,
    frame_correlation,
    register_crop,
    registered_config,
)
from smartmodel.data.samples import decode_image
from smartmodel.errors import DataError, ModelConfigError

RES_M = 0.2
H, W = 500, 250  # 100 m × 50 m
LANE_Y_M = (-5.25, -1.75, 1.75, 5.25)  # four lanes along the ego x axis
OFFSET_M = (1.2, -0.8)  # east, north: where the imagery shows a map point, relative to it


def _lanes_m() -> np.ndarray:
    x = np.linspace(-50, 50, 11)
    return np.stack([np.stack([x, np.full(11, y), np.zeros(11)], axis=1) for y in LANE_Y_M]).astype(np.float32)


def _crop(yaw: float, offset_m=OFFSET_M, seed: int = 0) -> np.ndarray:
    """A BGR crop of the four lanes' markings (dashed between lanes, solid at the edges) drawn shifted by the
    city offset seen from heading ``yaw``, on noisy asphalt, with darker blobs (cars' shadows) beside the lanes."""
    rng = np.random.default_rng(seed)
    img = np.clip(0.3 + 0.05 * rng.standard_normal((H, W)), 0, 1).astype(np.float32)
    dx, dy = ego_shift_m(*offset_m, yaw)
    for i, y in enumerate(sorted({yy + s for yy in LANE_Y_M for s in (-1.75, 1.75)})):
        col = (25 - (y + dy)) / RES_M
        solid = i in (0, 4)
        for x0 in np.arange(-50, 50, 1.0 if solid else 6.0):
            x1 = x0 + (1.0 if solid else 3.0)
            r0, r1 = (50 - (x1 + dx)) / RES_M, (50 - (x0 + dx)) / RES_M
            cv2.line(
                img,
                (int(round(col * 16)), int(round(r0 * 16))),
                (int(round(col * 16)), int(round(r1 * 16))),
                0.9,
                1,
                cv2.LINE_AA,
                4,
            )
    for _ in range(12):  # shadows, offset one way in the city frame like real ones
        r, c = rng.integers(20, H - 20), rng.integers(20, W - 20)
        cv2.circle(img, (int(c), int(r)), 8, 0.12, -1)
    return cv2.cvtColor((img * 255).astype(np.uint8), cv2.COLOR_GRAY2BGR)


def _row(yaw: float, i: int, city: str = "SIM", offset_m=OFFSET_M) -> dict:
    ok, jpeg = cv2.imencode(".jpg", _crop(yaw, offset_m, seed=i), [cv2.IMWRITE_JPEG_QUALITY, 90])
    assert ok
    return {
        "frame_id": f"f{i:03d}",
        "city": city,
        "city_heading_rad": yaw,
        "sat_jpeg": jpeg.tobytes(),
        "sat_res_m_per_px": RES_M,
        "lane_points": _lanes_m().tolist(),
        "lane_is_intersection": [False] * len(LANE_Y_M),
    }


def test_the_offset_is_recovered_from_frames_of_many_headings():
    yaws = np.random.default_rng(1).uniform(-np.pi, np.pi, 40)
    rows = [_row(y, i) for i, y in enumerate(yaws)] + [_row(y, 100 + i, "PIT", (0.0, 0.0)) for i, y in enumerate(yaws)]
    found = estimate_offsets(rows)
    assert set(found) == {"SIM", "PIT"} and found["SIM"].n_frames == 40
    assert found["SIM"].east_m == pytest.approx(OFFSET_M[0], abs=0.15)
    assert found["SIM"].north_m == pytest.approx(OFFSET_M[1], abs=0.15)
    assert abs(found["PIT"].east_m) <= 0.15 and abs(found["PIT"].north_m) <= 0.15
    assert estimate_offsets(rows[:10]) == {}  # too few frames for an estimate


def test_the_corrected_crop_lines_up_with_the_lanes():
    row = _row(0.7, 0)
    before = frame_correlation(row, 3.0, 1.7)
    s = (before.shape[0] - 1) // 2
    i, j = np.unravel_index(before.argmax(), before.shape)
    dx, dy = ego_shift_m(*OFFSET_M, 0.7)
    assert abs((j - s) * RES_M + dy) <= 2 * RES_M  # the markings sit −dy / res columns off (the lanes run along x)
    fixed = register_crop(
        cv2.imdecode(np.frombuffer(row["sat_jpeg"], np.uint8), cv2.IMREAD_COLOR), row, {"SIM": OFFSET_M}
    )
    ok, jpeg = cv2.imencode(".jpg", fixed, [cv2.IMWRITE_JPEG_QUALITY, 90])
    after = frame_correlation({**row, "sat_jpeg": jpeg.tobytes()}, 3.0, 1.7)
    i, j = np.unravel_index(after.argmax(), after.shape)
    assert abs(j - s) <= 1  # now on the template
    assert np.array_equal(register_crop(fixed, {**row, "city": "MIA"}, {"SIM": OFFSET_M}), fixed)


def test_the_setting_is_checked_carried_and_applied_to_its_city_only():
    cfg = get_config("smart_tiny", imagery_offsets_m=[["SIM", 1.2, -0.8]])  # as TOML / JSON arrays give it
    assert cfg.imagery_offsets_m == (("SIM", 1.2, -0.8),)
    with pytest.raises(ModelConfigError, match="city, east metres, north metres"):
        get_config("smart_tiny", imagery_offsets_m=[["SIM", 1.2]])
    row = _row(0.3, 0)
    plain = decode_image(row, (200, 100))
    moved = decode_image(row, (200, 100), {"SIM": OFFSET_M})
    assert not np.allclose(plain.numpy(), moved.numpy())
    assert np.array_equal(decode_image(row, (200, 100), {"PIT": OFFSET_M}).numpy(), plain.numpy())
    with pytest.raises(DataError, match="city_heading_rad"):
        decode_image({k: v for k, v in row.items() if k != "city_heading_rad"}, (200, 100), {"SIM": OFFSET_M})
    off = get_config("smart_tiny", modality="sd", register_imagery=True)
    assert registered_config(off, "/nonexistent", "train") == (off, {})  # SD only: nothing to register


def test_training_estimates_the_offsets_once_and_says_what_to_change_when_it_cannot(monkeypatch, capsys):
    import smartmodel.data.imagery_registration as reg

    yaws = np.random.default_rng(2).uniform(-np.pi, np.pi, 30)
    monkeypatch.setattr(reg, "split_rows", lambda *a, **k: iter([_row(y, i) for i, y in enumerate(yaws)]))
    cfg = get_config("smart_tiny", modality="sat", register_imagery=True)
    got, found = registered_config(cfg, "ds", "train")
    ((city, east, north),) = got.imagery_offsets_m
    assert city == "SIM" and east == pytest.approx(1.2, abs=0.15) and north == pytest.approx(-0.8, abs=0.15)
    assert found["SIM"].n_frames == 30
    assert registered_config(got, "ds", "train") == (got, {})  # a run that has its offsets keeps them
    bare = [{**_row(0.0, i), "lane_points": [], "lane_is_intersection": []} for i in range(30)]
    monkeypatch.setattr(reg, "split_rows", lambda *a, **k: iter(bare))
    assert registered_config(cfg, "ds", "train") == (cfg, {})  # too few frames: trains on, uncorrected
    assert "crops are not corrected" in capsys.readouterr().err
