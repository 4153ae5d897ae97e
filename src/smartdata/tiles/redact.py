"""Keep access tokens out of logs, exception messages, cache paths and outputs."""

from __future__ import annotations

import re

_SECRET_PARAMS = re.compile(r"(?i)([?&](?:access_token|token|api_key|apikey|key|sig|signature)=)[^&#\s]+")


def redact_url(url: str) -> str:
    """``…?access_token=pk.abc`` → ``…?access_token=REDACTED`` (any token-like query parameter)."""
    return _SECRET_PARAMS.sub(r"\1REDACTED", url)


def redact_text(text: str, secrets: tuple[str, ...] = ()) -> str:
    out = _SECRET_PARAMS.sub(r"\1REDACTED", text)
    for s in secrets:
        if s:
            out = out.replace(s, "REDACTED")
    return out
