"""Start-up of the local process pool (sweeps, ``dynarm run``): the cores, the forkserver's
preloaded modules, and a forkserver started early.

The pool's workers are forked from a forkserver that imports the pipeline and warms up its
kernels once (:data:`PRELOAD_MODULES`, ~1.4 s). :func:`start_forkserver` starts it at once, so
that it does so while the caller imports and validates its input, instead of when the pool
submits its first task. This module imports nothing of dynarm, so starting early costs the
caller nothing.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal

__all__ = ["PRELOAD_MODULES", "default_workers", "start_forkserver", "stop_early_forkserver"]

#: Modules the forkserver imports once, so that forked workers start with them loaded.
PRELOAD_MODULES: tuple[str, ...] = (
    "dynarm_cli.sweep.runner",
    "dynarm_cli.pipeline.plan",
    "dynarm_cli.pipeline.simulate",
    "dynarm_cli.log",
    "dynarm_cli.metrics.summary",
    "dynarm_cli.sweep.preload",  # last: runs the warm-up (a few steps of a plan and a simulation)
)


def default_workers() -> int:
    """Number of CPU cores this process may use (affinity mask when available), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def start_forkserver() -> bool:
    """Start this process's forkserver now, with :data:`PRELOAD_MODULES` (it warms up while
    this process goes on; a pool with the ``forkserver`` context then forks from it). False
    when forkserver is not available or there is a single core (the pool would not be used).
    """
    if default_workers() < 2 or "forkserver" not in multiprocessing.get_all_start_methods():
        return False
    from multiprocessing import forkserver

    multiprocessing.get_context("forkserver").set_forkserver_preload(list(PRELOAD_MODULES))
    forkserver.ensure_running()
    return True


def stop_early_forkserver() -> None:
    """Stop a forkserver that :func:`start_forkserver` started and no pool used (the command
    failed or was interrupted first): SIGTERM (it may still be importing, when it would not
    see this process's end), then wait for it."""
    from multiprocessing import forkserver

    server = getattr(forkserver, "_forkserver", None)
    pid = getattr(server, "_forkserver_pid", None)  # private API (Python 3.8+), hence the guards
    if isinstance(pid, int):
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGTERM)
    stop = getattr(server, "_stop", None)
    if callable(stop):
        with contextlib.suppress(Exception):
            stop()
