"""Baselines every learned model must beat."""
