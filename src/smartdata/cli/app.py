"""The ``smart`` console script."""

from __future__ import annotations

import sys

import typer

from smartmodel.errors import SmartModelError

from ..errors import SmartDataError
from . import av2_cmd
from .common import STATE

app = typer.Typer(help="smart: map priors for lane-graph perception (SMART).", no_args_is_help=True, pretty_exceptions_enable=False)
app.add_typer(av2_cmd.app, name="av2")


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="Show tracebacks.")) -> None:
    STATE["debug"] = debug


def _register_optional() -> None:
    """Sub-commands of other modules register themselves here (kept in one place)."""
    import importlib

    for mod, name in (
        ("smartdata.cli.sd_cmd", "sd"),
        ("smartdata.cli.sat_cmd", "sat"),
        ("smartdata.cli.tiles_cmd", "tiles"),
        ("smartdata.cli.sim_cmd", "sim"),
        ("smartdata.cli.dataset_cmd", "dataset"),
        ("smartdata.cli.baseline_cmd", "baseline"),
    ):
        try:
            module = importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name == mod:
                continue
            raise
        app.add_typer(module.app, name=name)
    for mod in ("smartmodel.cli",):
        try:
            module = importlib.import_module(mod)
        except ModuleNotFoundError as exc:
            if exc.name == mod:
                continue
            raise
        module.register(app)


_register_optional()


def main(argv: list[str] | None = None) -> None:
    """Entry point: one line on stderr and exit status 2 for every expected error."""
    debug = "--debug" in (argv if argv is not None else sys.argv[1:])
    try:
        app(args=argv, standalone_mode=False)
    except (SmartDataError, SmartModelError) as exc:
        if debug:
            raise
        print(f"error: {exc}".replace("\n", " "), file=sys.stderr)
        sys.exit(2)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except Exception as exc:  # click usage errors and the like
        import click

        if isinstance(exc, click.exceptions.ClickException):
            exc.show()
            sys.exit(exc.exit_code)
        if isinstance(exc, click.exceptions.Abort):
            sys.exit(130)
        if debug:
            raise
        print(f"error: internal error {type(exc).__name__}: {exc} (rerun with --debug for the traceback)", file=sys.stderr)
        sys.exit(1)
