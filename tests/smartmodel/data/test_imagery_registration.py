"""Which correction a reader applies (``smartmodel.data.imagery_registration``): the dataset's registration.json;
a checkpoint of an earlier version with stored offsets on a dataset without one (with a one-line note); nothing for
SD-only models and unregistered datasets; the decoded image changes only for the registered area."""

import numpy as np
import pytest

from smartdata.registration.registration_file import AreaRegistration, DatasetRegistration, write_registration
from smartmodel.config import get_config
from smartmodel.data.imagery_registration import crop_correction, unregistered_note
from smartmodel.data.samples import decode_image
from smartmodel.errors import ModelConfigError
from tests.smartdata.registration.synthetic_crops import OFFSET_M, SOURCE, row


def test_the_dataset_registration_applies_and_old_checkpoints_are_honoured_without_one(tmp_path, capsys):
    sat = get_config("smart_tiny", modality="sat")  # the recipe reads registered crops
    old = get_config("smart_tiny", modality="sat", imagery_offsets_m=[["SIM", 1.2, -0.8]])  # as JSON arrays give it
    assert old.imagery_offsets_m == (("SIM", 1.2, -0.8),)
    with pytest.raises(ModelConfigError, match="city, east metres, north metres"):
        get_config("smart_tiny", imagery_offsets_m=[["SIM", 1.2]])
    assert not crop_correction(sat, tmp_path)  # no registration.json: read as before
    assert "smart dataset register" in unregistered_note(sat, tmp_path)  # … which predict says at its end
    assert not unregistered_note(get_config("smart_tiny", modality="sd"), tmp_path)
    assert not unregistered_note(old, tmp_path)  # its stored offsets apply, with the note above
    run = tmp_path / "run"
    run.mkdir()
    (run / "imagery_registration.json").write_text(
        '{"origin": "none: crops read as stored", "by_area": [], "by_city": []}'
    )
    assert not unregistered_note(sat, tmp_path, run)  # trained on crops as stored as well: nothing to say
    (run / "imagery_registration.json").write_text('{"by_area": [{"city": "SIM"}], "by_city": []}')
    assert "smart dataset register" in unregistered_note(sat, tmp_path, run)
    legacy = crop_correction(old, tmp_path)
    assert legacy.by_city == {"SIM": (1.2, -0.8)} and "stored offsets" in capsys.readouterr().err
    areas = (
        AreaRegistration("SIM", SOURCE, OFFSET_M),
        AreaRegistration("PIT", SOURCE, (0.5, 0.5), applied_m=(0.5, 0.5), method="auto"),  # cut registered already
        AreaRegistration("MIA", SOURCE, None, note="too few frames"),
    )
    write_registration(tmp_path, DatasetRegistration(areas, "train", 400))
    got = crop_correction(old, tmp_path)
    assert got.by_area == {("SIM", SOURCE): OFFSET_M} and not got.by_city
    assert "are not used" in capsys.readouterr().err
    assert not unregistered_note(sat, tmp_path)
    assert not crop_correction(get_config("smart_tiny", modality="sd"), tmp_path)  # no imagery read
    assert not crop_correction(get_config("smart_tiny", modality="sat", register_imagery=False), tmp_path)
    r = row(0.3, 0)
    plain = decode_image(r, (200, 100))
    moved = decode_image(r, (200, 100), got)
    assert not np.allclose(plain.numpy(), moved.numpy())
    assert np.array_equal(decode_image({**r, "city": "PIT"}, (200, 100), got).numpy(), plain.numpy())
