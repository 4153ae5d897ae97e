"""The Overpass API as a road source: one bbox query with ``out geom``, cached on disk by query hash.

Polite by construction: responses are cached (``cache/overpass/<sha256>.json``, atomic writes, verified
on read), so a region is asked for once; 429 and 504 (and other transient failures) back off
exponentially, honouring Retry-After; a cache-only mode never touches the network. The query is the
only thing sent; the server's "remark" runtime errors are errors, never cached.
"""

from __future__ import annotations

import hashlib
import json
import random
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np
import requests

from ..atomic import atomic_write_text
from ..errors import CacheMissError, NetworkError, SourceError
from ..retry_policy import RETRYABLE_STATUS, RetryPolicy, parse_retry_after
from .road import RoadRecord, RoadSet, SkippedWay

DEFAULT_OVERPASS_URL = "https://overpass-api.de/api/interpreter"


def bbox_query(south: float, west: float, north: float, east: float, timeout_s: int = 90) -> str:
    return f'[out:json][timeout:{timeout_s}];way["highway"]({south:.7f},{west:.7f},{north:.7f},{east:.7f});out geom;'


@dataclass
class OverpassStats:
    requests: int = 0
    cache_hits: int = 0
    retries: int = 0


@dataclass
class OverpassSource:
    url: str = DEFAULT_OVERPASS_URL
    cache_dir: Path = Path("cache/overpass")
    cache_only: bool = False
    timeout_s: float = 120.0
    policy: RetryPolicy = field(default_factory=RetryPolicy)
    sleep: Callable[[float], None] = time.sleep
    session: requests.Session | None = None
    stats: OverpassStats = field(default_factory=OverpassStats)

    def _cache_path(self, query: str) -> Path:
        digest = hashlib.sha256(f"{self.url}\n{query}".encode()).hexdigest()
        return Path(self.cache_dir) / f"{digest}.json"

    def fetch_bbox(self, south: float, west: float, north: float, east: float) -> RoadSet:
        query = bbox_query(south, west, north, east)
        return parse_overpass_json(self._fetch(query), f"overpass:{self.url}")

    def _fetch(self, query: str) -> dict:
        path = self._cache_path(query)
        if path.is_file():
            try:
                data = json.loads(path.read_text())
                if isinstance(data, dict) and "elements" in data:
                    self.stats.cache_hits += 1
                    return data
            except (OSError, ValueError):
                pass
            path.unlink(missing_ok=True)  # corrupt cache entry: fetch again
        if self.cache_only:
            raise CacheMissError(
                f"Overpass response not in the cache {self.cache_dir} (cache-only mode): run once without --cache-only"
            )
        data = self._post(query)
        atomic_write_text(path, json.dumps(data))
        return data

    def _post(self, query: str) -> dict:
        session = self.session or requests.Session()
        last = ""
        for attempt in range(1, self.policy.max_attempts + 1):
            retry_after = None
            self.stats.requests += 1
            try:
                resp = session.post(self.url, data={"data": query}, timeout=self.timeout_s)
            except (requests.ConnectionError, requests.Timeout) as exc:
                last = f"{type(exc).__name__}"
            else:
                if resp.status_code == 200:
                    try:
                        data = resp.json()
                    except ValueError:
                        last = "response is not JSON"
                    else:
                        remark = str(data.get("remark", "")) if isinstance(data, dict) else ""
                        if isinstance(data, dict) and "elements" in data and "error" not in remark.lower():
                            return data
                        last = f"server error: {remark[:200] or 'no elements'}"
                elif resp.status_code in RETRYABLE_STATUS:
                    last = f"HTTP {resp.status_code}"
                    retry_after = parse_retry_after(resp.headers.get("Retry-After"))
                else:
                    raise SourceError(
                        f"Overpass at {self.url} answered HTTP {resp.status_code}: check the URL and the query"
                    )
            if attempt == self.policy.max_attempts:
                break
            self.stats.retries += 1
            self.sleep(self.policy.delay_s(attempt, retry_after, random.Random(attempt)))
        raise NetworkError(
            f"cannot get an answer from Overpass at {self.url} after {self.policy.max_attempts} attempts ({last}); "
            "offline? use a local OSM extract, or --cache-only with a filled cache"
        )


def parse_overpass_json(data: dict, source: str) -> RoadSet:
    records: list[RoadRecord] = []
    skipped: list[SkippedWay] = []
    for el in data.get("elements", []):
        if el.get("type") != "way":
            continue
        tags = {str(k): str(v) for k, v in (el.get("tags") or {}).items()}
        if "highway" not in tags:
            continue
        geom = el.get("geometry") or []
        if any(g is None for g in geom):
            skipped.append(SkippedWay(int(el["id"]), "node locations missing in the Overpass geometry"))
            continue
        if len(geom) < 2:
            skipped.append(SkippedWay(int(el["id"]), f"only {len(geom)} node(s)"))
            continue
        records.append(
            RoadRecord(int(el["id"]), np.array([[g["lon"], g["lat"]] for g in geom], dtype=np.float64), tags)
        )
    return RoadSet(records, skipped, source)
