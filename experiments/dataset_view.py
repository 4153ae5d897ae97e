"""The manifest of a dataset made from other datasets' shards (a view of linked shards, or a mixture of copied ones):
the first source's manifest with this dataset's name, shards and counts, and where it came from."""

from __future__ import annotations

BUILD_KEYS = ("shards", "counts", "skipped", "build", "name")  # what a view does not inherit from its first source


def view_manifest(first: dict, name: str, shards: list[dict], frames: int, merged_from: list[str], note: str) -> dict:
    """``first``: the manifest of the first source; ``shards``: this dataset's entries (``path``, ``bytes``, …)."""
    return {
        **{k: v for k, v in first.items() if k not in BUILD_KEYS},
        "name": name,
        "counts": {
            "inputs": len(shards),
            "inputs_skipped": 0,
            "frames": frames,
            "frames_skipped": 0,
            "bytes": sum(int(s.get("bytes", 0)) for s in shards),
            "shards": len(shards),
        },
        "shards": shards,
        "merged_from": merged_from,
        "note": note,
    }
