"""What a build skipped, in a few lines: reasons grouped by kind, each with its count and one example.

A reason's kind is the reason with its particulars blanked (tile ids → ``Z/X/Y``, paths → ``<path>``, ids and
numbers → ``<id>`` / ``N``): "imagery: tile 20/239610/431704: the server answered HTTP 404" and the same for
another tile are one kind. The full list (one JSON object a line: input, frame_id, reason) goes to
``skipped.jsonl`` in the dataset folder, which the summary names.
"""

from __future__ import annotations

import json
import re
from collections import Counter
from dataclasses import dataclass

from ..storage.location import Location
from ..storage.object_writes import write_text

MAX_KINDS = 6
EXAMPLE_CHARS = 160
_TILE = re.compile(r"\b\d+/\d+/\d+\b")
_PATH = re.compile(r"(?:[A-Za-z]:)?(?:/[^\s:;,()'\"]+)+")
_HEXID = re.compile(r"\b[0-9a-f]{8}(?:-[0-9a-f]{4}){3}-[0-9a-f]{12}\b|\b[0-9a-f]{8,}\b")
_NUMBER = re.compile(r"\b\d+(?:\.\d+)?\b")


@dataclass(frozen=True)
class SkipGroup:
    kind: str
    count: int
    example: str  # the first reason of this kind, as written


def reason_kind(reason: str) -> str:
    k = _TILE.sub("Z/X/Y", reason)
    k = _PATH.sub("<path>", k)
    k = _HEXID.sub("<id>", k)
    return _NUMBER.sub("N", k)


def group_skips(skipped: list[dict]) -> list[SkipGroup]:
    """Kinds by count (most first, then first seen)."""
    counts: Counter = Counter()
    example: dict[str, str] = {}
    for s in skipped:
        k = reason_kind(s["reason"])
        counts[k] += 1
        example.setdefault(k, s["reason"])
    order = {k: i for i, k in enumerate(example)}
    kinds = sorted(counts, key=lambda k: (-counts[k], order[k]))
    return [SkipGroup(k, counts[k], example[k]) for k in kinds]


def summary_lines(skipped: list[dict], skipped_file: Location | None, max_kinds: int = MAX_KINDS) -> list[str]:
    """At most ``max_kinds + 3`` lines: one per kind (count × example), the rest counted, the file named."""
    if not skipped:
        return []
    groups = group_skips(skipped)
    frames = sum(1 for s in skipped if s.get("frame_id"))
    lines = [f"skipped {frames} frames and {len(skipped) - frames} inputs, by reason:"]
    for g in groups[:max_kinds]:
        ex = g.example if len(g.example) <= EXAMPLE_CHARS else g.example[: EXAMPLE_CHARS - 1] + "…"
        lines.append(f"  {g.count} × {ex}")
    rest = groups[max_kinds:]
    if rest:
        lines.append(f"  … and {sum(g.count for g in rest)} more of {len(rest)} other kinds")
    if skipped_file is not None:
        lines.append(f"  every one, a line each: {skipped_file}")
    return lines


def write_skipped_file(path: Location, skipped: list[dict]) -> None:
    """``skipped.jsonl`` (atomically); an earlier one is removed when nothing was skipped."""
    if not skipped:
        path.unlink(missing_ok=True)
        return
    write_text(path, "".join(json.dumps(s, sort_keys=True) + "\n" for s in skipped))
