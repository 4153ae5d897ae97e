"""Georeferenced images as an imagery source: orthophotos, drone surveys, purchased mosaics.

``[imagery] source`` (and ``smart sat crop --source``) may name an image with a world file and ``.prj``, a
GeoTIFF, or a folder of them (``mosaic.py``), in any CRS pyproj knows. This package says where every pixel
lies (``pixel_georef.py``: an exact affine onto the image's CRS, then pyproj) and reads the pixels
(``image_pixels.py``); crops are cut by ``raster/orthophoto_crop.py`` with the same affine fit and warp as the
tile sources (``raster/crop_affine.py``).
"""

from .mosaic import OrthoImage, OrthoMosaic, is_orthophoto_source, open_orthophoto
from .pixel_georef import PixelGeoreference

__all__ = ["OrthoImage", "OrthoMosaic", "PixelGeoreference", "is_orthophoto_source", "open_orthophoto"]
