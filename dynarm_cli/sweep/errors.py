"""Errors of the sweep and tuning tools (all :class:`~dynarm_cli.errors.DynarmError`, one line)."""

from __future__ import annotations

from dynarm_cli.errors import DynarmError


class SweepError(DynarmError):
    """A sweep file is missing or invalid, or one of its points gives an invalid scenario.

    Messages have the form ``<file>: <key>: <problem> (allowed: …)``.
    """


class SweepEngineError(DynarmError):
    """An execution engine cannot be started (bad worker count, unreachable Dask scheduler)."""


class WorkerDiedError(DynarmError):
    """A point's worker process died (killed, out of memory, segfault) more often than retried.

    Never raised by :func:`~dynarm_cli.sweep.api.run_sweep`; it is the ``error_type`` recorded in
    the point's ``error.json``.
    """


class TuneError(DynarmError):
    """Invalid tuning request (unknown objective, bad bounds, mode without a needed metric)."""
