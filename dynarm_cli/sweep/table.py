"""The sweep table: one row per point, the varied values and every flattened summary metric.

Columns, in order:

- ``point.index``, ``point.id``, ``point.status`` (``ok`` / ``failed`` / ``missing`` — not run
  yet), ``point.error_type``, ``point.error``, ``point.wall_time`` [s];
- the varied values, one column per axis, named by its dotted key (``id.weights.thrust``); a
  list or mapping value is stored as its JSON text;
- ``weights.w1``, ``weights.w2``: the resolved QP weights when each is one number for every joint
  / rotor (e.g. from ``id.case`` or a scalar ``id.weights.thrust``), else empty;
- ``derived.peak_skeleton_abs_tau`` [N·m] (largest peak ``|τ|`` over the skeleton joints; for
  simulations the applied torque), ``derived.peak_skeleton_tau_ratio_rated`` (largest peak ``|τ|``
  / rated torque over the skeleton joints), ``derived.max_thrust`` [N] (largest ``λ``; for
  simulations the applied thrust);
- every leaf of ``summary.json`` flattened with dots: ``totals.flagged_steps``,
  ``tracking.ee_pos_error_max`` [m], ``joints.joint1_pitch.peak_abs_tau`` [N·m],
  ``rotors.thrust2.max_thrust`` [N], ``totals.solve_time_us.median`` [µs], lists by index
  (``tracking.ee_pos_error_max_xyz.0``), the saturation counts (``saturation.thrust.command``) —
  see :class:`~dynarm_cli.metrics.summary.RunSummary` and ``docs/summary.md``.

Rows follow the expansion order (``point.index``), whatever order the points finished in, so a
local and a Dask run of the same sweep give identical tables except for the timing columns
(:func:`is_timing_column`). The CSV writes floats with ``repr`` (exact round trip) and empty cells
for missing values; the Parquet file has typed columns (float64, int64, bool, string).
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.metrics.result import ResultFormatError
from dynarm_cli.metrics.summary import RunSummary, read_summary
from dynarm_cli.sweep.points import SweepPoint
from dynarm_cli.sweep.runner import (
    ERROR_FILE,
    POINT_FILE,
    POINTS_DIR,
    SUMMARY_FILE,
    read_json,
)

__all__ = [
    "META_COLUMNS",
    "SweepTable",
    "build_table",
    "flatten",
    "is_timing_column",
    "read_table_csv",
    "write_table",
]

#: The point metadata columns, first in every table.
META_COLUMNS: tuple[str, ...] = (
    "point.index",
    "point.id",
    "point.status",
    "point.error_type",
    "point.error",
    "point.wall_time",
)
_TIMING_MARKERS = ("wall_time", "solve_time", "real_time_factor")


def is_timing_column(name: str) -> bool:
    """Whether a column holds a wall-clock measurement (differs between identical runs)."""
    return any(marker in name for marker in _TIMING_MARKERS)


def flatten(data: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    """Nested mappings and lists as one level: ``{"a": {"b": [1, 2]}}`` -> ``a.b.0``, ``a.b.1``."""
    out: dict[str, Any] = {}
    for key, value in data.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            out.update(flatten(value, name + "."))
        elif isinstance(value, (list, tuple)):
            out.update(flatten({str(i): v for i, v in enumerate(value)}, name + "."))
        else:
            out[name] = value
    return out


def _derived(summary: RunSummary) -> dict[str, float | None]:
    """The ``derived.*`` columns from a summary."""
    return {
        "derived.peak_skeleton_abs_tau": summary.peak_skeleton_abs_tau(),
        "derived.peak_skeleton_tau_ratio_rated": summary.peak_skeleton_tau_ratio_rated(),
        "derived.max_thrust": summary.max_thrust_used(),
    }


def _read_summary(path: Path) -> RunSummary | None:
    """The point's summary, or ``None`` when absent or unreadable (the point is then missing)."""
    if not path.is_file():
        return None
    try:
        return read_summary(path)
    except ResultFormatError:
        return None


def _cell(value: Any) -> Any:
    """A varied value as a table cell: scalars as they are, containers as JSON text."""
    if value is None or isinstance(value, (bool, int, float, str)):
        return value
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class SweepTable:
    """The table: column names and one mapping per row (missing key = empty cell)."""

    columns: tuple[str, ...]
    rows: tuple[dict[str, Any], ...]
    varied: tuple[str, ...]

    def column(self, name: str) -> list[Any]:
        """All values of one column (``None`` where empty)."""
        return [row.get(name) for row in self.rows]

    def ok_rows(self) -> list[dict[str, Any]]:
        """Rows of points that finished successfully."""
        return [r for r in self.rows if r.get("point.status") == "ok"]


def build_table(points: Sequence[SweepPoint], out_dir: Path, axes: Sequence[str]) -> SweepTable:
    """Read every point's outputs under ``out_dir/points`` into a table (expansion order).

    A point counts as ``ok`` when its ``point.json`` (matching id and ``task_hash``) and
    ``summary.json`` are present, ``failed`` with a matching ``error.json``, else ``missing``.

    Args:
        points: the sweep's points (:func:`~dynarm_cli.sweep.points.expand_points`).
        out_dir: the sweep's output directory.
        axes: the varied keys, in axis order.
    """
    rows: list[dict[str, Any]] = []
    columns: dict[str, None] = dict.fromkeys(META_COLUMNS)
    for key in axes:
        columns[key] = None
    for name in ("weights.w1", "weights.w2"):
        columns[name] = None
    summary_columns: dict[str, None] = {}
    for p in sorted(points, key=lambda q: q.index):
        d = Path(out_dir) / POINTS_DIR / p.point_id
        row: dict[str, Any] = {"point.index": p.index, "point.id": p.point_id}
        row.update({k: _cell(v) for k, v in p.values.items()})
        row["weights.w1"] = p.w1
        row["weights.w2"] = p.w2
        record = read_json(d / POINT_FILE)
        summary = _read_summary(d / SUMMARY_FILE)
        error = read_json(d / ERROR_FILE)
        if (
            record is not None
            and summary is not None
            and record.get("point_id") == p.point_id
            and record.get("task_hash") == p.task_hash
        ):
            row["point.status"] = "ok"
            row["point.wall_time"] = record.get("wall_time")
            derived = _derived(summary)
            flat = flatten(summary.to_json())
            for name in (*derived, *flat):
                summary_columns.setdefault(name, None)
            row.update(derived)
            row.update(flat)
        elif (
            error is not None
            and error.get("point_id") == p.point_id
            and error.get("task_hash") == p.task_hash
        ):
            row["point.status"] = "failed"
            row["point.error_type"] = error.get("error_type")
            row["point.error"] = error.get("error")
            row["point.wall_time"] = error.get("wall_time")
        else:
            row["point.status"] = "missing"
        rows.append(row)
    columns.update(summary_columns)
    return SweepTable(columns=tuple(columns), rows=tuple(rows), varied=tuple(axes))


def _column_type(values: Sequence[Any]) -> str:
    """``bool``, ``int``, ``float``, ``str`` or ``json`` (mixed) for the non-empty values."""
    present = [v for v in values if v is not None]
    if not present:
        return "float"
    if all(isinstance(v, bool) for v in present):
        return "bool"
    if all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return "int"
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return "float"
    if all(isinstance(v, str) for v in present):
        return "str"
    return "json"


def _typed(values: Sequence[Any], kind: str) -> list[Any]:
    """Column values converted to ``kind`` (``None`` stays ``None``)."""
    if kind == "float":
        return [None if v is None else float(v) for v in values]
    if kind == "json":
        return [None if v is None else json.dumps(v) for v in values]
    return list(values)


def _csv_text(value: Any) -> str:
    """A CSV cell: empty for ``None``, ``repr`` for floats (exact), ``true``/``false``."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ""
    return str(value)


def write_table(table: SweepTable, csv_path: Path, parquet_path: Path | None = None) -> None:
    """Write ``table`` as CSV and (optionally) Parquet, each atomically.

    Args:
        table: from :func:`build_table`.
        csv_path: CSV output (header row = column names).
        parquet_path: Parquet output, or ``None`` to skip it.
    """
    kinds = {c: _column_type(table.column(c)) for c in table.columns}
    with atomic_write(Path(csv_path)) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(table.columns)
        for row in table.rows:
            values = {c: _typed([row.get(c)], kinds[c])[0] for c in table.columns}
            writer.writerow([_csv_text(values[c]) for c in table.columns])
    if parquet_path is None:
        return
    import pyarrow as pa
    import pyarrow.parquet as pq

    types = {
        "bool": pa.bool_(),
        "int": pa.int64(),
        "float": pa.float64(),
        "str": pa.string(),
        "json": pa.string(),
    }
    arrays = {
        c: pa.array(_typed(table.column(c), kinds[c]), type=types[kinds[c]]) for c in table.columns
    }
    with atomic_write(Path(parquet_path)) as tmp:
        pq.write_table(pa.table(arrays), tmp)


def read_table_csv(path: Path) -> list[dict[str, str]]:
    """The rows of a table CSV as text cells (for checks and scripts)."""
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))
