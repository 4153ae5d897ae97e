"""Geo-referencing: AV2 city frames ↔ WGS84, headings, web-mercator helpers."""
