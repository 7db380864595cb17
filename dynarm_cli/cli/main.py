"""The ``dynarm`` command.

The CLI owns output, logging and progress bars; library modules never print or exit. One error
boundary (:func:`main`) turns every :class:`~dynarm_cli.errors.DynarmError` into a single line on
stderr and a non-zero exit; any other exception is a bug and keeps its traceback. Heavy imports
(pinocchio, qpsolvers, dartpy, matplotlib) happen inside the commands so ``dynarm --help`` is fast.

SIGINT and SIGTERM take the same orderly path (:func:`dynarm_cli.interrupts.handle_signals`): an
:class:`~dynarm_cli.interrupts.Interrupted` unwinds the command (temporary files removed, a run's
partial log closed), and the boundary prints one line, ``dynarm: interrupted (SIGINT) at t =
1.234 s; partial log kept: DIR/sim.partial.mcap (1235 steps)`` or ``dynarm: interrupted
(SIGTERM); nothing written``, and returns 130 / 143.
"""

from __future__ import annotations

import importlib
import signal
import sys

import typer

from dynarm_cli.cli.app import app
from dynarm_cli.errors import DynarmError
from dynarm_cli.interrupts import (
    HANDLED_SIGNALS,
    Interrupted,
    exception_notes,
    handle_signals,
    interrupt_in_chain,
    received_signal,
)
from dynarm_cli.log.atomic import Committed, recorded_outputs

#: Command modules, imported for their registration on ``app``, in the order of ``--help``.
COMMAND_MODULES = (
    "run_cmds",
    "log_cmds",
    "animate_cmds",
    "sweep_cmds",
    "tune_cmds",
    "design_cmds",
    "robot_cmds",
    "setup_cmds",
    "misc_cmds",
)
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
    with handle_signals(), recorded_outputs() as written:
        try:
            code = _run(argv)
        except BaseException as exc:
            interrupted = interrupt_in_chain(exc)
            if interrupted is None:
                # an interrupt raised inside a C extension can come out as another error with
                # the Interrupted lost (matplotlib's path code turns it into "ValueError:
                # Invalid affine transformation matrix"): the signal still decides
                signum = received_signal()
                if signum is None:
                    raise
                interrupted = Interrupted(signum)
            # an interrupt, or an error of a clean-up it caused: the interrupt is the outcome
            print(interrupted_line(interrupted, written), file=sys.stderr)
            return interrupted.exit_code
        signum = received_signal()
        if signum is not None:  # the Interrupted was swallowed below us: still not a success
            swallowed = Interrupted(signum)
            print(interrupted_line(swallowed, written), file=sys.stderr)
            return swallowed.exit_code
        return code


def _run(argv: list[str] | None) -> int:
    """The command, with every expected outcome turned into an exit code (and one line)."""
    try:
        # without standalone mode click *returns* the code of a `typer.Exit(n)` (it does not raise)
        code = app(args=argv, standalone_mode=False)
    except DynarmError as exc:
        if interrupt_in_chain(exc) is not None:  # raised by a clean-up after an interrupt
            raise
        print(f"dynarm: error: {'; '.join([str(exc), *exception_notes(exc)])}", file=sys.stderr)
        return exc.exit_code
    except typer.Exit as exc:
        if isinstance(exc.__cause__, KeyboardInterrupt):  # typer's silent Exit(130) of a Ctrl-C
            raise Interrupted(2) from exc.__cause__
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


def interrupted_line(exc: Interrupted, written: list[Committed], most: int = 3) -> str:
    """The one line of an interrupted command: the signal, the time of the last step kept, the
    partial log (the writer's note) and the complete files written before the interrupt."""
    line = f"dynarm: interrupted ({exc.signal_name})"
    if exc.at_time is not None:
        line += f" at t = {exc.at_time:.3f} s"
    parts = exception_notes(exc)
    complete = list(dict.fromkeys(str(c.path) for c in written if not c.partial))  # once each
    if complete:
        shown = ", ".join(complete[:most])
        more = f" and {len(complete) - most} more" if len(complete) > most else ""
        parts.append(f"complete files written before it: {shown}{more}")
    return f"{line}; {'; '.join(parts) or 'nothing written'}"


def entry() -> None:
    """Console-script entry point.

    Once :func:`main` has returned, the outcome is decided and its files are in place: a SIGINT /
    SIGTERM during the interpreter's shutdown is ignored, so the exit code is the command's (not
    a silent -15 after a finished run).

    Every command then skips the interpreter's teardown (:func:`exit_now`): with the pipeline,
    numba, matplotlib and Dask loaded, freeing the modules and the data takes 0.4–2 s of a busy
    machine — longer than the 2 s an interrupt may take, and a fifth of ``dynarm run``'s time —
    and changes nothing: the command has already closed its files, its workers and its
    clusters.
    """
    code = main()
    for s in HANDLED_SIGNALS:
        signal.signal(s, signal.SIG_IGN)
    exit_now(code)


#: Exit codes of an interrupted command: 128 + the signal.
INTERRUPTED_CODES = frozenset(128 + int(s) for s in HANDLED_SIGNALS)


def exit_now(code: int) -> None:
    """Flush the standard streams and the log handlers, then end the process with ``code``
    without the interpreter's teardown (``os._exit``).

    multiprocessing's finalizers of priority >= 0 still run (what its exit hook runs first):
    they release the semaphores of the queues a Dask nanny left, which the resource tracker
    would otherwise report as leaked on stderr once this process is gone.
    """
    import contextlib
    import logging
    import os

    mp_util = sys.modules.get("multiprocessing.util")
    run_finalizers = getattr(mp_util, "_run_finalizers", None)  # private API, hence the guard
    if callable(run_finalizers):
        with contextlib.suppress(Exception):
            run_finalizers(0)
    logging.shutdown()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError):  # closed, a broken pipe: nothing to say
            stream.flush()
    os._exit(code)
