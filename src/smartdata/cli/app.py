"""The ``smart`` console script."""

from __future__ import annotations

import sys

import typer

from smartmodel.errors import SmartModelError

from ..errors import SmartDataError
from . import av2_cmd

app = typer.Typer(help="smart: map priors for lane-graph perception (SMART).", no_args_is_help=True, pretty_exceptions_enable=False)
app.add_typer(av2_cmd.app, name="av2")


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="Show tracebacks.")) -> None:
    """(--debug is read by ``main`` before typer runs, so that it also covers errors raised while parsing.)"""


def _register() -> None:
    """Every sub-command group, in one place (smartmodel's commands import torch only when they run)."""
    from smartmodel.cli import register

    from . import baseline_cmd, dataset_cmd, sat_cmd, sd_cmd, sim_cmd, tiles_cmd

    for module, name in ((sd_cmd, "sd"), (sat_cmd, "sat"), (tiles_cmd, "tiles"), (sim_cmd, "sim"), (dataset_cmd, "dataset"), (baseline_cmd, "baseline")):
        app.add_typer(module.app, name=name)
    register(app)


_register()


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
