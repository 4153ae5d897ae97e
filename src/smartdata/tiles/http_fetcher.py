"""The polite HTTP tile fetcher: the only module that downloads tiles.

* one ``requests.Session`` with a connection pool sized to the worker count;
* concurrency bounded by a thread pool (``workers``) and a global rate limit (``rate_limit_rps``);
* retries with exponential backoff and jitter on 429, 5xx, timeouts, connection errors, truncated or
  non-image bodies, honouring Retry-After; at most ``policy.max_attempts`` tries per tile, never endless;
* a 429 slows the whole pool, not one thread: the shared rate limiter pauses every thread for the
  Retry-After (or backoff) delay and halves its rate (at most once a second, so one burst of 429s counts
  once), which then recovers by 10 % per successful tile back to ``rate_limit_rps``;
* 401/403 stop the whole run at once (``AuthError``); 404 marks the tile missing;
* a source that answers nothing but errors to the first ``FAIL_FAST_AFTER`` tiles of a build's prefetch (a wrong URL
  template, tileset or zoom; a server that is down) stops the prefetch with one ``SourceError`` naming the
  source, its commonest answer and an example tile, instead of trying every tile of every frame;
* each response validated: status, content type, decodes as an image of the expected size;
* URLs are redacted in every log line and message (and urllib3's own debug log is filtered).
"""

from __future__ import annotations

import logging
import random
import threading
import time
from collections import Counter
from concurrent.futures import FIRST_EXCEPTION, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Callable, Iterable

import requests
from requests.adapters import HTTPAdapter

from ..errors import AuthError, CacheMissError, NetworkError, SourceError
from ..retry_policy import RETRYABLE_STATUS, RetryPolicy, parse_retry_after
from .cache import TileCache
from .image_check import decode_tile
from .redact import redact_text, redact_url
from .sources import TileNotFound, XYZTemplateSource
from .tile_math import TileId

log = logging.getLogger("smartdata.tiles")
FAIL_FAST_AFTER = 16  # tiles answered, none of them with an image: the source is wrong or down


class _RedactFilter(logging.Filter):
    def filter(self, record: logging.LogRecord) -> bool:
        record.msg = redact_text(str(record.msg))
        if record.args:
            record.args = tuple(redact_text(str(a)) if isinstance(a, str) else a for a in record.args)
        return True


for _name in ("urllib3.connectionpool", "urllib3", "requests"):
    logging.getLogger(_name).addFilter(_RedactFilter())


class RateLimiter:
    """At most ``rate_per_s`` acquisitions per second across threads (evenly spaced), slowed by ``slow_down``."""

    MIN_THROTTLED_INTERVAL_S = 0.05  # an unlimited pool that hits a 429 runs at ≤ 20 requests/s until it recovers
    MAX_INTERVAL_S = 10.0

    def __init__(
        self,
        rate_per_s: float,
        clock: Callable[[], float] = time.monotonic,
        sleep: Callable[[float], None] = time.sleep,
    ) -> None:
        self.base_interval_s = 1.0 / rate_per_s if rate_per_s > 0 else 0.0
        self.interval_s = self.base_interval_s
        self._next = 0.0
        self._last_slow_down = float("-inf")
        self._lock = threading.Lock()
        self._clock, self._sleep = clock, sleep

    def acquire(self) -> None:
        with self._lock:
            now = self._clock()
            slot = max(now, self._next)
            self._next = slot + self.interval_s
        if slot > now:
            self._sleep(slot - now)

    def slow_down(self, pause_s: float) -> None:
        """A 429: no thread starts a request for ``pause_s``, then the pool runs at half its rate (once a second at "
        "most)."""
        with self._lock:
            now = self._clock()
            self._next = max(self._next, now + pause_s)
            if now - self._last_slow_down >= 1.0:
                self._last_slow_down = now
                self.interval_s = min(max(2 * self.interval_s, self.MIN_THROTTLED_INTERVAL_S), self.MAX_INTERVAL_S)

    def recover(self) -> None:
        """A success: 10 % closer to the configured rate."""
        with self._lock:
            if self.interval_s > self.base_interval_s:
                self.interval_s = max(self.base_interval_s, self.interval_s * 0.9)
                if self.interval_s < self.MIN_THROTTLED_INTERVAL_S and self.base_interval_s == 0.0:
                    self.interval_s = 0.0


@dataclass
class FetchReport:
    requested: int = 0
    from_cache: int = 0
    downloaded: int = 0
    missing: list[TileId] = field(default_factory=list)
    failed: list[tuple[TileId, str]] = field(default_factory=list)
    retries: int = 0
    status_counts: Counter = field(default_factory=Counter)

    @property
    def ok(self) -> bool:
        return not self.failed


class TileFetcher:
    def __init__(
        self,
        source: XYZTemplateSource,
        cache: TileCache | None,
        *,
        workers: int = 8,
        rate_limit_rps: float = 20.0,
        timeout_s: float = 15.0,
        policy: RetryPolicy | None = None,
        cache_only: bool = False,
        sleep: Callable[[float], None] = time.sleep,
        user_agent: str = "smart-map-prior/0.1 (+https://github.com/; tile fetcher)",
    ) -> None:
        self.source, self.cache = source, cache
        self.workers = max(1, workers)
        self.timeout_s = timeout_s
        self.policy = policy or RetryPolicy()
        self.cache_only = cache_only
        self.sleep = sleep
        self.limiter = RateLimiter(rate_limit_rps, sleep=sleep)
        self.session = requests.Session()
        adapter = HTTPAdapter(pool_connections=self.workers, pool_maxsize=self.workers, max_retries=0)
        self.session.mount("http://", adapter)
        self.session.mount("https://", adapter)
        self.session.headers.update({"User-Agent": user_agent, **source.headers})
        self._lock = threading.Lock()
        self.report = FetchReport()
        self._rng = random.Random(0)
        self._stop = threading.Event()  # set when a prefetch gives up: tiles in flight stop retrying

    # -- one tile -------------------------------------------------------------------------------
    def get(self, tile: TileId) -> bytes:
        if self.cache is not None:
            data = self.cache.get(tile)
            if data is not None:
                with self._lock:
                    self.report.from_cache += 1
                return data
        if self.cache_only:
            exc = CacheMissError(
                f"tile {tile.z}/{tile.x}/{tile.y} of {self.source.name} not in the cache (cache-only mode)"
            )
            exc.tile = tile  # the build replaces this message with the server's answer during prefetch
            raise exc
        data = self._download(tile)
        if self.cache is not None:
            self.cache.put(tile, data)
        with self._lock:
            self.report.downloaded += 1
        return data

    def _download(self, tile: TileId) -> bytes:
        url = self.source.url_for(tile)
        shown = redact_url(url)
        last = ""
        for attempt in range(1, self.policy.max_attempts + 1):
            retry_after = None
            self.limiter.acquire()
            try:
                resp = self.session.get(url, timeout=self.timeout_s)
                body = resp.content
            except (requests.Timeout, requests.ConnectionError, requests.exceptions.ChunkedEncodingError) as exc:
                last = type(exc).__name__
                status = None
            else:
                status = resp.status_code
                with self._lock:
                    self.report.status_counts[status] += 1
                if status == 200:
                    ctype = resp.headers.get("Content-Type", "")
                    if not (ctype.startswith("image/") or ctype in ("", "application/octet-stream")):
                        last = f"content type {ctype!r} is not an image"
                    elif decode_tile(body, self.source.tile_size_px) is None:
                        last = f"body of {len(body)} bytes is not a complete {self.source.tile_size_px}-px image"
                    else:
                        self.limiter.recover()
                        return body
                elif status in (401, 403):
                    raise AuthError(
                        f"{shown}: HTTP {status}, the server refused the credentials; check the access token "
                        "(MAPBOX_ACCESS_TOKEN for Mapbox) and its scopes"
                    )
                elif status == 404:
                    raise TileNotFound(f"{shown}: HTTP 404, no such tile")
                elif status in RETRYABLE_STATUS:
                    last = f"HTTP {status}"
                    retry_after = parse_retry_after(resp.headers.get("Retry-After"))
                else:
                    raise SourceError(f"{shown}: HTTP {status}; check the source URL template")
            if attempt == self.policy.max_attempts or self._stop.is_set():
                break
            delay = self.policy.delay_s(attempt, retry_after, self._rng)
            with self._lock:
                self.report.retries += 1
            log.info("tile %s/%s/%s: %s, retry %d in %.2f s (%s)", tile.z, tile.x, tile.y, last, attempt, delay, shown)
            if status == 429:
                self.limiter.slow_down(delay)  # the next acquire() of every thread waits out the pause
            else:
                self.sleep(delay)
        err = NetworkError(f"{shown}: gave up after {self.policy.max_attempts} attempts ({last})")
        err.answer = last  # what the server answered, for the prefetch's fail-fast summary
        raise err

    # -- many tiles -----------------------------------------------------------------------------
    def prefetch(
        self,
        tiles: Iterable[TileId],
        on_done: Callable[[int], None] | None = None,
        fail_fast_after: int | None = None,
    ) -> FetchReport:
        """Make every tile available in the cache; 401/403 abort at once, other failures are listed. With
        ``fail_fast_after`` (a build passes ``FAIL_FAST_AFTER``), that many answers without one image stop it."""
        unique = sorted(set(tiles))
        todo = [t for t in unique if self.cache is None or not self.cache.has(t)]
        self.report.requested += len(unique)
        self.report.from_cache += len(unique) - len(todo)
        if self.cache_only and todo:
            raise CacheMissError(
                f"{len(todo)} of {len(unique)} tiles of {self.source.name} are not in the cache (cache-only mode)"
            )

        abort = self._stop
        abort.clear()
        answers: Counter = Counter()  # answers to the tiles fetched so far ("ok" for an image)
        first_failure: list[TileId] = []

        def note(t: TileId, answer: str) -> None:
            with self._lock:
                answers[answer] += 1
                if answer != "ok" and not first_failure:
                    first_failure.append(t)
                n = sum(answers.values())
                dead = fail_fast_after is not None and n >= fail_fast_after and not answers["ok"]
            if dead and not abort.is_set():
                abort.set()
                common, k = answers.most_common(1)[0]
                e = first_failure[0]
                raise SourceError(
                    f"imagery source {redact_text(self.source.display_template)} answered {common} to "
                    f"{'each' if k == n else f'{k}'} of its first {n} tile requests and no image to any (e.g. tile "
                    f"{e.z}/{e.x}/{e.y}); fix [imagery] source (URL template, tileset, zoom) or retry when it is up"
                )

        def one(t: TileId) -> None:
            if abort.is_set():
                return
            try:
                self.get(t)
                note(t, "ok")
            except AuthError:
                abort.set()
                raise
            except TileNotFound:
                with self._lock:
                    self.report.missing.append(t)
                note(t, "HTTP 404 (no such tile)")
            except NetworkError as exc:
                with self._lock:
                    self.report.failed.append((t, str(exc)))
                note(t, getattr(exc, "answer", "") or "errors")
            finally:
                if on_done:
                    on_done(1)

        with ThreadPoolExecutor(self.workers) as pool:
            futures = [pool.submit(one, t) for t in todo]
            done, pending = wait(futures, return_when=FIRST_EXCEPTION)
            for f in done:
                if (err := f.exception()) is not None:
                    for p in pending:
                        p.cancel()
                    raise err
        return self.report
