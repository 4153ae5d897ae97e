"""A tile server on 127.0.0.1 for any tile source, with optional fault injection (tests and demos).

URL template: ``http://127.0.0.1:PORT/{z}/{x}/{y}.<ext>``. Faults, drawn per request from a seeded RNG:
``fail_rate`` (HTTP 500), ``rate_429`` (HTTP 429 with Retry-After), ``truncate_rate`` (a body cut in
half), ``html_rate`` (HTTP 200 with an HTML error page), ``delay_ms`` (every answer delayed),
``slow_rate`` (an answer delayed by ``slow_ms``, to trip client timeouts).
"""

from __future__ import annotations

import random
import re
import threading
import time
from collections import Counter
from dataclasses import dataclass, field
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer

from .provider import TileProvider
from .sources import TileNotFound
from .tile_math import TileId

_PATH = re.compile(r"^/(\d+)/(\d+)/(\d+)\.([A-Za-z0-9]+)$")
CONTENT_TYPES = {"jpg": "image/jpeg", "jpeg": "image/jpeg", "png": "image/png", "webp": "image/webp"}


@dataclass
class FaultConfig:
    fail_rate: float = 0.0
    rate_429: float = 0.0
    truncate_rate: float = 0.0
    html_rate: float = 0.0
    slow_rate: float = 0.0
    delay_ms: float = 0.0
    slow_ms: float = 3000.0
    retry_after_s: float = 0.0
    seed: int = 0


@dataclass
class ServerLog:
    requests: int = 0
    outcomes: Counter = field(default_factory=Counter)
    paths: list[str] = field(default_factory=list)


class TileServer:
    def __init__(self, provider: TileProvider, ext: str, port: int = 0, faults: FaultConfig | None = None) -> None:
        self.provider, self.ext = provider, ext
        self.faults = faults or FaultConfig()
        self.log = ServerLog()
        self._rng = random.Random(self.faults.seed)
        self._lock = threading.Lock()
        outer = self

        class Handler(BaseHTTPRequestHandler):
            protocol_version = "HTTP/1.1"

            def do_GET(self) -> None:  # noqa: N802
                outer._serve(self)

            def log_message(self, format: str, *args: object) -> None:
                pass

        self.httpd = ThreadingHTTPServer(("127.0.0.1", port), Handler)
        self.httpd.daemon_threads = True
        self._thread = threading.Thread(target=self.httpd.serve_forever, daemon=True)

    @property
    def port(self) -> int:
        return self.httpd.server_address[1]

    @property
    def url_template(self) -> str:
        return f"http://127.0.0.1:{self.port}/{{z}}/{{x}}/{{y}}.{self.ext}"

    def start(self) -> "TileServer":
        self._thread.start()
        return self

    def stop(self) -> None:
        self.httpd.shutdown()
        self.httpd.server_close()

    def __enter__(self) -> "TileServer":
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def _draw(self) -> str:
        f = self.faults
        with self._lock:
            u = self._rng.random()
        edges = [
            ("500", f.fail_rate),
            ("429", f.rate_429),
            ("truncate", f.truncate_rate),
            ("html", f.html_rate),
            ("slow", f.slow_rate),
        ]
        acc = 0.0
        for name, p in edges:
            acc += p
            if u < acc:
                return name
        return "ok"

    def _send(
        self,
        h: BaseHTTPRequestHandler,
        status: int,
        body: bytes,
        ctype: str,
        extra: dict | None = None,
        declared: int | None = None,
    ) -> None:
        h.send_response(status)
        h.send_header("Content-Type", ctype)
        h.send_header("Content-Length", str(declared if declared is not None else len(body)))
        for k, v in (extra or {}).items():
            h.send_header(k, v)
        h.end_headers()
        try:
            h.wfile.write(body)
            h.wfile.flush()
        except (BrokenPipeError, ConnectionResetError):
            pass

    def _serve(self, h: BaseHTTPRequestHandler) -> None:
        with self._lock:
            self.log.requests += 1
            self.log.paths.append(h.path)
        m = _PATH.match(h.path.split("?")[0])
        if self.faults.delay_ms:
            time.sleep(self.faults.delay_ms / 1000.0)
        if not m:
            self._send(h, 404, b"not a tile path", "text/plain")
            return
        outcome = self._draw()
        with self._lock:
            self.log.outcomes[outcome] += 1
        if outcome == "500":
            self._send(h, 500, b"internal error", "text/plain")
            return
        if outcome == "429":
            self._send(h, 429, b"too many requests", "text/plain", {"Retry-After": f"{self.faults.retry_after_s:g}"})
            return
        if outcome == "html":
            self._send(h, 200, b"<html><body>Service temporarily unavailable</body></html>", "text/html")
            return
        if outcome == "slow":
            time.sleep(self.faults.slow_ms / 1000.0)
        tile = TileId(int(m.group(1)), int(m.group(2)), int(m.group(3)))
        try:
            data = self.provider.read(tile)
        except TileNotFound:
            self._send(h, 404, b"no such tile", "text/plain")
            return
        ctype = CONTENT_TYPES.get(self.ext.lower(), "application/octet-stream")
        if outcome == "truncate":
            self._send(h, 200, data[: len(data) // 2], ctype, {"Connection": "close"}, declared=len(data) // 2)
            return
        self._send(h, 200, data, ctype)
