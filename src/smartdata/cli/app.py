"""TEMPORARY shim while the app moves to smartmodel.cli.app (removed before commit)."""

from smartmodel.cli.app import app, main  # noqa: F401
