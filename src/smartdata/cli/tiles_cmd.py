"""``smart tiles serve``: any tile source over HTTP on 127.0.0.1, with optional faults."""

from __future__ import annotations

import signal
import sys
import threading

import typer

from ..tiles.loopback_server import FaultConfig, TileServer
from ..tiles.provider import open_tile_provider

app = typer.Typer(help="Tile sources and the loopback tile server.", no_args_is_help=True)


@app.command("serve")
def serve_cmd(
    source: str = typer.Argument(
        ..., help="A tile folder, an .mbtiles file, or an XYZ template / mapbox (proxied through the cache)."
    ),
    port: int = typer.Option(0, "--port", help="Port on 127.0.0.1 (0 picks a free one)."),
    fail_rate: float = typer.Option(0.0, "--fail-rate", help="Fraction of requests answered HTTP 500."),
    rate_429: float = typer.Option(
        0.0, "--rate-429", help="Fraction answered HTTP 429 (Retry-After: --retry-after-s)."
    ),
    truncate_rate: float = typer.Option(0.0, "--truncate-rate", help="Fraction answered with a truncated body."),
    html_rate: float = typer.Option(
        0.0, "--html-rate", help="Fraction answered with an HTML page instead of an image."
    ),
    delay_ms: float = typer.Option(0.0, "--delay-ms", help="Delay before every answer."),
    retry_after_s: float = typer.Option(0.0, "--retry-after-s", help="Retry-After sent with 429."),
    seed: int = typer.Option(0, "--seed", help="Seed of the fault draws."),
) -> None:
    """Serve tiles; prints the URL template as the first line on stdout, then serves until interrupted."""
    provider = open_tile_provider(source)
    ext = provider.ext
    faults = FaultConfig(
        fail_rate, rate_429, truncate_rate, html_rate, 0.0, delay_ms, retry_after_s=retry_after_s, seed=seed
    )
    server = TileServer(provider, ext, port, faults).start()
    sys.stdout.write(server.url_template + "\n")
    sys.stdout.flush()
    stop = threading.Event()
    signal.signal(signal.SIGTERM, lambda *a: stop.set())
    try:
        stop.wait()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
