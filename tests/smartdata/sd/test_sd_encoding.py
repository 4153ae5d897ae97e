"""The SD feature encoding shared by the dataset builder and the model."""

import numpy as np

from smartdata.sd.attributes import ROAD_CLASSES
from smartdata.sd.encoding import NUM_ATTRIBUTES, attribute_vector, encode_sd


def test_encoding_pads_masks_and_keeps_nearest():
    far = np.array([[40.0, 20.0], [45.0, 20.0]])
    near = np.array([[-10.0, 0.5], [10.0, 0.5], [30.0, 2.0]])
    enc = encode_sd([far, near], [attribute_vector(1, 2, True), attribute_vector(4, -1, False)], max_polylines=3)
    assert enc.points.shape == (3, 11, 2) and enc.attributes.shape == (3, NUM_ATTRIBUTES)
    assert enc.mask.tolist() == [True, True, False]
    np.testing.assert_allclose(enc.points[0, 0], near[0])  # nearest first
    np.testing.assert_allclose(enc.points[0, -1], near[-1])
    assert enc.attributes[0, 4] == 1.0 and enc.attributes[0, len(ROAD_CLASSES) + 1] == 0.0  # residential, lanes unknown
    assert enc.attributes[1, 1] == 1.0 and enc.attributes[1, len(ROAD_CLASSES)] == 0.5  # primary, 2 lanes / 4
    assert not enc.points[2].any()
    one = encode_sd([near] * 5, [attribute_vector(0, 1, True)] * 5, max_polylines=2)
    assert one.mask.all()
