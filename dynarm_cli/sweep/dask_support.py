"""What the Dask engines need besides Dask: the point task, the workers' set-up, a prompt stop.

* :func:`run_cancellable` — the function a Dask worker runs for a point: the point checks at
  every step whether its future was cancelled (the sweep was interrupted, its client left) and
  then stops, keeping nothing of the unfinished point
  (:class:`~dynarm_cli.sweep.runner.PointCancelled`). Dask cannot stop a running task itself;
  without this a cancelled point would run on to its end on a cluster the sweep does not own,
  writing into the sweep's directory after the sweep has exited.
* :func:`dask_setup` — the preload of the workers of a ``LocalCluster`` the engine starts: they
  ignore SIGINT, as the local pool's workers do (a Ctrl-C reaches the whole process group and
  the sweep's process decides; otherwise each worker prints its own ``KeyboardInterrupt``).
* :func:`terminate_local_workers` — an interrupted ``--dask-local`` sweep terminates the worker
  processes of its cluster at once (SIGTERM, SIGKILL after a bound), so no point finishes or
  writes after the interrupt and the cluster closes in a fraction of a second.

A worker of a ``LocalCluster`` exits by itself when the process that started it dies (``kill
-9``): Dask's worker process holds a pipe from its parent and exits as soon as the pipe closes.
"""

from __future__ import annotations

import contextlib
import logging
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

from dynarm_cli.sweep.runner import PointResult, PointTask, cancel_check

__all__ = [
    "CLOSE_TIMEOUT",
    "DRAIN_TIMEOUT",
    "TERMINATE_TIMEOUT",
    "abandon_on_interrupt",
    "call_with_timeout",
    "cancel_and_drain",
    "dask_setup",
    "local_worker_pids",
    "quiet_distributed",
    "remove_temps_of",
    "run_cancellable",
    "terminate_local_workers",
]

#: Bound [s] on the wait for terminated local workers to exit before they are killed.
TERMINATE_TIMEOUT = 0.5
#: Bound [s] on closing the client and the cluster after an interrupt.
CLOSE_TIMEOUT = 0.5
#: Bound [s] on the wait for the cancelled points of a cluster the sweep joined to stop.
DRAIN_TIMEOUT = 0.8
#: Interval [s] of the polls in this module.
POLL_INTERVAL = 0.02

#: The task states of a worker in which a point goes on: a cancelled task is ``cancelled`` (or
#: gone) on its worker while its thread still runs; ``resumed`` is wanted again.
_RUNNING_STATES = frozenset({"executing", "long-running", "resumed"})


def dask_setup(worker: Any) -> None:
    """Dask preload hook, run in each worker process of a cluster the engine starts (main
    thread, before the worker takes tasks): ignore SIGINT (see the module docstring)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _cancelled(worker: Any, key: str) -> Callable[[], bool]:
    """Whether the task ``key`` was cancelled on ``worker`` (read from the task's thread: one
    dict look-up and one attribute, both atomic)."""
    tasks = worker.state.tasks

    def check() -> bool:
        ts = tasks.get(key)
        return ts is None or ts.state not in _RUNNING_STATES

    return check


def run_cancellable(
    point_fn: Callable[[PointTask], PointResult], task: PointTask, key: str
) -> PointResult:
    """Run ``point_fn(task)`` as the Dask task ``key``, stopping at the point's next step once the
    task is cancelled (:func:`~dynarm_cli.sweep.runner.cancel_check`). Outside a worker (e.g. a
    synchronous scheduler) the point runs as is."""
    try:
        from distributed import get_worker

        worker = get_worker()
    except (ImportError, ValueError):
        return point_fn(task)
    with cancel_check(_cancelled(worker, key)):
        return point_fn(task)


def local_worker_pids(cluster: Any) -> list[int]:
    """Process ids of the worker processes of a ``LocalCluster`` (``processes=True``): each
    nanny of ``cluster.workers`` holds its worker's process."""
    pids: list[int] = []
    for nanny in list(getattr(cluster, "workers", {}).values()):
        process = getattr(getattr(nanny, "process", None), "process", None)
        pid = getattr(process, "pid", None)
        if isinstance(pid, int):
            pids.append(pid)
    return pids


def _alive(pid: int) -> bool:
    """Whether ``pid`` runs and is not a zombie (``/proc`` on Linux; elsewhere: exists)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[-1].split()[0] not in ("Z", "X")


def _wait_gone(pids: Iterable[int], timeout: float) -> list[int]:
    """Poll until every process of ``pids`` is gone or ``timeout`` [s] passed; those alive."""
    deadline = time.monotonic() + timeout
    alive = [p for p in pids if _alive(p)]
    while alive and time.monotonic() < deadline:
        time.sleep(POLL_INTERVAL)
        alive = [p for p in alive if _alive(p)]
    return alive


def _signal_all(pids: Iterable[int], sig: signal.Signals) -> None:
    for pid in pids:
        with contextlib.suppress(OSError):
            os.kill(pid, sig)


def terminate_local_workers(cluster: Any) -> list[int]:
    """Stop the worker processes of a ``LocalCluster`` this process started, now.

    The nannies are told first that their workers go away on purpose (else each would start a
    new worker); then SIGTERM, and SIGKILL after :data:`TERMINATE_TIMEOUT`. Bounded: about
    ``2 * TERMINATE_TIMEOUT`` at most. Returns the worker process ids it found.
    """
    for nanny in list(getattr(cluster, "workers", {}).values()):
        close_gracefully = getattr(nanny, "close_gracefully", None)
        if callable(close_gracefully):
            with contextlib.suppress(Exception):
                close_gracefully(reason="dynarm-sweep-interrupted")
    pids = local_worker_pids(cluster)
    _signal_all(pids, signal.SIGTERM)
    alive = _wait_gone(pids, TERMINATE_TIMEOUT)
    if alive:
        _signal_all(alive, signal.SIGKILL)
        _wait_gone(alive, TERMINATE_TIMEOUT)
    return pids


@contextlib.contextmanager
def abandon_on_interrupt() -> Iterator[None]:
    """Around the start of a ``LocalCluster``: if it is interrupted (the start takes seconds),
    stop the half-started cluster now — its worker processes terminated, a close bounded by
    :data:`CLOSE_TIMEOUT` — instead of the close of up to 10 s that Dask runs at exit for a
    cluster left open. A worker process started after this (the start goes on in Dask's loop
    thread) exits with this process: its parent's pipe closes."""
    from distributed.deploy.spec import SpecCluster

    before = set(SpecCluster._instances)
    try:
        yield
    except BaseException:
        with quiet_distributed():
            for cluster in set(SpecCluster._instances) - before:
                with contextlib.suppress(Exception):
                    terminate_local_workers(cluster)
                    cluster.close(timeout=CLOSE_TIMEOUT)
                cluster.shutdown_on_close = False  # no second close at exit
        raise


def remove_temps_of(point_dirs: Iterable[Path], dead_pids: Iterable[int]) -> list[Path]:
    """Remove the temporary files in ``point_dirs`` whose writer is one of ``dead_pids`` (killed
    by :func:`terminate_local_workers`, perhaps not reaped yet by their nanny) or no longer
    runs (:func:`~dynarm_cli.log.atomic.remove_stale_temps`). Returns the paths removed."""
    from dynarm_cli.log.atomic import TEMP_NAME, remove_stale_temps

    dead = {int(pid) for pid in dead_pids}
    removed: list[Path] = []
    for point_dir in point_dirs:
        removed += remove_stale_temps(point_dir)
        for path in point_dir.glob(".*") if point_dir.is_dir() else ():
            match = TEMP_NAME.match(path.name)
            if match is not None and int(match["pid"]) in dead:
                with contextlib.suppress(OSError):
                    path.unlink()
                    removed.append(path)
    return removed


#: Loggers silenced by :func:`quiet_distributed`, with every logger below them.
_DASK_LOGGERS = ("distributed", "tornado", "asyncio")


@contextlib.contextmanager
def quiet_distributed() -> Iterator[None]:
    """Silence Dask's loggers while an interrupted sweep stops: the scheduler and the client
    report the cancelled gathers and the closed connections the stop causes on purpose
    (``Couldn't gather keys``, ``Stream is closed``), which would break the one line. Dask sets
    levels on sub-loggers (``distributed.client: warning``), so each one is set, and restored."""
    names = [
        name
        for name in [*_DASK_LOGGERS, *logging.root.manager.loggerDict]
        if name.split(".")[0] in _DASK_LOGGERS
    ]
    loggers = [logging.getLogger(name) for name in dict.fromkeys(names)]
    levels = [logger.level for logger in loggers]
    for logger in loggers:
        logger.setLevel(logging.CRITICAL + 1)
    try:
        yield
    finally:
        for logger, level in zip(loggers, levels, strict=True):
            logger.setLevel(level)


def _keys_on_worker(keys: Sequence[str], dask_worker: Any) -> list[str]:
    """Of ``keys``, those the worker still holds (run on each worker by ``Client.run``): a
    cancelled task stays on its worker until its thread returns."""
    tasks = dask_worker.state.tasks
    return [key for key in keys if key in tasks]


def call_with_timeout(fn: Callable[[], object], timeout: float) -> bool:
    """Run ``fn()`` in a daemon thread and wait at most ``timeout`` [s]; whether it returned.
    An exception of ``fn`` counts as returned (a stop raises nothing); a call still running
    after ``timeout`` (an unreachable scheduler) is abandoned."""
    done = threading.Event()

    def target() -> None:
        try:
            with contextlib.suppress(Exception):  # a stop raises nothing; its bound matters
                fn()
        finally:
            done.set()

    threading.Thread(target=target, name="dynarm-dask-stop", daemon=True).start()
    return done.wait(timeout)


def cancel_and_drain(client: Any, futures: Sequence[Any], keys: Sequence[str]) -> bool:
    """Cancel ``futures`` on a cluster the sweep joined (``force``: even if another client
    wants them), then wait until no worker still runs one of ``keys``: a running point stops
    at its next step (:func:`run_cancellable`) and removes its temporary files. Bounded by
    :data:`DRAIN_TIMEOUT` in all; a point that is past its last step (writing its summary)
    finishes instead, complete. Returns whether every point stopped in time."""
    deadline = time.monotonic() + DRAIN_TIMEOUT
    stopped = False

    def drain() -> None:
        nonlocal stopped
        client.cancel(list(futures), force=True)
        while time.monotonic() < deadline:
            held = client.run(_keys_on_worker, list(keys), on_error="return")
            if all(isinstance(v, list) and not v for v in held.values()):  # an error: unknown
                stopped = True
                return
            time.sleep(POLL_INTERVAL)

    call_with_timeout(drain, DRAIN_TIMEOUT)
    return stopped
