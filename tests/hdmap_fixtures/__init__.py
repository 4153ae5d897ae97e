"""Seeded generators of small HD-map fixtures (OpenDRIVE, Apollo) with closed-form geometry."""
