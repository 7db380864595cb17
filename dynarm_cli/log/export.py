"""Export a log as CSV: one row per control step, SI units, full float64 precision."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.log.records import LogData

_XYZ = ("x", "y", "z")
#: ``(StepRecord field, size class)`` of the CSV column groups, in order (after ``t``).
CSV_GROUPS: tuple[tuple[str, str], ...] = (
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
CSV_OPTIONAL_GROUPS: tuple[tuple[str, str], ...] = (
    ("q_meas", "joints"),
    ("qd_meas", "joints"),
    ("tau_cmd", "joints"),
    ("thrust_cmd", "rotors"),
    ("tau_applied", "joints"),
    ("thrust_applied", "rotors"),
)


def _groups(log: LogData) -> list[tuple[str, str]]:
    """Column groups present in ``log``."""
    return [*CSV_GROUPS, *[g for g in CSV_OPTIONAL_GROUPS if getattr(log, g[0]) is not None]]


def csv_columns(log: LogData) -> list[str]:
    """CSV header of ``log``: ``t``, then ``<field>.<joint|rotor|x,y,z>`` per group."""
    labels = {
        "joints": log.meta.joint_names,
        "rotors": log.meta.rotor_names,
        "xyz": _XYZ,
    }
    columns = ["t"]
    for name, size_class in _groups(log):
        columns.extend(f"{name}.{label}" for label in labels[size_class])
    return columns


def csv_matrix(log: LogData) -> np.ndarray:
    """``(N, len(csv_columns(log)))`` float64 values of the CSV rows."""
    n = log.n_steps
    blocks = [log.t.reshape(n, 1)]
    blocks.extend(np.asarray(getattr(log, name), dtype=np.float64) for name, _ in _groups(log))
    return np.hstack([b.reshape(n, -1) for b in blocks])


def export_csv(log: LogData, out: Path) -> None:
    """Write ``log`` as CSV to ``out`` atomically (temporary file + rename).

    Columns (names exactly as in the meta, SI units): ``t`` [s]; ``q.<joint>`` [rad],
    ``qd.<joint>`` [rad/s], ``qdd.<joint>`` [rad/s²] (the values the ID used); ``tau.<joint>``
    [N·m]; ``tau_by_thrust.<joint>`` [N·m]; ``thrust.<rotor>`` [N]; ``ee_pos.{x,y,z}``,
    ``ee_pos_target.{x,y,z}`` [m]; ``ee_vel.{x,y,z}``, ``ee_vel_target.{x,y,z}`` [m/s]; then
    the simulator's ``q_meas``, ``qd_meas``, ``tau_applied``, ``thrust_applied`` columns when
    the log has them. Values are written with ``repr`` (shortest exact float64 text).
    """
    columns = csv_columns(log)
    matrix = csv_matrix(log)
    with atomic_write(Path(out)) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f, lineterminator="\n")
        writer.writerow(columns)
        writer.writerows([repr(v) for v in row] for row in matrix.tolist())


def export_parquet(log: LogData, out: Path) -> None:
    """Write ``log`` as Parquet to ``out`` atomically: the CSV columns as float64 columns.

    The run metadata (robot, scenario name and hash, versions) is stored as JSON under the schema
    metadata key ``dynarm``.
    """
    import json

    import pyarrow as pa
    import pyarrow.parquet as pq

    columns = csv_columns(log)
    matrix = csv_matrix(log)
    meta = log.meta
    info = {
        "kind": meta.kind,
        "robot_name": meta.robot_name,
        "scenario_name": meta.scenario_name,
        "scenario_hash": meta.scenario_hash,
        "versions": meta.versions,
        "complete": log.complete,
    }
    table = pa.table({name: matrix[:, i] for i, name in enumerate(columns)})
    table = table.replace_schema_metadata({"dynarm": json.dumps(info)})
    with atomic_write(Path(out)) as tmp:
        pq.write_table(table, tmp)
