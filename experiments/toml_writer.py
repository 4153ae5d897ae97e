"""A TOML document from nested dicts of strings, booleans, numbers and arrays: the pipelines the runner writes
(``tomllib`` only reads). Tables come after a table's plain keys, as ``[model]`` then ``[model.overrides]``."""

from __future__ import annotations

import json


def toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)  # a JSON string is a TOML basic string
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v) for v in value) + "]"
    raise TypeError(f"no TOML form for {value!r}")


def toml_text(tables: dict[str, dict], header: str = "") -> str:
    """``{"model": {"config": …, "overrides": {…}}, "train": {…}}`` → the TOML text, ``header`` as comment lines."""
    lines = [f"# {line}" for line in header.splitlines()]

    def table(name: str, body: dict) -> None:
        lines.extend(["", f"[{name}]"] if lines else [f"[{name}]"])
        lines.extend(f"{k} = {toml_value(v)}" for k, v in body.items() if not isinstance(v, dict))
        for k, v in body.items():
            if isinstance(v, dict):
                table(f"{name}.{k}", v)

    for name, body in tables.items():
        table(name, body)
    return "\n".join(lines) + "\n"
