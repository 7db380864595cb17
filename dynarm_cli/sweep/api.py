"""``dynarm sweep``: expand a sweep, run its points on an engine, write the table and the report.

Output directory layout::

    <out>/sweep.yaml                 the sweep file as given
    <out>/sweep.json                 manifest: name, mode, base, engine, counts, status, and every
                                     point's index, id and varied values
    <out>/points/<id>/plan.mcap      (or sim.mcap) + summary.json + point.json | error.json
    <out>/table.csv, table.parquet   one row per point (dynarm_cli.sweep.table)
    <out>/report.html, report.pdf    the sweep report (dynarm_cli.sweep.report)

Re-running a sweep into the same directory resumes it: points whose ``point.json`` (or, unless
``rerun_failed``, ``error.json``) records the same ``task_hash`` are not run again. All files are
written atomically.
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from dynarm_cli.interrupts import Interrupted, add_note
from dynarm_cli.log.atomic import atomic_write, process_running
from dynarm_cli.sweep.engines import Engine, LocalEngine, PointFunction, stop_process_helpers
from dynarm_cli.sweep.points import SweepPoint, expand_points
from dynarm_cli.sweep.runner import (
    ERROR_FILE,
    PointResult,
    PointTask,
    clean_point_dir,
    finished_status,
    point_record,
    read_json,
    run_point,
    utc_now,
    write_json,
)
from dynarm_cli.sweep.spec import Sweep, load_sweep
from dynarm_cli.sweep.table import build_table, write_table

__all__ = [
    "MANIFEST_FILE",
    "TABLE_CSV",
    "TABLE_PARQUET",
    "ProgressCallback",
    "SweepProgress",
    "SweepResult",
    "make_tasks",
    "manifest_status",
    "run_sweep",
]

#: Manifest of a sweep run.
MANIFEST_FILE = "sweep.json"
#: Table outputs.
TABLE_CSV = "table.csv"
TABLE_PARQUET = "table.parquet"


@dataclass(frozen=True)
class SweepProgress:
    """Progress of a sweep, passed to the progress callback.

    Attributes:
        total: points in the sweep.
        done: points finished successfully (including those reused from an earlier run).
        failed: points that failed (including reused failures).
        reused: how many of ``done`` + ``failed`` were reused (not run again).
        last: the result that triggered this call (``None`` for the first call, made once the
            reusable points are known and before anything runs).
    """

    total: int
    done: int
    failed: int
    reused: int
    last: PointResult | None = None

    @property
    def remaining(self) -> int:
        """Points not finished yet."""
        return self.total - self.done - self.failed


ProgressCallback = Callable[[SweepProgress], None]


@dataclass(frozen=True)
class SweepResult:
    """What :func:`run_sweep` did.

    Attributes:
        name: sweep name.
        mode: ``"plan"`` or ``"simulate"``.
        out_dir: output directory.
        engine: description of the engine.
        results: one result per point, in expansion order.
        table_csv: path of the CSV table.
        table_parquet: path of the Parquet table.
        report_html: path of the HTML report (``None`` when not written).
        report_pdf: path of the PDF report (``None`` when not written).
        wall_time: wall time of the whole sweep [s].
    """

    name: str
    mode: str
    out_dir: Path
    engine: str
    results: tuple[PointResult, ...]
    table_csv: Path
    table_parquet: Path
    report_html: Path | None
    report_pdf: Path | None
    wall_time: float
    points: tuple[SweepPoint, ...] = field(default=(), repr=False)

    @property
    def total(self) -> int:
        """Points in the sweep."""
        return len(self.results)

    @property
    def ok(self) -> int:
        """Points that finished successfully."""
        return sum(r.status == "ok" for r in self.results)

    @property
    def failed(self) -> int:
        """Points that failed."""
        return sum(r.status == "failed" for r in self.results)

    @property
    def reused(self) -> int:
        """Points reused from an earlier run (not run again)."""
        return sum(r.reused for r in self.results)

    @property
    def ran(self) -> int:
        """Points run by this call."""
        return self.total - self.reused

    def failures(self) -> list[PointResult]:
        """The failed points, in expansion order."""
        return [r for r in self.results if r.status == "failed"]


def make_tasks(sweep: Sweep, points: list[SweepPoint], out_dir: Path) -> list[PointTask]:
    """One picklable :class:`PointTask` per point, writing under ``out_dir``."""
    return [
        PointTask(
            sweep_name=sweep.name,
            index=p.index,
            point_id=p.point_id,
            values=p.values,
            spec=p.spec,
            source=str(sweep.base_path),
            base_dir=str(sweep.base_path.parent),
            mode=sweep.mode,
            out_dir=str(Path(out_dir).resolve()),
            task_hash=p.task_hash,
        )
        for p in points
    ]


def _reused_result(task: PointTask, status: str) -> PointResult:
    """The result of a point finished by an earlier run."""
    if status == "ok":
        record = read_json(task.point_dir / "point.json") or {}
        return PointResult(
            task.index,
            task.point_id,
            "ok",
            wall_time=float(record.get("wall_time") or 0.0),
            attempts=0,
            reused=True,
        )
    record = read_json(task.point_dir / ERROR_FILE) or {}
    return PointResult(
        task.index,
        task.point_id,
        "failed",
        error_type=record.get("error_type"),
        error=record.get("error"),
        wall_time=float(record.get("wall_time") or 0.0),
        attempts=0,
        reused=True,
    )


def _add_finished_on_disk(to_run: list[PointTask], results: dict[int, PointResult]) -> None:
    """Count the points of an interrupted run that finished on disk but whose result never
    reached this process (it was on its way when the engine stopped), so that the manifest and
    the interrupt's line count what a resume will reuse."""
    for task in to_run:
        if task.index not in results:
            previous = finished_status(task)
            if previous is not None:
                results[task.index] = replace(
                    _reused_result(task, previous), reused=False, attempts=1
                )


def _record_failure(task: PointTask, result: PointResult) -> None:
    """Write ``error.json`` for a failure the worker could not record (its process died)."""
    existing = read_json(task.point_dir / ERROR_FILE)
    if existing is not None and existing.get("task_hash") == task.task_hash:
        return
    task.point_dir.mkdir(parents=True, exist_ok=True)
    clean_point_dir(task.point_dir)
    write_json(
        {
            **point_record(task, None, result.wall_time),
            "status": "failed",
            "error_type": result.error_type,
            "error": result.error,
            "attempts": result.attempts,
            "traceback": None,
        },
        task.point_dir / ERROR_FILE,
    )


def _manifest(
    sweep: Sweep,
    points: list[SweepPoint],
    engine: Engine,
    status: str,
    results: dict[int, PointResult],
    started: str,
) -> dict[str, Any]:
    """Contents of ``sweep.json``."""
    return {
        "name": sweep.name,
        "mode": sweep.mode,
        "source": sweep.source,
        "base": str(sweep.base_path),
        "sweep_hash": sweep.sweep_hash,
        "engine": engine.describe(),
        "status": status,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "started": started,
        "updated": utc_now(),
        "total": len(points),
        "ok": sum(r.status == "ok" for r in results.values()),
        "failed": sum(r.status == "failed" for r in results.values()),
        "reused": sum(r.reused for r in results.values()),
        "axes": list(sweep.spec.axes),
        "points": [{"index": p.index, "id": p.point_id, "values": p.values} for p in points],
    }


def manifest_status(out_dir: Path) -> str | None:
    """The status of the sweep run recorded in ``out_dir/sweep.json``, ``None`` when none.

    ``running`` is believed only while the recorded process runs on this host: the manifest of
    a killed run (``kill -9``, a crash, a lost node) still says ``running``, and is reported as
    ``interrupted``. Otherwise the recorded status (``complete``, ``interrupted``, ``failed``).
    """
    record = read_json(Path(out_dir) / MANIFEST_FILE)
    if record is None:
        return None
    status = str(record.get("status"))
    if status == "running":
        pid = record.get("pid")
        same_host = record.get("host") in (None, socket.gethostname())
        if not (isinstance(pid, int) and same_host and process_running(pid)):
            return "interrupted"
    return status


def run_sweep(
    sweep: Sweep | Path,
    out_dir: Path,
    *,
    engine: Engine | None = None,
    progress: ProgressCallback | None = None,
    resume: bool = True,
    rerun_failed: bool = False,
    report: bool = True,
    deep_check: bool = True,
    point_fn: PointFunction = run_point,
) -> SweepResult:
    """Run a sweep: validate and expand it, run the unfinished points, write table and report.

    Args:
        sweep: a sweep file path or a loaded :class:`~dynarm_cli.sweep.spec.Sweep`.
        out_dir: output directory (created; see the module docstring for its layout).
        engine: :class:`~dynarm_cli.sweep.engines.LocalEngine` (default: all cores) or
            :class:`~dynarm_cli.sweep.engines.DaskEngine`.
        progress: called with a :class:`SweepProgress` once before the run and after every
            point (in the main process); it may raise (e.g. ``KeyboardInterrupt``) to stop the
            sweep like an interrupt: the running points are abandoned (their workers
            terminated), ``sweep.json`` says ``interrupted``, no table is written, and a re-run
            resumes.
        resume: reuse the outcomes of points finished by an earlier run into ``out_dir``.
        rerun_failed: with ``resume``, run failed points again instead of reusing the failure.
        report: write ``report.html`` and ``report.pdf``.
        deep_check: run the pipeline's robot-dependent checks for every point before anything
            runs (see :func:`~dynarm_cli.sweep.points.expand_points`).
        point_fn: the per-point function run in the workers (default
            :func:`~dynarm_cli.sweep.runner.run_point`; replaceable for custom pipelines and
            fault-injection tests; must be importable by the workers).

    Returns:
        The per-point results (a failing point is a result, not an exception) and output paths.

    Raises:
        SweepError: invalid sweep file or point scenario (before anything runs).
        SweepEngineError: the engine cannot start (e.g. the Dask scheduler is unreachable).
    """
    t0 = time.perf_counter()
    if not isinstance(sweep, Sweep):
        sweep = load_sweep(Path(sweep))
    engine = engine if engine is not None else LocalEngine()
    points = expand_points(sweep, deep_check=deep_check)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    with atomic_write(out_dir / "sweep.yaml") as tmp:
        tmp.write_text(sweep.text, encoding="utf-8")
    started = utc_now()
    tasks = make_tasks(sweep, points, out_dir)
    by_index = {t.index: t for t in tasks}
    results: dict[int, PointResult] = {}
    to_run: list[PointTask] = []
    for task in tasks:
        previous = finished_status(task) if resume else None
        if previous == "ok" or (previous == "failed" and not rerun_failed):
            results[task.index] = _reused_result(task, previous)
        else:
            to_run.append(task)

    def counts(last: PointResult | None) -> SweepProgress:
        values = results.values()
        return SweepProgress(
            total=len(tasks),
            done=sum(r.status == "ok" for r in values),
            failed=sum(r.status == "failed" for r in values),
            reused=sum(r.reused for r in values),
            last=last,
        )

    def on_result(result: PointResult) -> None:
        if result.status == "failed":
            _record_failure(by_index[result.index], result)
        results[result.index] = result
        if progress is not None:
            progress(counts(result))

    manifest_path = out_dir / MANIFEST_FILE
    write_json(_manifest(sweep, points, engine, "running", results, started), manifest_path)
    if progress is not None:
        progress(counts(None))
    status = "interrupted"
    html_path: Path | None = None
    pdf_path: Path | None = None
    csv_path, parquet_path = out_dir / TABLE_CSV, out_dir / TABLE_PARQUET
    try:
        engine.run(to_run, point_fn, on_result)
        status = "failed"  # until the table and the report are written
        table = build_table(points, out_dir, list(sweep.spec.axes))
        write_table(table, csv_path, parquet_path)
        if report:
            from dynarm_cli.sweep.report import write_report

            html_path, pdf_path = write_report(sweep, table, out_dir)
        status = "complete"
    except (Interrupted, KeyboardInterrupt) as exc:
        status = "interrupted"
        stop_process_helpers()  # e.g. interrupted in the report: the pool's forkserver is idle
        _add_finished_on_disk(to_run, results)
        done = counts(None)
        add_note(
            exc,
            f"sweep {out_dir}: {done.done + done.failed} of {done.total} points done, kept; "
            f"{MANIFEST_FILE} marked interrupted",
        )
        raise
    finally:
        write_json(_manifest(sweep, points, engine, status, results, started), manifest_path)

    return SweepResult(
        name=sweep.name,
        mode=sweep.mode,
        out_dir=out_dir,
        engine=engine.describe(),
        results=tuple(results[i] for i in sorted(results)),
        table_csv=csv_path,
        table_parquet=parquet_path,
        report_html=html_path,
        report_pdf=pdf_path,
        wall_time=time.perf_counter() - t0,
        points=tuple(points),
    )
