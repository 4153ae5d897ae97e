"""Which imagery correction a reader of a dataset applies to its crops (training, calibration, predict, priors).

Registration is a data step (``smartdata.registration``): ``smart dataset register`` or a build with ``[imagery]
register = "auto"`` records each area's (city, imagery source) offset against the HD map in the dataset's
``registration.json``, and every reader corrects the crops by it, whatever model reads them. A model does not
carry offsets of its training cities to other areas: training records the correction it was trained with in the run
folder (``imagery_registration.json``, provenance only).

``crop_correction(mcfg, data_dir)``:

* a model that reads no imagery (``modality = "sd"``) or was trained on crops as stored (``register_imagery =
  false``, and no stored offsets): none;
* the dataset has ``registration.json``: its corrections (offsets a checkpoint stores are then ignored, with a
  note);
* else a checkpoint of an earlier version that stores ``[model] imagery_offsets_m`` ((city, east m, north m) each,
  estimated on its training split) has them applied by city, as before, with a one-line note;
* else none: the dataset is read as before.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from smartdata.registration.crop_correction import CropCorrection
from smartdata.registration.registration_file import REGISTRATION_FILE, read_registration

if TYPE_CHECKING:
    from ..config import ModelConfig

RUN_FILE = "imagery_registration.json"  # in a run folder: the correction the model was trained with
_NOTED: set[str] = set()  # notes printed once per process


def offsets_by_city(setting: Iterable[Sequence[Any]]) -> dict[str, tuple[float, float]]:
    """``[model] imagery_offsets_m`` ((city, east, north), …) → {city: (east, north)}."""
    return {str(c): (float(e), float(n)) for c, e, n in setting}


def _note(text: str) -> None:
    if text not in _NOTED:
        _NOTED.add(text)
        print(text, file=sys.stderr)


def crop_correction(mcfg: ModelConfig, data_dir: str | Path | None) -> CropCorrection:
    """The correction readers of ``data_dir`` apply for a model of configuration ``mcfg`` (see the module)."""
    stored = offsets_by_city(mcfg.imagery_offsets_m)
    if mcfg.modality == "sd" or not (mcfg.register_imagery or stored):
        return CropCorrection()
    reg = read_registration(data_dir) if data_dir is not None else None
    if reg is not None:
        if stored:
            _note(
                f"imagery registration: {data_dir}/{REGISTRATION_FILE} applies; the offsets the checkpoint stores "
                f"for {', '.join(sorted(stored))} are not used"
            )
        return CropCorrection(by_area=reg.corrections(), origin=f"{data_dir}/{REGISTRATION_FILE}")
    if stored:
        cities = ", ".join(f"{c} ({e:+.2f}, {n:+.2f}) m" for c, (e, n) in sorted(stored.items()))
        _note(
            f"imagery registration: applying the checkpoint's stored offsets by city ({cities}): {data_dir} has no "
            f"{REGISTRATION_FILE} (a checkpoint of an earlier version; `smart dataset register` registers a dataset)"
        )
        return CropCorrection(by_city=stored, origin="the checkpoint's [model] imagery_offsets_m")
    return CropCorrection()


def unregistered_note(mcfg: ModelConfig, data_dir: str | Path, run_dir: str | Path | None = None) -> str:
    """One line for the end of a run that read ``data_dir`` with a model trained on registered crops while the dataset
    has no ``registration.json`` (its crops were read as stored); "" otherwise, also when the run's own
    ``imagery_registration.json`` (in ``run_dir``) says its training crops were read as stored too. Printed after the
    work, so that a failure still reads as its one line."""
    if mcfg.modality == "sd" or not mcfg.register_imagery or mcfg.imagery_offsets_m:
        return ""
    if read_registration(data_dir) is not None or _trained_on_crops_as_stored(run_dir):
        return ""
    return (
        f"note: {data_dir} has no {REGISTRATION_FILE}, so its crops were read as stored; this model was trained on "
        f"registered crops: if the imagery is off the HD map, run `smart dataset register {data_dir}` and predict again"
    )


def _trained_on_crops_as_stored(run_dir: str | Path | None) -> bool:
    """Whether the run's training corrected no crop (``RUN_FILE`` with no area and no city); False when unknown."""
    if run_dir is None:
        return False
    try:
        trained = json.loads((Path(run_dir) / RUN_FILE).read_text())
    except (OSError, ValueError):
        return False
    return isinstance(trained, dict) and not trained.get("by_area", True) and not trained.get("by_city", True)


def provenance(correction: CropCorrection, data_dir: str | Path) -> dict:
    """What ``RUN/imagery_registration.json`` records: the dataset and the corrections its crops got."""
    return {
        "dataset": str(data_dir),
        "origin": correction.origin or "none: crops read as stored",
        "by_area": [
            {"city": c, "sat_source": s, "correction_m": list(o)} for (c, s), o in sorted(correction.by_area.items())
        ],
        "by_city": [{"city": c, "correction_m": list(o)} for c, o in sorted(correction.by_city.items())],
    }
