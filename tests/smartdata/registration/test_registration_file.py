"""``registration.json``: written atomically and read back; a reader's correction is the offset minus what the
build applied; a malformed file is one error naming it and what to do."""

import pytest

from smartdata.errors import RegistrationError
from smartdata.registration.registration_file import (
    REGISTRATION_FILE,
    AreaRegistration,
    DatasetRegistration,
    read_registration,
    write_registration,
)


def test_round_trip_and_corrections(tmp_path):
    assert read_registration(tmp_path) is None  # a dataset without one is read as before
    areas = (
        AreaRegistration("ATX", "src", (-1.5, -1.0), n_frames=110, peak_sharpness=0.8, halves_m=0.1, bootstrap_m=0.05),
        AreaRegistration("PIT", "src", (0.4, 0.2), applied_m=(0.5, 0.2), method="auto"),
        AreaRegistration("SIM", "src", (0.3, 0.3), applied_m=(0.3, 0.3), method="given"),
        AreaRegistration("MIA", "src", None, note="the two halves disagree"),
    )
    reg = DatasetRegistration(areas, "train", 400)
    write_registration(tmp_path, reg)
    back = read_registration(tmp_path)
    assert back == reg
    corr = back.corrections()
    assert set(corr) == {("ATX", "src"), ("PIT", "src")}
    assert corr[("PIT", "src")] == pytest.approx((-0.1, 0.0))
    assert not list(tmp_path.glob(".tmp*"))  # atomic: no temporary left


def test_a_malformed_file_names_itself_and_the_fix(tmp_path):
    (tmp_path / REGISTRATION_FILE).write_text("{not json")
    with pytest.raises(RegistrationError, match=r"registration\.json: not readable JSON.*smart dataset register"):
        read_registration(tmp_path)
    (tmp_path / REGISTRATION_FILE).write_text('{"format": "smart-imagery-registration", "version": 1, "areas": [{}]}')
    with pytest.raises(RegistrationError, match="an area entry is malformed"):
        read_registration(tmp_path)
