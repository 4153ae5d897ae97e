"""BEV rasters: the grid convention of DESIGN.md and georegistered satellite crops."""
