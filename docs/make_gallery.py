"""Make docs/gallery.png: a real SpaceNet crop beside a simulated crop, both 500 × 250 px at 0.2 m/px.

    .venv/bin/python docs/make_gallery.py   (needs a built sample dataset's simulated imagery: `make dataset`)

Left: SpaceNet 3 Las Vegas (Maxar WorldView-3 panchromatic, CC BY-SA 4.0), cut into zoom-20 tiles and
cropped by the project's cropper. Right: the project's simulated imagery for a real Argoverse 2 HD map
(Austin), labelled simulated.
"""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import cv2
import numpy as np

from smartdata.raster.satellite_crop import SatelliteCropper, write_rgb_png
from smartdata.tiles.provider import open_tile_provider
from smartdata.tiles.tile_cutter import cut_tiles, geotiff_lonlat_transform

ROOT = Path(__file__).resolve().parents[1]
IMAGERY = ROOT / "data" / "samples" / "imagery"


def main() -> None:
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    with tempfile.TemporaryDirectory() as tmp:
        grid = geotiff_lonlat_transform(IMAGERY / "spacenet_vegas_pan_0p3m.tif")
        pan = cv2.imread(str(IMAGERY / "spacenet_vegas_pan_0p3m.tif"), cv2.IMREAD_UNCHANGED)
        cut_tiles(np.clip(pan / 2047.0 * 255, 0, 255).astype(np.uint8), grid, 20, Path(tmp) / "sn")
        real = SatelliteCropper(open_tile_provider(str(Path(tmp) / "sn")), 20).crop(
            36.14038, -115.23172, math.radians(90)
        )
    sim_dir = sorted((ROOT / "cache" / "sim_imagery").glob("ATX-*"))[0]
    from smartdata.shards.reader import DatasetReader

    row = DatasetReader(ROOT / "out" / "sample").row(
        "55d42154-7f4e-431f-96db-153885f9adaa_080"
    )  # an Austin intersection
    sim = SatelliteCropper(open_tile_provider(str(sim_dir)), 20).crop(
        row["lat_deg"], row["lon_deg"], row["heading_enu_rad"]
    )
    gap = np.full((500, 12, 3), 255, np.uint8)
    panel = np.concatenate([real, gap, sim], axis=1)
    band = np.full((34, panel.shape[1], 3), 255, np.uint8)
    cv2.putText(band, "real: SpaceNet Las Vegas", (6, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(band, "SIMULATED (smart sim)", (268, 22), cv2.FONT_HERSHEY_SIMPLEX, 0.42, (160, 0, 0), 1, cv2.LINE_AA)
    write_rgb_png(ROOT / "docs" / "gallery.png", np.concatenate([band, panel], axis=0))


if __name__ == "__main__":
    main()
