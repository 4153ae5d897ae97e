"""The ``smart`` console script and its one error path.

* usage errors (unknown option or command, a missing or malformed value): click's usage message, exit 2;
* expected errors (``SmartDataError``, ``SmartModelError``): one line on stderr naming the file and the problem,
  exit 2 (``--debug`` before the sub-command shows the traceback);
* Ctrl-C: "interrupted", exit 130 (every command writes its files atomically, so nothing is left half-written);
* a full disk or a file-size limit (ENOSPC, EDQUOT, EFBIG; SIGXFSZ is ignored so that the write fails instead of
  killing the process): one line naming the file when the writer knows it, exit 2; earlier files stay intact;
* anything else is a bug: one line, exit 1 (``--debug`` for the traceback).

Sub-commands are imported only when they run (``COMMANDS``): ``smart eval`` loads the evaluator, not the dataset
builder; ``smart --help`` and unknown commands load them all, so that click can list them.
"""

from __future__ import annotations

import importlib
import signal
import sys

import typer

from smartdata import ctrl_c_latch
from smartdata.atomic import disk_full_problem, remove_own_temps
from smartdata.errors import SmartDataError

from ..errors import SmartModelError

try:  # typer ≥ 0.2x bundles its own click; older releases use the click package
    from typer._click.exceptions import ClickException
except ImportError:  # pragma: no cover
    from click.exceptions import ClickException  # type: ignore[assignment]  # same role, the other package's class

INTERRUPTED = 130

# command name → (module, attribute): a typer group (``app``) or a single command function
COMMANDS = {
    "av2": ("smartdata.cli.av2_cmd", "app"),
    "hdmap": ("smartdata.cli.hdmap_cmd", "app"),
    "sd": ("smartdata.cli.sd_cmd", "app"),
    "sat": ("smartdata.cli.sat_cmd", "app"),
    "tiles": ("smartdata.cli.tiles_cmd", "app"),
    "sim": ("smartdata.cli.sim_cmd", "app"),
    "dataset": ("smartdata.cli.dataset_cmd", "app"),
    "baseline": ("smartmodel.cli.baseline_cmd", "app"),
    "eval": ("smartmodel.cli.eval_cmd", "eval_cmd"),
    "convert": ("smartmodel.cli.convert_cmd", "convert_cmd"),
    "train": ("smartmodel.cli.train_cmd", "train_cmd"),
    "calibrate": ("smartmodel.cli.train_cmd", "calibrate_cmd"),
    "predict": ("smartmodel.cli.predict_cmd", "predict_cmd"),
    "show-pred": ("smartmodel.cli.predict_cmd", "show_pred_cmd"),
    "priors": ("smartmodel.cli.priors_cmd", "app"),
}


def build_app(only: str | None = None) -> typer.Typer:
    """The app with every sub-command, or with ``only`` that one (when it is a known command)."""
    app = typer.Typer(
        help="smart: map priors for lane-graph perception (SMART).",
        no_args_is_help=True,
        pretty_exceptions_enable=False,
        rich_markup_mode=None,
    )

    @app.callback()
    def _root(debug: bool = typer.Option(False, "--debug", help="Show tracebacks.")) -> None:
        """(--debug is read by ``main`` before typer runs, so that it also covers errors raised while parsing.)"""

    names = [only] if only in COMMANDS else list(COMMANDS)
    for name in names:
        module, attr = COMMANDS[name]
        obj = getattr(importlib.import_module(module), attr)
        if isinstance(obj, typer.Typer):
            app.add_typer(obj, name=name)
        else:
            app.command(name)(obj)
    return app


def _command_of(args: list[str]) -> str | None:
    for a in args:
        if not a.startswith("-"):
            return a
    return None


def _interrupted() -> None:
    remove_own_temps()  # also one made in the instant before its writer's cleanup was in place
    print("interrupted", file=sys.stderr)


def main(argv: list[str] | None = None) -> None:
    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args
    if hasattr(signal, "SIGXFSZ"):
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # over ``ulimit -f``: a write error (EFBIG), not a core dump
    ctrl_c_latch.install()  # a Ctrl-C whose KeyboardInterrupt a finaliser swallowed still stops the next commit
    try:
        code = build_app(_command_of(args))(args=args, prog_name="smart", standalone_mode=False)
    except (SmartDataError, SmartModelError) as exc:
        if debug:
            raise
        print(f"error: {exc}".replace("\n", " "), file=sys.stderr)
        sys.exit(2)
    except ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except (KeyboardInterrupt, typer.Abort):
        _interrupted()
        sys.exit(INTERRUPTED)
    except typer.Exit as exc:
        sys.exit(exc.exit_code)
    except Exception as exc:
        if debug:
            raise
        problem = disk_full_problem(exc)
        if problem is not None:
            where = getattr(exc, "filename", None)
            named = f"{where}: " if where else ""
            print(f"error: {named}{problem} while writing; free space and rerun", file=sys.stderr)
            sys.exit(2)
        message = f"error: internal error {type(exc).__name__}: {exc} (rerun with --debug for the traceback)"
        print(message.replace("\n", " "), file=sys.stderr)
        sys.exit(1)
    if isinstance(code, int) and code:  # typer turns Ctrl-C into Exit(130) and returns the code here
        if code == INTERRUPTED:
            _interrupted()
        sys.exit(code)
