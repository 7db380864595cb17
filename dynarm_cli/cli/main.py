"""The ``dynarm`` command.

The CLI owns output, logging and progress bars; library modules never print or exit. One error
boundary (:func:`main`) turns every :class:`~dynarm_cli.errors.DynarmError` into a single line on
stderr and a non-zero exit; any other exception is a bug and keeps its traceback. Heavy imports
(pinocchio, qpsolvers, dartpy, matplotlib) happen inside the commands so ``dynarm --help`` is fast.
"""

from __future__ import annotations

import importlib
import sys

import typer

from dynarm_cli.cli.app import app
from dynarm_cli.errors import DynarmError

#: Command modules, imported for their registration on ``app``, in the order of ``--help``.
COMMAND_MODULES = ("run_cmds", "log_cmds", "sweep_cmds", "robot_cmds", "misc_cmds")
for _module in COMMAND_MODULES:
    importlib.import_module(f"dynarm_cli.cli.{_module}")

__all__ = ["app", "entry", "main"]


def _click_errors() -> tuple[type[Exception], ...]:
    """Click's usage-error class(es): typer may vendor its own copy of click."""
    found: list[type[Exception]] = []
    try:
        from typer._click.exceptions import ClickException as Vendored

        found.append(Vendored)
    except ImportError:
        pass
    try:
        import click

        found.append(click.ClickException)
    except ImportError:
        pass
    return tuple(found)


def main(argv: list[str] | None = None) -> int:
    """Entry point with the single error boundary; returns the exit code."""
    try:
        app(args=argv, standalone_mode=False)
    except DynarmError as exc:
        print(f"dynarm: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        print("dynarm: aborted", file=sys.stderr)
        return 130
    except _click_errors() as exc:
        exc.show()  # type: ignore[attr-defined]
        return int(getattr(exc, "exit_code", 2))
    return 0


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())
