"""A 429 slows the whole fetch pool (shared limiter), and the pool recovers its configured rate."""

import threading

from smartdata.tiles.http_fetcher import RateLimiter


def test_a_429_pauses_every_thread_and_halves_the_rate():
    now = [100.0]
    slept: list[float] = []
    lock = threading.Lock()

    def sleep(s: float) -> None:
        with lock:
            slept.append(s)

    lim = RateLimiter(10.0, clock=lambda: now[0], sleep=sleep)
    lim.acquire()
    lim.slow_down(2.0)  # one thread saw a 429 with Retry-After: 2
    threads = [threading.Thread(target=lim.acquire) for _ in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    waits = sorted(slept)
    assert len(waits) == 4 and waits[0] >= 2.0 - 1e-9  # no thread starts during the pause
    gaps = [b - a for a, b in zip(waits, waits[1:])]
    assert all(abs(g - 0.2) < 1e-9 for g in gaps)  # then 5 requests/s instead of 10
    lim.slow_down(0.0)  # more 429s of the same burst (same second) do not halve it again
    assert abs(lim.interval_s - 0.2) < 1e-9
    for _ in range(200):
        lim.recover()
    assert lim.interval_s == lim.base_interval_s == 0.1


def test_an_unlimited_pool_is_throttled_by_a_429_then_unthrottled():
    lim = RateLimiter(0.0, clock=lambda: 0.0, sleep=lambda s: None)
    lim.slow_down(0.0)
    assert lim.interval_s == RateLimiter.MIN_THROTTLED_INTERVAL_S
    for _ in range(50):
        lim.recover()
    assert lim.interval_s == 0.0
