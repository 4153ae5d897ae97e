"""Dense lane targets line up with the lanes: a lane point's cell is on, cells 3 m away are off; vectors point
along and towards the centreline; the half-turn augmentation turns them with the scene."""

import numpy as np
import torch

from smartdata.av2.frames import SamplingConfig, sample_frames
from smartdata.av2.hd_map import HDMap
from smartdata.av2.inputs import discover_inputs
from smartdata.av2.lane_graph import lane_graph_for_frame
from smartmodel.data.dense_targets import cell_centres, rasterise_lanes, rotate_dense_180
from tests.conftest import AV2_SDPP


def _real_frames(n=4):
    item = discover_inputs(AV2_SDPP)[0]
    hd_map = HDMap.from_json_file(item.map_path)
    for f in sample_frames(item, SamplingConfig(0.5), hd_map)[:n]:
        g = lane_graph_for_frame(hd_map, f.city_SE3_ego(), f.frame_id)
        yield np.stack([lane.points for lane in g.lanes])


def _dist_to_lanes(centres, lanes):
    """Distances from every cell centre to the lanes, by GEOS (an independent implementation)."""
    import shapely

    lines = shapely.MultiLineString([lane[:, :2] for lane in lanes])
    return shapely.distance(shapely.points(centres.reshape(-1, 2)), lines).reshape(centres.shape[:2])


def test_lane_cells_are_on_and_cells_three_metres_away_are_off():
    h, w = 200, 100  # 0.5 m cells
    centres = cell_centres(h, w)
    for lanes in _real_frames():
        t = rasterise_lanes(lanes, h, w)
        for p in lanes.reshape(-1, 3):
            r, c = int((50 - p[0]) / 0.5), int((25 - p[1]) / 0.5)
            if 0 <= r < h and 0 <= c < w:
                assert t["heat"][r, c] > 0.8
                assert t["band"][r, c]
        d = _dist_to_lanes(centres, lanes)
        assert (t["heat"][d >= 3.0] < 0.01).all() and not t["band"][d > 3.05].any()
        np.testing.assert_allclose(np.linalg.norm(t["offset"], axis=0)[t["band"]], d[t["band"]], atol=1e-3)
        import shapely

        ends = shapely.MultiPoint(np.concatenate([lanes[:, 0, :2], lanes[:, -1, :2]]))
        e = shapely.distance(shapely.points(centres.reshape(-1, 2)), ends).reshape(h, w)
        assert (t["ends"][e <= 0.25] > 0.96).all() and (t["ends"][e >= 3.0] < 0.012).all()


def test_direction_and_offset_follow_the_lane_and_turn_with_the_scene():
    lane = np.stack([np.linspace(-40, 40, 11), np.full(11, 5.0), np.zeros(11)], axis=1)[None]  # along +x at y = 5
    t = rasterise_lanes(lane, 50, 25)
    r, c = 25, 11  # x = −1, y = +2: 3 m to the right of the lane
    assert t["band"][r, c] and np.allclose(t["direction"][:, r, c], [1, 0], atol=1e-6)
    np.testing.assert_allclose(t["offset"][:, r, c], [0, 3], atol=1e-6)
    turned = rotate_dense_180({k: torch.from_numpy(v) for k, v in t.items()})
    flipped = rasterise_lanes(-lane, 50, 25)  # the same lane turned half a turn about the ego
    for k in ("heat", "direction", "offset", "band", "ends"):
        np.testing.assert_allclose(turned[k].numpy().astype(np.float32), flipped[k].astype(np.float32), atol=1e-5)
    empty = rasterise_lanes(np.zeros((0, 11, 3)), 50, 25)
    assert empty["heat"].shape == (50, 25) and not empty["band"].any()
