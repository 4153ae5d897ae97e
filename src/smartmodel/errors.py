"""The one exception hierarchy of ``smartmodel``; messages say what to change."""

from __future__ import annotations


class SmartModelError(Exception):
    """Base class of every error this package raises on purpose."""


class EvaluationInputError(SmartModelError):
    """Ground truth or predictions that the evaluator cannot score (missing frames, shapes, NaNs)."""


class ModelConfigError(SmartModelError):
    """An unknown configuration name or an override with an unusable value."""


class DataError(SmartModelError):
    """A dataset folder, shard or split file that cannot be read as promised."""
