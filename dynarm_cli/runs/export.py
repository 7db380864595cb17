"""Exports of a recorded run as one table: one row per step, one column per element (CSV, Parquet).

Written once (:func:`write_table`) for both forms of a run:

* :func:`export_log` — a dynarm log, columns of ``docs/log-format.md``: ``t`` [s]; ``q.<joint>``
  [rad], ``qd.<joint>`` [rad/s], ``qdd.<joint>`` [rad/s²] (the values the ID used);
  ``tau.<joint>`` [N·m]; ``tau_by_thrust.<joint>`` [N·m]; ``thrust.<rotor>`` [N];
  ``ee_pos.{x,y,z}``, ``ee_pos_target.{x,y,z}`` [m]; ``ee_vel.{x,y,z}``, ``ee_vel_target.{x,y,z}``
  [m/s]; then the simulator's ``q_meas``, ``qd_meas`` (measured), ``q_true``, ``qd_true``
  (true), ``ee_pos_meas``, ``ee_vel_meas`` (of the measured state), ``tau_cmd``, ``thrust_cmd``,
  ``tau_applied``, ``thrust_applied`` columns when the log has them; a ``base: floating`` log
  adds its base pose, twist and thrust-vector columns (:mod:`dynarm_cli.runs.flight_export`).
* :func:`export_dataset` — a run on its grid (any source): ``t`` [s] from the first grid point,
  then ``<quantity>.<label>`` in the order of :data:`~dynarm_cli.runs.quantities.QUANTITIES`,
  scalar quantities as ``<quantity>`` (``solve_time`` [s], ``is_transforming`` 0/1).

CSV values are the shortest exact float64 text (``repr``); missing values are empty cells (CSV)
or nulls (Parquet), so ``pandas.read_csv`` / ``pandas.read_parquet`` give NaN. The Parquet file
carries the run's metadata as JSON under the schema metadata key ``dynarm``.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any, Literal

import numpy as np

from dynarm_cli.errors import LogFormatError
from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.log.records import LogData
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.runs.flight_export import flight_table, is_flight_log
from dynarm_cli.runs.quantities import XYZ

ExportFormat = Literal["csv", "parquet"]

#: ``(log field, shape)`` of the log's column groups, in order (after ``t``).
LOG_COLUMN_GROUPS: tuple[tuple[str, str], ...] = (
    ("q", "joints"),
    ("qd", "joints"),
    ("qdd", "joints"),
    ("tau", "joints"),
    ("tau_by_thrust", "joints"),
    ("thrust", "rotors"),
    ("ee_pos", "xyz"),
    ("ee_pos_target", "xyz"),
    ("ee_vel", "xyz"),
    ("ee_vel_target", "xyz"),
)
#: Optional simulator column groups, appended when the log has them.
LOG_OPTIONAL_GROUPS: tuple[tuple[str, str], ...] = (
    ("q_meas", "joints"),
    ("qd_meas", "joints"),
    ("q_true", "joints"),
    ("qd_true", "joints"),
    ("ee_pos_meas", "xyz"),
    ("ee_vel_meas", "xyz"),
    ("tau_cmd", "joints"),
    ("thrust_cmd", "rotors"),
    ("tau_applied", "joints"),
    ("thrust_applied", "rotors"),
)


def _cell(value: float) -> str:
    return repr(value) if math.isfinite(value) else ""


def write_table(
    columns: Sequence[str],
    matrix: np.ndarray,
    out: Path,
    fmt: str,
    metadata: Mapping[str, Any],
) -> Path:
    """Write ``matrix`` ``(N, len(columns))`` under ``columns`` to ``out`` atomically.

    Raises:
        LogFormatError: unknown format.
    """
    out = Path(out)
    if fmt == "csv":
        with atomic_write(out) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow(columns)
            writer.writerows([_cell(v) for v in row] for row in matrix.tolist())
        return out
    if fmt == "parquet":
        import pyarrow as pa
        import pyarrow.parquet as pq

        arrays = [
            pa.array(matrix[:, i], type=pa.float64(), mask=~np.isfinite(matrix[:, i]))
            for i in range(len(columns))
        ]
        table = pa.Table.from_arrays(arrays, names=list(columns)).replace_schema_metadata(
            {"dynarm": json.dumps(metadata, allow_nan=False, default=str)}
        )
        with atomic_write(out) as tmp:
            pq.write_table(table, tmp)
        return out
    raise LogFormatError(f"export format {fmt!r} unknown (allowed: csv, parquet)")


def _log_groups(log: LogData) -> list[tuple[str, str]]:
    """Column groups present in ``log``."""
    optional = [g for g in LOG_OPTIONAL_GROUPS if getattr(log, g[0]) is not None]
    return [*LOG_COLUMN_GROUPS, *optional]


def log_columns(log: LogData) -> list[str]:
    """Header of a log's table: ``t``, then ``<field>.<joint|rotor|x,y,z>`` per group."""
    labels = {"joints": log.meta.joint_names, "rotors": log.meta.rotor_names, "xyz": XYZ}
    columns = ["t"]
    for name, shape in _log_groups(log):
        columns.extend(f"{name}.{label}" for label in labels[shape])
    return columns


def log_matrix(log: LogData) -> np.ndarray:
    """``(N, len(log_columns(log)))`` float64 values of a log's table."""
    n = log.n_steps
    blocks = [log.t.reshape(n, 1)]
    blocks.extend(np.asarray(getattr(log, name), dtype=np.float64) for name, _ in _log_groups(log))
    return np.hstack([b.reshape(n, -1) for b in blocks])


def export_log(log: LogData, out: Path, fmt: str = "csv") -> Path:
    """Write a dynarm log as CSV or Parquet (metadata: robot, scenario name and hash, versions)."""
    meta = log.meta
    info = {
        "kind": meta.kind,
        "robot_name": meta.robot_name,
        "scenario_name": meta.scenario_name,
        "scenario_hash": meta.scenario_hash,
        "versions": meta.versions,
        "complete": log.complete,
    }
    columns, matrix = log_columns(log), log_matrix(log)
    if is_flight_log(log):
        flight_columns, flight_matrix = flight_table(log)
        columns, matrix = columns + flight_columns, np.hstack([matrix, flight_matrix])
    return write_table(columns, matrix, out, fmt, info)


def column_units(dataset: Dataset) -> dict[str, str]:
    """Column → SI unit of a dataset's table."""
    out = {"t": "s"}
    for q in dataset.ordered():
        out.update(dict.fromkeys(q.columns(), q.unit))
    return out


def export_dataset(dataset: Dataset, out: Path, fmt: str) -> Path:
    """Write a run on its grid as CSV or Parquet (metadata: provenance, units, skipped)."""
    meta = {
        "provenance": dataset.provenance(),
        "units": column_units(dataset),
        "skipped": [s.as_dict() for s in dataset.skipped],
    }
    return write_table(dataset.columns(), dataset.matrix(), out, fmt, meta)
