"""SD maps from OpenStreetMap: road records, attributes, file and Overpass sources, the regional index,
ego-frame crops and the model's SD feature encoding."""
