"""The licence note next to an HD map: a LICENSE / LICENCE / COPYING / NOTICE / README file in its folder.

A dataset's manifest lists, for each map, the note's file name and first non-empty line, and the whole text
when it is short (``SHORT_TEXT_CHARS``). The first match wins, in the order of ``NOTE_NAMES`` (a name matches
with any suffix: ``LICENSE``, ``LICENSE.md``, ``NOTICE.txt``). No note: None (the manifest says so).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

NOTE_NAMES = ("LICENSE", "LICENCE", "COPYING", "NOTICE", "README")
SHORT_TEXT_CHARS = 600
FIRST_LINE_CHARS = 200


@dataclass(frozen=True)
class LicenceNote:
    file: str  # the note's file name (in the map's folder)
    first_line: str
    text: str | None  # the whole text when it is short, else None

    def to_json(self) -> dict:
        return {"file": self.file, "first_line": self.first_line, "text": self.text}


def licence_note(map_path: str | Path) -> LicenceNote | None:
    """The licence note in the folder of ``map_path``, or None when it has none."""
    folder = Path(map_path).parent
    try:
        files = sorted(p for p in folder.iterdir() if p.is_file())
    except OSError:
        return None
    for name in NOTE_NAMES:
        for p in files:
            if p.name.split(".")[0].upper() == name:
                try:
                    text = p.read_text(errors="replace").strip()
                except OSError:
                    continue
                first = next((ln.strip() for ln in text.splitlines() if ln.strip()), "")
                return LicenceNote(p.name, first[:FIRST_LINE_CHARS], text if len(text) <= SHORT_TEXT_CHARS else None)
    return None
