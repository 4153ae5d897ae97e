"""The renderer's ``real_stats`` style moves the imagery towards the real tiles' statistics (docs/real_imagery.md,
experiment 3): more dark pixels (shadows), fewer bright paint pixels; the same world otherwise, and an unknown
style is refused."""

import glob

import cv2
import numpy as np
import pytest

from smartdata.sim.aerial_renderer import RenderConfig
from smartdata.sim.world import WorldParams, make_world
from tests.conftest import smart


def _grey_pixels(world) -> np.ndarray:
    tiles = sorted(glob.glob(str(world / "tiles" / "20" / "*" / "*")))
    return np.concatenate([cv2.imread(t, cv2.IMREAD_GRAYSCALE).ravel() for t in tiles])


def test_real_stats_has_more_shadow_and_less_paint_than_clean(tmp_path):
    grey = {}
    for style in ("clean", "real_stats"):
        world = make_world(WorldParams(seed=3, size_m=300, scenarios=1, render_style=style), tmp_path / style)
        assert world["imagery"]["render_style"] == style
        grey[style] = _grey_pixels(tmp_path / style)
    assert len(grey["clean"]) == len(grey["real_stats"])  # the same tiles
    dark = {k: float(np.mean(v < 60)) for k, v in grey.items()}
    bright = {k: float(np.mean(v > 215)) for k, v in grey.items()}
    assert dark["real_stats"] > 2 * dark["clean"], dark
    assert bright["real_stats"] < 0.8 * bright["clean"], bright
    with pytest.raises(ValueError, match="render style 'glossy'"):
        RenderConfig(style="glossy")
    r = smart("sim", "city", "--out", tmp_path / "x", "--render-style", "glossy")
    assert r.returncode == 2 and "--render-style 'glossy'" in r.stderr and "real_stats" in r.stderr
