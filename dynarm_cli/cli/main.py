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
COMMAND_MODULES = ("run_cmds", "log_cmds", "sweep_cmds", "robot_cmds", "setup_cmds", "misc_cmds")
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
        # without standalone mode click *returns* the code of a `typer.Exit(n)` (it does not raise)
        code = app(args=argv, standalone_mode=False)
    except DynarmError as exc:
        print(f"dynarm: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        print("dynarm: aborted", file=sys.stderr)
        return 130
    except _click_errors() as exc:
        if type(exc).__name__ == "NoArgsIsHelpError":  # bare `dynarm`: the help, as asked
            exc.show()  # type: ignore[attr-defined]
        else:
            print(f"dynarm: error: {_usage_error_line(exc)}", file=sys.stderr)
        return int(getattr(exc, "exit_code", 2))
    return code if isinstance(code, int) else 0


def _usage_error_line(exc: Exception) -> str:
    """A usage error (bad option value, missing argument...) as one line, like every other error.

    Click's message names the option, the value and the allowed values (``Invalid value for
    '--case': 'E' is not one of 'A', 'B', 'C', 'D'.``); the command's ``--help`` is named after it.
    """
    format_message = getattr(exc, "format_message", None)
    message = format_message() if callable(format_message) else str(exc)
    # typer coerces through pydantic, whose messages start "Value error, "
    line = " ".join(str(message).split()).replace(": Value error, ", ": ")
    ctx = getattr(exc, "ctx", None)
    command_path = getattr(ctx, "command_path", None)
    if command_path:
        line += f" (see: {command_path} --help)"
    return line


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())
