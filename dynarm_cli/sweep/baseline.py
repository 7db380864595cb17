"""Baselines: every point's metrics compared with a recorded run of the same sweep.

A baseline is a sweep table (``table.parquet``, :mod:`dynarm_cli.sweep.table`): the file itself,
or a directory holding one (a former sweep output, or one written by ``--update-baseline``,
which adds ``baseline.json``: where and when it was recorded). Points are matched by their id
(the hash of their varied values, :func:`~dynarm_cli.sweep.points.point_id`).

Compared: every column that is a metric of the summary schema
(:func:`~dynarm_cli.metrics.catalog.is_metric_name`) and not a timing column
(:func:`~dynarm_cli.sweep.table.is_timing_column`: wall time, solve times, real-time factor
differ between identical runs). A value passes when ``|new − old| <= atol + rtol·|old|``; an
undefined value (empty cell) passes only against an undefined one. With the default
``rtol = atol = 0`` the check is exact: a sweep run twice on one machine gives bit-identical
metric columns (``tests/test_gate_determinism.py``).
"""

from __future__ import annotations

import fnmatch
import json
import math
import platform
import shutil
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from dynarm_cli import __version__
from dynarm_cli.errors import DynarmError
from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.metrics.catalog import is_metric_name
from dynarm_cli.sweep.runner import utc_now
from dynarm_cli.sweep.spec import BaselineSpec
from dynarm_cli.sweep.table import is_timing_column

__all__ = [
    "BASELINE_FILE",
    "BASELINE_TABLE",
    "BaselineError",
    "BaselineTable",
    "MetricChange",
    "PointComparison",
    "Tolerances",
    "baseline_table_path",
    "compare_point",
    "compared_columns",
    "read_baseline",
    "read_table_rows",
    "write_baseline",
]

#: The table file of a baseline directory.
BASELINE_TABLE = "table.parquet"
#: Provenance of a baseline written by ``--update-baseline``.
BASELINE_FILE = "baseline.json"


class BaselineError(DynarmError):
    """A baseline is missing, unreadable or not a sweep table (an input error: exit code 2)."""


@dataclass(frozen=True)
class Tolerances:
    """Tolerances of a comparison: defaults and per-metric patterns (first match wins).

    Attributes:
        rtol: default relative tolerance.
        atol: default absolute tolerance, in the unit of each metric.
        patterns: (glob, rtol or ``None``, atol or ``None``); ``None`` keeps the default.
    """

    rtol: float = 0.0
    atol: float = 0.0
    patterns: tuple[tuple[str, float | None, float | None], ...] = ()

    @classmethod
    def of(
        cls, spec: BaselineSpec, *, rtol: float | None = None, atol: float | None = None
    ) -> Tolerances:
        """The tolerances of a sweep file's ``baseline:`` block, ``rtol``/``atol`` (the CLI's
        ``--rtol``/``--atol``) replacing its defaults."""
        return cls(
            rtol=spec.rtol if rtol is None else rtol,
            atol=spec.atol if atol is None else atol,
            patterns=tuple((k, t.rtol, t.atol) for k, t in spec.tolerances.items()),
        )

    def for_metric(self, name: str) -> tuple[float, float]:
        """``(rtol, atol)`` of the metric ``name``."""
        for pattern, rtol, atol in self.patterns:
            if fnmatch.fnmatchcase(name, pattern):
                return (self.rtol if rtol is None else rtol, self.atol if atol is None else atol)
        return self.rtol, self.atol

    def text(self) -> str:
        """``rtol 0, atol 0`` (+ ``, 2 per-metric``)."""
        more = f", {len(self.patterns)} per-metric" if self.patterns else ""
        return f"rtol {self.rtol:g}, atol {self.atol:g}{more}"


@dataclass(frozen=True)
class MetricChange:
    """One metric of one point that differs from the baseline beyond its tolerance.

    Attributes:
        metric: the metric (table column).
        baseline: the recorded value (``None``: undefined).
        current: this run's value (``None``: undefined).
        rtol, atol: the tolerances it was compared with.
    """

    metric: str
    baseline: float | None
    current: float | None
    rtol: float
    atol: float

    @property
    def relative_difference(self) -> float | None:
        """``(current − baseline) / |baseline|`` (``None``: a value undefined or a zero baseline)."""
        if self.baseline is None or self.current is None or self.baseline == 0.0:
            return None
        return (self.current - self.baseline) / abs(self.baseline)

    def message(self) -> str:
        """``tracking.ee_pos_error_max: 0.00079 -> 0.00081 (+2.5 %; tolerance rtol 0, atol 0)``."""
        old = "null" if self.baseline is None else f"{self.baseline:.9g}"
        new = "null" if self.current is None else f"{self.current:.9g}"
        rel = self.relative_difference
        diff = f"{rel:+.3g} relative" if rel is not None else "relative difference undefined"
        return f"{self.metric}: {old} -> {new} ({diff}; tolerance rtol {self.rtol:g}, atol {self.atol:g})"


@dataclass(frozen=True)
class PointComparison:
    """One point against the baseline.

    Attributes:
        point_id: the point.
        in_baseline: whether the baseline has the point (with its metrics).
        compared: how many metrics were compared.
        changes: the metrics beyond their tolerance.
    """

    point_id: str
    in_baseline: bool
    compared: int
    changes: tuple[MetricChange, ...] = ()

    @property
    def ok(self) -> bool:
        """Whether the point is in the baseline and no metric changed."""
        return self.in_baseline and not self.changes

    def message(self) -> str:
        """The comparison as one line."""
        if not self.in_baseline:
            return "not in the baseline (a new point? record it with --update-baseline)"
        if not self.changes:
            return f"{self.compared} metrics equal to the baseline within tolerance"
        shown = "; ".join(c.message() for c in self.changes[:3])
        more = f"; and {len(self.changes) - 3} more" if len(self.changes) > 3 else ""
        return f"{len(self.changes)} of {self.compared} metrics changed: {shown}{more}"


@dataclass(frozen=True)
class BaselineTable:
    """A recorded table: ``rows`` by point id (ok points only), its metric columns.

    Attributes:
        path: the table file.
        rows: point id -> row (column -> value).
        columns: the table's columns.
        provenance: ``baseline.json`` next to it (``{}`` when absent).
    """

    path: Path
    rows: dict[str, dict[str, Any]]
    columns: tuple[str, ...]
    provenance: dict[str, Any] = field(default_factory=dict)


def baseline_table_path(path: Path) -> Path:
    """The table of a baseline given as a ``.parquet`` file or a directory holding one."""
    path = Path(path)
    return path if path.suffix == ".parquet" else path / BASELINE_TABLE


def read_table_rows(path: Path) -> tuple[tuple[str, ...], list[dict[str, Any]]]:
    """Columns and rows of a ``table.parquet``.

    Raises:
        BaselineError: missing or unreadable file, or not a sweep table.
    """
    import pyarrow as pa
    import pyarrow.parquet as pq

    try:
        table = pq.read_table(path)
    except FileNotFoundError:
        raise BaselineError(
            f"{path}: baseline not found (allowed: a table.parquet or a directory holding one; "
            "record one with --update-baseline)"
        ) from None
    except (OSError, pa.ArrowException) as exc:
        raise BaselineError(f"{path}: cannot read the baseline table ({exc})") from None
    if "point.id" not in table.column_names or "point.status" not in table.column_names:
        raise BaselineError(
            f"{path}: not a sweep table (no point.id, point.status column) "
            "(allowed: the table.parquet of a dynarm sweep)"
        )
    return tuple(table.column_names), table.to_pylist()


def read_baseline(path: Path) -> BaselineTable:
    """The baseline at ``path`` (a ``.parquet`` file or a directory holding ``table.parquet``).

    Raises:
        BaselineError: see :func:`read_table_rows`.
    """
    table_path = baseline_table_path(path)
    columns, rows = read_table_rows(table_path)
    provenance: dict[str, Any] = {}
    info = table_path.parent / BASELINE_FILE
    if info.is_file():
        try:
            loaded = json.loads(info.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError):
            loaded = {}
        provenance = loaded if isinstance(loaded, dict) else {}
    ok = {str(r["point.id"]): r for r in rows if r.get("point.status") == "ok"}
    return BaselineTable(path=table_path, rows=ok, columns=columns, provenance=provenance)


def compared_columns(columns: Sequence[str]) -> tuple[str, ...]:
    """The columns a comparison looks at: metrics that are not timing columns."""
    return tuple(c for c in columns if is_metric_name(c) and not is_timing_column(c))


def _number(value: Any) -> float | None:
    """A cell as a float (``None`` for empty / non-numeric / non-finite cells)."""
    if value is None or isinstance(value, bool) or not isinstance(value, (int, float)):
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def compare_point(
    point_id: str,
    current: Mapping[str, Any],
    baseline: BaselineTable,
    tolerances: Tolerances,
) -> PointComparison:
    """Compare one point's row with its baseline row (the metric columns both tables have)."""
    old_row = baseline.rows.get(point_id)
    if old_row is None:
        return PointComparison(point_id, in_baseline=False, compared=0)
    names = [c for c in compared_columns(list(current)) if c in old_row]
    changes = []
    for name in names:
        new, old = _number(current.get(name)), _number(old_row.get(name))
        rtol, atol = tolerances.for_metric(name)
        if new is None or old is None:
            same = new is None and old is None
        else:
            same = new == old or abs(new - old) <= atol + rtol * abs(old)
        if not same:
            changes.append(MetricChange(name, old, new, rtol, atol))
    return PointComparison(point_id, in_baseline=True, compared=len(names), changes=tuple(changes))


def write_baseline(table_parquet: Path, dest: Path, provenance: Mapping[str, Any]) -> Path:
    """Record a sweep's ``table.parquet`` as the baseline ``dest`` (a ``.parquet`` file, or a
    directory that gets ``table.parquet`` and ``baseline.json``), atomically; returns the table.

    Args:
        table_parquet: the sweep's table.
        dest: the baseline path (as given to ``--baseline``).
        provenance: what to record in ``baseline.json`` besides the dynarm and Python versions,
            the platform and the time (the sweep name and hash, ...).
    """
    target = baseline_table_path(dest)
    target.parent.mkdir(parents=True, exist_ok=True)
    with atomic_write(target) as tmp:
        shutil.copyfile(table_parquet, tmp)
    if target.name == BASELINE_TABLE and Path(dest).suffix != ".parquet":
        info = {
            **provenance,
            "recorded": utc_now(),
            "dynarm_version": __version__,
            "python": platform.python_version(),
            "platform": platform.platform(),
            "machine": platform.machine(),
            "blas": _blas(),
            "versions": {d: _version(d) for d in _RECORDED_DISTRIBUTIONS},
        }
        with atomic_write(target.parent / BASELINE_FILE) as tmp:
            tmp.write_text(json.dumps(info, indent=2, sort_keys=True) + "\n", encoding="utf-8")
    return target


#: Libraries whose builds may change a metric in its last digits (recorded in ``baseline.json``).
_RECORDED_DISTRIBUTIONS = ("numpy", "scipy", "pin", "dartpy", "daqp", "qpsolvers", "numba")


def _blas() -> str | None:
    """numpy's BLAS: ``name version`` (``None`` when numpy does not say)."""
    import numpy as np

    try:
        info = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
    except (TypeError, KeyError, AttributeError):
        return None
    return f"{info.get('name', '?')} {info.get('version', '?')}"


def _version(distribution: str) -> str | None:
    """The installed version of a distribution (``None`` when not installed)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(distribution)
    except PackageNotFoundError:
        return None
