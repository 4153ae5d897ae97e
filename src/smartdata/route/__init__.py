"""Navigation routes: a GPX track, a GeoJSON LineString or a CSV of lat/lon → validated WGS84 points
(``route_input``) → ego poses every few metres along them (``poses``) → schema-v1 rows through the same SD and
imagery sources and caches as ``smart dataset build`` (``rows``). The model side (``smartmodel.inference.route_priors``)
turns the rows into a compact route-prior file."""
