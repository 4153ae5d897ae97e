"""Parquet shards, schema v1 (DESIGN.md): one row per frame, polylines in the ego frame."""
