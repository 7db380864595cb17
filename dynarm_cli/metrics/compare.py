"""Runs side by side: one row of typed metrics per :func:`~dynarm_cli.metrics.analysis.analyze`
result (``dynarm analyze`` with several runs, ``comparison.json``).

When any run is a flight log (its summary has ``flight_metrics``), every row also has
``base`` and the ``flight_metrics.<field>`` columns (``None`` for a run without them), e.g. the
whole-body controller and the multirotor baseline on the same swing."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, fields

from dynarm_cli.metrics.analysis_types import RunAnalysis
from dynarm_cli.metrics.flight import FlightMetrics
from dynarm_cli.metrics.result import JsonResult
from dynarm_cli.metrics.summary import RunSummary

Cell = float | int | str | bool | None


def _torque(a: RunAnalysis, series: str, what: str) -> Cell:
    t = a.joint_totals.torques.get(series)
    return None if t is None else getattr(t, what)


#: Column → how to read it from an analysis.
COMPARE_COLUMNS: dict[str, Callable[[RunAnalysis], Cell]] = {
    "duration": lambda a: a.duration,
    "steps": lambda a: a.steps,
    "ee_source": lambda a: a.ee.source,
    "ee_pos_error_max": lambda a: a.ee.pos_error.norm.max if a.ee.pos_error else None,
    "ee_pos_error_rms": lambda a: a.ee.pos_error.norm.rms if a.ee.pos_error else None,
    "ee_vel_error_max": lambda a: a.ee.vel_error.norm.max if a.ee.vel_error else None,
    "skeleton_q_error_max": lambda a: a.joint_totals.skeleton_q_error_max,
    "vectoring_q_error_max": lambda a: a.joint_totals.vectoring_q_error_max,
    "tau_max_ratio_to_rated": lambda a: _torque(a, "tau", "max_ratio_to_rated"),
    "tau_time_over_rated": lambda a: _torque(a, "tau", "time_over_rated"),
    "tau_meas_time_saturated": lambda a: _torque(a, "tau_meas", "time_saturated"),
    "max_thrust": lambda a: a.rotor_totals.max_thrust,
    "thrust_time_saturated": lambda a: a.rotor_totals.time_saturated,
    "thrust_time_clamped": lambda a: a.rotor_totals.time_clamped_max_rotor,
    "solve_time_median_us": lambda a: a.solve_time_us.median if a.solve_time_us else None,
    "solve_time_p95_us": lambda a: a.solve_time_us.p95 if a.solve_time_us else None,
    "solve_time_max_us": lambda a: a.solve_time_us.max if a.solve_time_us else None,
    "id_tau_diff_max": lambda a: a.id_check.tau_diff_max,
    "id_thrust_diff_max": lambda a: a.id_check.thrust_diff_max,
    "id_consistent": lambda a: a.id_check.consistent if a.id_check.skipped is None else None,
}


@dataclass(frozen=True)
class ComparisonRow(JsonResult):
    """One run: its name (``#i`` suffixes make duplicates unique), files, the
    :data:`COMPARE_COLUMNS` values (``None`` when the run lacks one) and the skipped count."""

    run: str
    files: str
    values: dict[str, Cell]
    skipped: int

    def flat(self) -> dict[str, Cell]:
        """``run``, ``files``, every column, ``skipped`` as one mapping (JSON rows, tables)."""
        return {"run": self.run, "files": self.files, **self.values, "skipped": self.skipped}


def compare_runs(results: Sequence[RunSummary]) -> list[ComparisonRow]:
    """One :class:`ComparisonRow` per analysed run (each must carry its ``analysis``)."""
    rows: list[ComparisonRow] = []
    seen: dict[str, int] = {}
    flight = any(r.flight_metrics is not None for r in results)
    for i, result in enumerate(results):
        a = result.analysis
        if a is None:
            raise ValueError(f"run {i + 1} has no analysis section (allowed: analyze() results)")
        name = a.name or f"run{i + 1}"
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            name = f"{name}#{seen[name]}"
        values: dict[str, Cell] = {column: read(a) for column, read in COMPARE_COLUMNS.items()}
        if flight:
            values["base"] = a.base
            fm = result.flight_metrics
            for f in fields(FlightMetrics):
                values[f"flight_metrics.{f.name}"] = None if fm is None else getattr(fm, f.name)
        rows.append(
            ComparisonRow(
                run=name,
                files=", ".join(a.source.files),
                values=values,
                skipped=len(a.skipped),
            )
        )
    return rows
