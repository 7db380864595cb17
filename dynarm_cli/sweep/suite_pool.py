"""The runs of a suite (``dynarm run``) on the local process pool, one run per worker at a time.

The runs of a suite are independent (each writes its own folder), so on a machine with more
than one core they run side by side: the same workers as a local sweep (a forkserver that loads
the kernels once, :mod:`~dynarm_cli.sweep.preload`; SIGINT ignored in the workers, which exit
when the main process is gone). Each run's files are recorded in the main process as if it had
written them (:func:`~dynarm_cli.log.atomic.record_committed`), so an interrupted ``dynarm run``
names the complete files written before it. On an interrupt the workers are terminated and
their temporary files removed; a simulation stopped mid-run leaves no partial log then.

The runs start in :func:`~dynarm_cli.pipeline.suite.submission_order` (the slow flight runs
first). The results are those of :func:`~dynarm_cli.pipeline.suite.run_suite` run serially (the
same files, summaries and datasets, in suite order).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, ProcessPoolExecutor, wait
from pathlib import Path

from dynarm_cli.log.atomic import Committed, record_committed, recorded_outputs
from dynarm_cli.pipeline.runs import RunFiles, plan_to_files, simulate_to_files
from dynarm_cli.pipeline.suite import PlannedRun, run_suite, submission_order
from dynarm_cli.sweep.engines import _context, _init_worker, default_workers, stop_pool

__all__ = ["run_suite_parallel"]


def _run_one(run: PlannedRun, target: Path) -> tuple[RunFiles, list[Committed]]:
    """One run in a worker; its files and the commits it made."""
    with recorded_outputs() as written:
        fn = plan_to_files if run.mode == "plan" else simulate_to_files
        files = fn(run.scenario, target)
    return files, list(written)


def run_suite_parallel(
    runs: list[PlannedRun],
    out_dir: Path,
    progress: Callable[[int, int, str], None] | None = None,
    workers: int | None = None,
    on_result: Callable[[int, RunFiles], None] | None = None,
) -> list[RunFiles]:
    """:func:`~dynarm_cli.pipeline.suite.run_suite` with up to ``workers`` (default: the
    cores) runs at once; serial when that is one worker or the suite has fewer than 3 runs.

    ``on_result(i, files)`` is called in this process as run ``i`` finishes (in completion
    order; the runs are submitted in suite order): ``dynarm run`` draws the report's figures
    of the finished runs while the others run. Its exception stops the suite as a run's does.
    """
    size = min(workers or default_workers(), len(runs))
    if size <= 1 or len(runs) < 3:
        return run_suite(runs, out_dir, progress, on_result)
    results: list[RunFiles | None] = [None] * len(runs)
    done = 0
    if progress is not None:
        progress(0, len(runs), "starting workers")
    pool = ProcessPoolExecutor(
        max_workers=size,
        mp_context=_context("forkserver"),
        initializer=_init_worker,
        initargs=(os.getpid(),),
    )
    running: dict[Future[tuple[RunFiles, list[Committed]]], int] = {}
    try:
        for i in submission_order(runs):  # the slow flight runs first
            running[pool.submit(_run_one, runs[i], out_dir / runs[i].folder)] = i
        while running:
            finished, _ = wait(set(running), return_when=FIRST_COMPLETED)
            for fut in sorted(finished, key=lambda f: running[f]):
                i = running.pop(fut)
                files, written = fut.result()  # a run's error is the suite's, as serially
                record_committed(written)
                results[i] = files
                done += 1
                if progress is not None:
                    progress(done, len(runs), runs[i].folder)
                if on_result is not None:
                    on_result(i, files)
    except BaseException:
        stop_pool(pool, [out_dir / runs[i].folder for i in running.values()])
        raise
    pool.shutdown(wait=True)
    if progress is not None:
        progress(len(runs), len(runs), "done")
    return [r for r in results if r is not None]
