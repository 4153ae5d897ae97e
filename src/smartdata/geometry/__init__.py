"""Geometry: rigid transforms, polylines, and the ego region of interest."""
