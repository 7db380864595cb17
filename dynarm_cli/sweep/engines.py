"""Execution engines: a local process pool, or Dask distributed (join a cluster or start one).

Both run :class:`~dynarm_cli.sweep.runner.PointTask` s through a point function (by default
:func:`~dynarm_cli.sweep.runner.run_point`) in worker *processes* and report each
:class:`~dynarm_cli.sweep.runner.PointResult` through a callback, in completion order.

Worker deaths (killed, out of memory, a crash in native code):

- :class:`LocalEngine` keeps at most ``workers`` points in flight. When a worker dies the pool is
  broken and every in-flight point is lost; those points are re-run, each *alone* in a fresh pool,
  so a point that kills its worker is identified. A point whose worker dies more than
  ``max_retries`` times when running alone is recorded as failed with ``WorkerDiedError``; the
  other points are never charged for its crashes.
- :class:`DaskEngine` relies on the scheduler: the tasks of a dead worker are rescheduled, up to
  ``distributed.scheduler.allowed-failures`` times (set to ``retries`` for a cluster it starts),
  then the point is recorded as failed (``WorkerDiedError``, from Dask's ``KilledWorker``).
  Exceptions escaping the point function are retried ``retries`` times (``Client.submit(...,
  retries=)``).

Dask is imported only when a Dask engine runs.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import threading
import time
import uuid
from collections import deque
from collections.abc import Callable, Sequence
from concurrent.futures import ALL_COMPLETED, FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Protocol

from dynarm_cli.local_pool import PRELOAD_MODULES, default_workers
from dynarm_cli.log.atomic import process_running, remove_stale_temps
from dynarm_cli.sweep.errors import SweepEngineError
from dynarm_cli.sweep.runner import PointResult, PointTask, failed_result

__all__ = [
    "PRELOAD_MODULES",
    "DaskEngine",
    "Engine",
    "LocalEngine",
    "PointFunction",
    "ResultCallback",
    "default_workers",
    "make_engine",
    "stop_process_helpers",
]

PointFunction = Callable[[PointTask], PointResult]
"""Runs one point in a worker process and returns its result (must be picklable by reference)."""
ResultCallback = Callable[[PointResult], None]
"""Receives each point's result in the main process, in completion order."""


def _died(task: PointTask, attempts: int, detail: str) -> PointResult:
    """The result of a point whose worker died too often."""
    return PointResult(
        task.index,
        task.point_id,
        "failed",
        error_type="WorkerDiedError",
        error=f"the worker process died while running this point ({attempts} attempt(s)): {detail}",
        attempts=attempts,
    )


def _context(method: str) -> multiprocessing.context.BaseContext:
    """The multiprocessing context of ``method`` (``forkserver`` falls back to ``spawn``)."""
    if method == "forkserver" and method not in multiprocessing.get_all_start_methods():
        method = "spawn"
    try:
        context = multiprocessing.get_context(method)
    except ValueError:
        raise SweepEngineError(
            f"start_method: unknown start method {method!r} "
            f"(allowed: {', '.join(multiprocessing.get_all_start_methods())})"
        ) from None
    if method == "forkserver":
        # Takes effect when this process starts its forkserver (once); harmless afterwards.
        context.set_forkserver_preload(list(PRELOAD_MODULES))
    return context


#: Interval [s] at which a local worker checks that the process that started it still runs.
ORPHAN_POLL_INTERVAL = 0.2
#: Bound [s] on the wait for terminated workers to exit before they are killed.
TERMINATE_TIMEOUT = 0.5


def _exit_when_orphaned(sweep_pid: int) -> None:
    """Poll (daemon thread of a worker) until the sweep's process is gone, then exit at once.

    After a ``kill -9`` of the sweep the worker would otherwise run on for good (its task queue
    never reaches EOF, and the forkserver that is its parent outlives the sweep), holding the
    forkserver and the resource tracker alive with it. A process id is reused only after the
    id space wraps, far longer than a poll interval.
    """
    while _alive(sweep_pid):
        time.sleep(ORPHAN_POLL_INTERVAL)
    os._exit(1)


def _alive(pid: int) -> bool:
    """Whether process ``pid`` runs and is not a zombie (a dead process its parent has not
    reaped yet; Linux ``/proc`` tells, elsewhere a zombie counts as running)."""
    if not process_running(pid):
        return False
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[-1].split()[0] not in ("Z", "X")


def _init_worker(sweep_pid: int) -> None:
    """Initializer of every local worker: SIGINT is ignored (a Ctrl-C reaches the whole process
    group, and the sweep's process decides: it terminates the workers), SIGTERM kills the
    worker (the default), and the worker exits when the sweep's process ``sweep_pid`` is gone
    (:func:`_exit_when_orphaned`)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    threading.Thread(
        target=_exit_when_orphaned, args=(sweep_pid,), name="dynarm-orphan-watch", daemon=True
    ).start()


def _stop_pool(pool: ProcessPoolExecutor, in_flight: Sequence[PointTask]) -> None:
    """:func:`stop_pool` with the directories of the points in flight."""
    stop_pool(pool, [task.point_dir for task in in_flight])


def stop_pool(pool: ProcessPoolExecutor, directories: Sequence[Path]) -> None:
    """Terminate the pool's workers (SIGTERM, then SIGKILL after :data:`TERMINATE_TIMEOUT`),
    drop the queued work without waiting, and remove the temporary files the killed workers
    left in ``directories`` (those of the work in flight). Bounded: never waits for the work
    to finish."""
    # ProcessPoolExecutor has no public terminate before Python 3.14 (terminate_workers()).
    processes = list((getattr(pool, "_processes", None) or {}).values())
    for proc in processes:
        with contextlib.suppress(Exception):
            proc.terminate()
    deadline = time.monotonic() + TERMINATE_TIMEOUT
    for proc in processes:
        proc.join(max(0.0, deadline - time.monotonic()))
    for proc in processes:
        if proc.is_alive():
            with contextlib.suppress(Exception):
                proc.kill()
            proc.join(TERMINATE_TIMEOUT)
    pool.shutdown(wait=False, cancel_futures=True)
    _stop_helpers()
    for directory in directories:
        if directory.is_dir():
            remove_stale_temps(directory)


def _stop_helpers() -> None:
    """Stop multiprocessing's forkserver and resource tracker of this process once its workers
    are gone (they would exit shortly after it anyway): an interrupted sweep leaves no child
    process behind.

    The resource tracker is shared with every other multiprocessing user of the process (a Dask
    cluster's spawned workers hold it open, and stopping it would then wait for ever), so it is
    stopped only when this process has no other multiprocessing children left.
    """
    import multiprocessing
    from multiprocessing import forkserver, resource_tracker

    helpers = [getattr(forkserver, "_forkserver", None)]
    if not multiprocessing.active_children():
        helpers.append(getattr(resource_tracker, "_resource_tracker", None))
    for helper in helpers:
        stop = getattr(helper, "_stop", None)  # private API (Python 3.8+), hence the guard
        if callable(stop):
            with contextlib.suppress(Exception):
                stop()


def stop_process_helpers() -> None:
    """Stop this process's multiprocessing helpers (forkserver; the resource tracker when no
    multiprocessing child is left) now rather than at exit: what an interrupted sweep calls,
    in whatever phase (points, table, report), so that no child process outlives it."""
    _stop_helpers()


class Engine(Protocol):
    """What :func:`~dynarm_cli.sweep.api.run_sweep` needs of an engine."""

    def run(
        self, tasks: Sequence[PointTask], point_fn: PointFunction, on_result: ResultCallback
    ) -> None:
        """Run every task; call ``on_result`` once per task, in the main process."""

    def describe(self) -> str:
        """One line naming the engine and its size (for logs and the sweep manifest)."""


@dataclass(frozen=True)
class LocalEngine:
    """A local pool of worker processes (``concurrent.futures.ProcessPoolExecutor``).

    Attributes:
        workers: worker processes; ``None``: all cores (:func:`default_workers`). Never more than
            there are points.
        max_retries: re-runs of a point whose worker died while it ran alone (see the module
            docstring), then it is recorded as failed.
        start_method: multiprocessing start method. ``forkserver`` (default where available,
            else ``spawn``): workers are forked from a clean server process that has dynarm's
            pipeline imported (:data:`PRELOAD_MODULES`), so they inherit nothing of the caller's
            threads and a pool re-created after a crash starts in milliseconds; ``spawn``: a
            fresh interpreter per worker (each imports the pipeline, about 1 s).
    """

    workers: int | None = None
    max_retries: int = 2
    start_method: str = "forkserver"

    def __post_init__(self) -> None:
        """Validate the sizes."""
        if self.workers is not None and self.workers < 1:
            raise SweepEngineError(f"--workers: must be >= 1, got {self.workers}")
        if self.max_retries < 0:
            raise SweepEngineError(f"max_retries: must be >= 0, got {self.max_retries}")

    def describe(self) -> str:
        """E.g. ``local process pool, 8 workers``."""
        return f"local process pool, {self.workers or default_workers()} worker(s)"

    def run(
        self, tasks: Sequence[PointTask], point_fn: PointFunction, on_result: ResultCallback
    ) -> None:
        """Run ``tasks`` (see the class and module docstrings)."""
        if not tasks:
            return
        size = min(self.workers or default_workers(), len(tasks))
        context = _context(self.start_method)
        normal: deque[PointTask] = deque(tasks)
        suspects: deque[PointTask] = deque()
        attempts: dict[int, int] = {}
        solo_deaths: dict[int, int] = {}
        running: dict[Future[PointResult], tuple[PointTask, bool]] = {}
        pool: ProcessPoolExecutor | None = None

        def submit(task: PointTask, solo: bool) -> None:
            assert pool is not None
            attempts[task.index] = attempts.get(task.index, 0) + 1
            running[pool.submit(point_fn, task)] = (task, solo)

        def collect(futures: set[Future[PointResult]]) -> bool:
            """Hand finished futures on; return whether the pool broke."""
            broken = False
            for fut in sorted(futures, key=lambda f: running[f][0].index):
                task, solo = running.pop(fut)
                n = attempts[task.index]
                try:
                    result = fut.result()
                except BrokenProcessPool as exc:
                    broken = True
                    if solo:
                        solo_deaths[task.index] = solo_deaths.get(task.index, 0) + 1
                        if solo_deaths[task.index] > self.max_retries:
                            on_result(_died(task, n, str(exc) or "process pool broken"))
                            continue
                    suspects.append(task)
                    continue
                except Exception as exc:
                    on_result(failed_result(task, exc, attempts=n))
                    continue
                on_result(replace(result, attempts=n))
            return broken

        try:
            while normal or suspects or running:
                if pool is None:
                    pool = ProcessPoolExecutor(
                        max_workers=size,
                        mp_context=context,
                        initializer=_init_worker,
                        initargs=(os.getpid(),),
                    )
                if suspects:
                    if not running:
                        submit(suspects.popleft(), solo=True)
                else:
                    while normal and len(running) < size:
                        submit(normal.popleft(), solo=False)
                done, _ = wait(set(running), return_when=FIRST_COMPLETED)
                if collect(done):
                    # Every other in-flight future fails too; collect them, then start afresh.
                    rest, _ = wait(set(running), return_when=ALL_COMPLETED)
                    collect(rest)
                    pool.shutdown(wait=True)
                    pool = None
        except BaseException:
            # an interrupt (or a raising callback): stop now, never wait for running points
            if pool is not None:
                _stop_pool(pool, [task for task, _ in running.values()])
                pool = None
            raise
        finally:
            if pool is not None:
                pool.shutdown(wait=True, cancel_futures=True)


@dataclass(frozen=True)
class DaskEngine:
    """Dask distributed: join a running cluster, or start a ``LocalCluster``.

    Attributes:
        scheduler: address of a running scheduler (``tcp://HOST:PORT``); its workers need dynarm
            installed and the sweep's output directory on a shared file system.
        local_workers: with no ``scheduler``, start ``LocalCluster(n_workers=local_workers,
            threads_per_worker=1, processes=True)``; ``None``: all cores.
        retries: retries of a point whose function raised, and (for a cluster this engine starts)
            ``distributed.scheduler.allowed-failures``, the re-runs after a worker died.
        connect_timeout: seconds to wait for the scheduler.
    """

    scheduler: str | None = None
    local_workers: int | None = None
    retries: int = 2
    connect_timeout: float = 30.0

    def __post_init__(self) -> None:
        """Validate the options."""
        if self.scheduler is not None and self.local_workers is not None:
            raise SweepEngineError("--scheduler and --dask-local are mutually exclusive")
        if self.local_workers is not None and self.local_workers < 1:
            raise SweepEngineError(f"--dask-local: must be >= 1, got {self.local_workers}")
        if self.retries < 0:
            raise SweepEngineError(f"retries: must be >= 0, got {self.retries}")

    def describe(self) -> str:
        """E.g. ``dask scheduler tcp://10.0.0.1:8786`` or ``dask LocalCluster, 4 workers``."""
        if self.scheduler is not None:
            return f"dask scheduler {self.scheduler}"
        return f"dask LocalCluster, {self.local_workers or default_workers()} worker(s)"

    def _start_cluster(self) -> Any:
        """Start the ``LocalCluster`` of ``--dask-local`` (its workers ignore SIGINT:
        :func:`~dynarm_cli.sweep.dask_support.dask_setup`)."""
        import logging

        import dask
        from distributed import LocalCluster

        from dynarm_cli.sweep import dask_support

        failures = {"distributed.scheduler.allowed-failures": self.retries}
        with dask_support.abandon_on_interrupt(), dask.config.set(failures):
            return LocalCluster(
                n_workers=self.local_workers or default_workers(),
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=logging.ERROR,
                preload=["dynarm_cli.sweep.dask_support"],
            )

    def _connect(self, cluster: Any) -> Any:
        """A client of ``cluster`` (``--dask-local``) or of :attr:`scheduler`."""
        from distributed import Client

        if cluster is not None:
            return Client(cluster, set_as_default=False)
        try:
            return Client(self.scheduler, timeout=self.connect_timeout, set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            detail = " ".join(str(exc).split()) or type(exc).__name__
            raise SweepEngineError(
                f"--scheduler: cannot connect to the Dask scheduler {self.scheduler}: {detail}"
            ) from None

    def run(
        self, tasks: Sequence[PointTask], point_fn: PointFunction, on_result: ResultCallback
    ) -> None:
        """Submit every task and hand results on as they complete.

        On an interrupt (or a raising callback) the sweep stops promptly (docs/sweeps.md,
        "Interrupts"): with ``--dask-local`` the cluster's worker processes are terminated
        (:func:`~dynarm_cli.sweep.dask_support.terminate_local_workers`), the temporary files
        of the points they ran removed, and the client and the cluster closed with short
        timeouts; with ``--scheduler`` this sweep's futures are cancelled (running points stop
        at their next step: :func:`~dynarm_cli.sweep.dask_support.run_cancellable`), the
        client is closed and the cluster is left running.
        """
        if not tasks:
            return
        from dynarm_cli.sweep import dask_support

        cluster = self._start_cluster() if self.scheduler is None else None
        try:
            client = self._connect(cluster)
            pending: dict[str, PointTask] = {}
            futures: list[Any] = []
            try:
                self._submit_and_collect(client, tasks, point_fn, on_result, pending, futures)
            except BaseException:
                with dask_support.quiet_distributed():
                    self._stop(cluster, client, futures, pending)
                raise
            client.close()
        except BaseException:
            if cluster is not None:
                with dask_support.quiet_distributed(), contextlib.suppress(Exception):
                    dask_support.terminate_local_workers(cluster)  # a no-op after _stop
                    cluster.close(timeout=dask_support.CLOSE_TIMEOUT)
                _stop_helpers()  # the resource tracker, once no worker process is left
            raise
        if cluster is not None:
            cluster.close()

    @staticmethod
    def _stop(cluster: Any, client: Any, futures: list[Any], pending: dict[str, PointTask]) -> None:
        """Stop an interrupted run promptly (see :meth:`run`); bounded, raises nothing."""
        from dynarm_cli.sweep import dask_support

        if cluster is not None:
            killed = dask_support.terminate_local_workers(cluster)
            dask_support.remove_temps_of([t.point_dir for t in pending.values()], killed)
        else:
            dask_support.cancel_and_drain(client, futures, list(pending))
        with contextlib.suppress(Exception):
            client.close(timeout=dask_support.CLOSE_TIMEOUT)

    def _submit_and_collect(
        self,
        client: Any,
        tasks: Sequence[PointTask],
        point_fn: PointFunction,
        on_result: ResultCallback,
        pending: dict[str, PointTask],
        futures: list[Any],
    ) -> None:
        """Submit every task (``pending``: key -> task not handed on yet; ``futures``: every
        future) and hand each result on as it completes."""
        from distributed import as_completed
        from distributed.scheduler import KilledWorker

        from dynarm_cli.sweep.dask_support import run_cancellable

        token = uuid.uuid4().hex[:8]
        for task in tasks:
            key = f"dynarm-point-{task.point_id}-{token}"
            pending[key] = task
            futures.append(
                client.submit(
                    run_cancellable, point_fn, task, key, key=key, retries=self.retries, pure=False
                )
            )
        for fut in as_completed(futures, loop=client.loop):
            task = pending[str(fut.key)]
            try:
                result = fut.result()
            except KilledWorker as exc:
                result = _died(task, self.retries + 1, " ".join(str(exc).split()))
            except Exception as exc:
                result = failed_result(task, exc, attempts=self.retries + 1)
            fut.release()
            del pending[str(fut.key)]
            on_result(result)


def make_engine(
    *, workers: int | None = None, scheduler: str | None = None, dask_local: int | None = None
) -> LocalEngine | DaskEngine:
    """The engine of the CLI options ``--workers N``, ``--scheduler ADDR``, ``--dask-local N``.

    Raises:
        SweepEngineError: more than one engine requested, or a count < 1.
    """
    given = [
        name
        for name, value in (
            ("--workers", workers),
            ("--scheduler", scheduler),
            ("--dask-local", dask_local),
        )
        if value is not None
    ]
    if len(given) > 1:
        raise SweepEngineError(f"{' and '.join(given)} are mutually exclusive")
    if scheduler is not None:
        return DaskEngine(scheduler=scheduler)
    if dask_local is not None:
        return DaskEngine(local_workers=dask_local)
    return LocalEngine(workers=workers)
