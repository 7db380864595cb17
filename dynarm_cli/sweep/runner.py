"""Run one sweep point: a self-contained, picklable task executed in a worker process.

A point writes into ``<out>/points/<id>/``:

- ``plan.mcap`` or ``sim.mcap`` — the log (a failed simulation keeps its partial log as
  ``sim.partial.mcap``, marked incomplete, and writes no summary);
- ``summary.json`` — :func:`~dynarm_cli.metrics.summary.summarize` of the log (simulations add
  ``timing.real_time_factor`` and ``timing.wall_time`` [s], as ``dynarm simulate`` does);
- ``point.json`` — written last, the marker of a finished point: id, index, varied values, mode,
  the point's ``task_hash``, wall time [s], host and process id, UTC start/end times;
- or ``error.json`` on failure: the same fields plus ``error_type``, ``error`` (one line) and
  ``traceback``.

Every file is written atomically (temporary file + rename), so a killed worker leaves either the
previous state or the complete new file, never a truncated one. Stale ``point.json`` /
``error.json`` / ``summary.json`` and temporary files of an earlier attempt are removed before the
point runs (:func:`clean_point_dir`).

:func:`run_point` never raises for a failing point (the failure is recorded and returned); only
``KeyboardInterrupt``/``SystemExit`` propagate, and :class:`PointCancelled` when the engine
abandons the point (:func:`cancel_check`).
"""

from __future__ import annotations

import contextlib
import json
import os
import socket
import time
import traceback
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

if TYPE_CHECKING:
    from dynarm_cli.metrics.summary import RunSummary

__all__ = [
    "ERROR_FILE",
    "POINTS_DIR",
    "POINT_FILE",
    "SUMMARY_FILE",
    "PointCancelled",
    "PointResult",
    "PointStatus",
    "PointTask",
    "cancel_check",
    "clean_point_dir",
    "finished_status",
    "log_file_name",
    "read_json",
    "run_point",
    "write_json",
]

#: Sub-directory of the sweep output holding one directory per point.
POINTS_DIR = "points"
#: Marker of a finished point.
POINT_FILE = "point.json"
#: Record of a failed point.
ERROR_FILE = "error.json"
#: Summary of a point's log.
SUMMARY_FILE = "summary.json"

PointStatus = Literal["ok", "failed"]


class PointCancelled(BaseException):
    """The engine abandoned the running point (its Dask future was cancelled: the sweep was
    interrupted). Raised at the point's next step; the point keeps nothing (no log, partial or
    not, no record) and runs again when the sweep resumes. A ``BaseException``: it is not a
    failure of the point, and :func:`run_point` does not record it."""


_CANCEL_CHECK: ContextVar[Callable[[], bool] | None] = ContextVar("_CANCEL_CHECK", default=None)


@contextlib.contextmanager
def cancel_check(cancelled: Callable[[], bool]) -> Iterator[None]:
    """While the block runs (in this thread / context), :func:`run_point` calls ``cancelled()``
    before the point starts and at every step of its plan or simulation, and stops with
    :class:`PointCancelled` once it returns true. Used by the Dask engine; ``cancelled`` must
    be cheap (it runs once per step)."""
    token = _CANCEL_CHECK.set(cancelled)
    try:
        yield
    finally:
        _CANCEL_CHECK.reset(token)


def log_file_name(mode: str) -> str:
    """``plan.mcap`` for ``mode == "plan"``, ``sim.mcap`` for ``"simulate"``."""
    return "sim.mcap" if mode == "simulate" else "plan.mcap"


@dataclass(frozen=True)
class PointTask:
    """Everything a worker needs to run one point (plain, picklable data).

    Attributes:
        sweep_name: name of the sweep.
        index: position of the point in the expansion.
        point_id: the point's stable id.
        values: dotted key -> varied value.
        spec: the point's scenario file data.
        source: the base scenario file (named in the log's settings and in error messages).
        base_dir: directory relative robot paths resolve against.
        mode: ``"plan"`` or ``"simulate"``.
        out_dir: the sweep's output directory.
        task_hash: sha256 of the point's scenario hash, mode and robot file; a finished point is
            reused only when it matches.
    """

    sweep_name: str
    index: int
    point_id: str
    values: dict[str, Any]
    spec: dict[str, Any]
    source: str
    base_dir: str
    mode: str
    out_dir: str
    task_hash: str

    @property
    def point_dir(self) -> Path:
        """``<out>/points/<id>``."""
        return Path(self.out_dir) / POINTS_DIR / self.point_id


@dataclass(frozen=True)
class PointResult:
    """Outcome of one point.

    Attributes:
        index: position of the point in the expansion.
        point_id: the point's id.
        status: ``"ok"`` or ``"failed"``.
        error_type: exception class name of a failure (``WorkerDiedError`` when the worker
            process died too often), else ``None``.
        error: one-line error message of a failure, else ``None``.
        wall_time: wall time of the point in the worker [s] (0 when skipped or unknown).
        attempts: how many times the engine started the point (0 when reused).
        reused: the outcome was recorded by an earlier run of the sweep (resume) and the point
            was not run again.
    """

    index: int
    point_id: str
    status: PointStatus
    error_type: str | None = None
    error: str | None = None
    wall_time: float = 0.0
    attempts: int = field(default=1, compare=False)
    reused: bool = False


def read_json(path: Path) -> dict[str, Any] | None:
    """A JSON object from ``path``, or ``None`` when missing or unreadable."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) else None


def write_json(data: dict[str, Any], path: Path) -> None:
    """Write ``data`` as indented JSON to ``path`` atomically."""
    from dynarm_cli.log.atomic import atomic_write

    text = json.dumps(data, indent=2, allow_nan=False, ensure_ascii=False, default=str)
    with atomic_write(path) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")


def finished_status(task: PointTask) -> Literal["ok", "failed"] | None:
    """Whether an earlier run finished ``task``: ``"ok"``, ``"failed"`` or ``None`` (run it).

    ``"ok"`` needs ``point.json`` with the task's id, mode and ``task_hash``, plus the summary and
    the log; ``"failed"`` needs a matching ``error.json``.
    """
    d = task.point_dir
    for name, status in ((POINT_FILE, "ok"), (ERROR_FILE, "failed")):
        record = read_json(d / name)
        if (
            record is not None
            and record.get("point_id") == task.point_id
            and record.get("task_hash") == task.task_hash
            and record.get("mode") == task.mode
        ):
            if status == "failed":
                return "failed"
            if (d / SUMMARY_FILE).is_file() and (d / log_file_name(task.mode)).is_file():
                return "ok"
    return None


def clean_point_dir(point_dir: Path) -> None:
    """Remove a point's stale records and the temporary files of a killed earlier attempt.

    Only the point's own process (or the sweep's main process, once no worker runs the point)
    writes to its directory, so every ``.*.tmp`` file there is left over from a dead writer.
    """
    from dynarm_cli.log.atomic import TEMP_SUFFIX

    for name in (POINT_FILE, ERROR_FILE, SUMMARY_FILE):
        (point_dir / name).unlink(missing_ok=True)
    for stale in point_dir.glob(f".*{TEMP_SUFFIX}"):
        stale.unlink(missing_ok=True)


def utc_now() -> str:
    """UTC time, ISO 8601."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def _one_line(text: str) -> str:
    """Collapse whitespace runs with line breaks into single spaces."""
    return " ".join(text.split())


def point_record(task: PointTask, started: str | None, wall: float) -> dict[str, Any]:
    """Fields common to ``point.json`` and ``error.json``: the point, its wall time [s], when it
    started (``None`` when unknown) and finished (now)."""
    return {
        "sweep": task.sweep_name,
        "point_id": task.point_id,
        "index": task.index,
        "values": task.values,
        "mode": task.mode,
        "task_hash": task.task_hash,
        "wall_time": wall,
        "started": started,
        "finished": utc_now(),
    }


def _worker_record(task: PointTask, started: str, wall: float) -> dict[str, Any]:
    """:func:`point_record` of a point run in this process, with its host and process id."""
    return {**point_record(task, started, wall), "host": socket.gethostname(), "pid": os.getpid()}


def failed_result(
    task: PointTask, exc: BaseException, *, wall_time: float = 0.0, attempts: int = 1
) -> PointResult:
    """The ``"failed"`` result of a point whose run raised ``exc``: the exception's class name
    and its message on one line (the class name when the message is empty)."""
    return PointResult(
        task.index,
        task.point_id,
        "failed",
        error_type=type(exc).__name__,
        error=_one_line(str(exc)) or type(exc).__name__,
        wall_time=wall_time,
        attempts=attempts,
    )


def _execute(
    task: PointTask, out: Path, progress: Callable[[int, int], None] | None = None
) -> RunSummary:
    """Run the point's plan or simulation, write the log and return its summary."""
    from dynarm_cli.pipeline.runs import plan_to_files, simulate_to_files
    from dynarm_cli.scenario import parse_scenario

    s = parse_scenario(task.spec, task.source, Path(task.base_dir))
    run = simulate_to_files if task.mode == "simulate" else plan_to_files
    return run(s, out, progress).summary


def _stop_when(task: PointTask, cancelled: Callable[[], bool]) -> Callable[[int, int], None]:
    """The per-step progress callback raising :class:`PointCancelled` once ``cancelled()``."""

    def step(done: int, total: int) -> None:
        if cancelled():
            raise PointCancelled(f"point {task.point_id} cancelled at step {done} of {total}")

    return step


def _discard_cancelled(task: PointTask, out: Path) -> None:
    """Remove what a cancelled point wrote: the partial log its writer keeps on any stop."""
    from dynarm_cli.log import partial_log_path

    partial_log_path(out / log_file_name(task.mode)).unlink(missing_ok=True)


def run_point(task: PointTask) -> PointResult:
    """Run one point in this process and record its outcome under ``task.point_dir``.

    Safe to call in any worker process (it imports what it needs, shares no state and writes
    only its own directory). Exceptions of the point (``DynarmError`` such as an infeasible ID
    or a diverged simulation, and unexpected ones) are recorded in ``error.json`` and returned
    as a ``"failed"`` result.
    """
    cancelled = _CANCEL_CHECK.get()
    if cancelled is not None and cancelled():
        raise PointCancelled(f"point {task.point_id} cancelled before it started")
    out = task.point_dir
    out.mkdir(parents=True, exist_ok=True)
    clean_point_dir(out)
    started = utc_now()
    t0 = time.perf_counter()
    try:
        # writes the log and summary.json
        _execute(task, out, None if cancelled is None else _stop_when(task, cancelled))
    except PointCancelled:
        _discard_cancelled(task, out)
        raise
    except Exception as exc:
        result = failed_result(task, exc, wall_time=time.perf_counter() - t0)
        record = _worker_record(task, started, result.wall_time)
        record.update(
            status="failed",
            error_type=result.error_type,
            error=result.error,
            traceback=traceback.format_exc(),
        )
        write_json(record, out / ERROR_FILE)
        return result
    wall = time.perf_counter() - t0
    record = _worker_record(task, started, wall)
    record["status"] = "ok"
    write_json(record, out / POINT_FILE)
    return PointResult(task.index, task.point_id, "ok", wall_time=wall)
