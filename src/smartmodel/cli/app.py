"""The ``smart`` console script and its one error path.

* usage errors (unknown option or command, a missing or malformed value): click's usage message, exit 2;
* expected errors (``SmartDataError``, ``SmartModelError``): one line on stderr naming the file and the problem,
  exit 2 (``--debug`` before the sub-command shows the traceback);
* Ctrl-C: "interrupted", exit 130 (every command writes its files atomically, so nothing is left half-written);
* anything else is a bug: one line, exit 1 (``--debug`` for the traceback).
"""

from __future__ import annotations

import sys

import typer

from smartdata.cli import av2_cmd, baseline_cmd, dataset_cmd, hdmap_cmd, sat_cmd, sd_cmd, sim_cmd, tiles_cmd
from smartdata.errors import SmartDataError

from ..errors import SmartModelError
from . import eval_cmd, predict_cmd, priors_cmd, train_cmd

try:  # typer ≥ 0.2x bundles its own click; older releases use the click package
    from typer._click.exceptions import ClickException
except ImportError:  # pragma: no cover
    from click.exceptions import ClickException

INTERRUPTED = 130

app = typer.Typer(
    help="smart: map priors for lane-graph perception (SMART).",
    no_args_is_help=True,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,
)


@app.callback()
def _root(debug: bool = typer.Option(False, "--debug", help="Show tracebacks.")) -> None:
    """(--debug is read by ``main`` before typer runs, so that it also covers errors raised while parsing.)"""


for _module, _name in (
    (av2_cmd, "av2"),
    (sd_cmd, "sd"),
    (sat_cmd, "sat"),
    (tiles_cmd, "tiles"),
    (sim_cmd, "sim"),
    (dataset_cmd, "dataset"),
    (hdmap_cmd, "hdmap"),
    (baseline_cmd, "baseline"),
    (priors_cmd, "priors"),
):
    app.add_typer(_module.app, name=_name)
app.command("eval")(eval_cmd.eval_cmd)
app.command("train")(train_cmd.train_cmd)
app.command("calibrate")(train_cmd.calibrate_cmd)
app.command("predict")(predict_cmd.predict_cmd)
app.command("show-pred")(predict_cmd.show_pred_cmd)


def main(argv: list[str] | None = None) -> None:
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    try:
        code = app(args=args, prog_name="smart", standalone_mode=False)
    except (SmartDataError, SmartModelError) as exc:
        if debug:
            raise
        print(f"error: {exc}".replace("\n", " "), file=sys.stderr)
        sys.exit(2)
    except ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except (KeyboardInterrupt, typer.Abort):
        print("interrupted", file=sys.stderr)
        sys.exit(INTERRUPTED)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except Exception as exc:
        if debug:
            raise
        print(
            f"error: internal error {type(exc).__name__}: {exc} (rerun with --debug for the traceback)".replace(
                "\n", " "
            ),
            file=sys.stderr,
        )
        sys.exit(1)
    if isinstance(code, int) and code:  # typer turns Ctrl-C into Exit(130) and returns the code here
        if code == INTERRUPTED:
            print("interrupted", file=sys.stderr)
        sys.exit(code)
