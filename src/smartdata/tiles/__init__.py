"""Satellite / aerial tiles: web-mercator tile math, tile sources (Mapbox, XYZ, MBTiles, folder),
the polite HTTP fetcher, the on-disk cache, URL redaction and the loopback tile server."""
