"""A sweep as a CI gate: expectations checked on every point, a baseline compared, one verdict.

:func:`prepare_gate` resolves the expectations before anything runs (an unknown metric, joint or
rotor is a :class:`~dynarm_cli.sweep.errors.SweepError`); :func:`evaluate_gate` checks them on
the finished points' summaries and compares the table with a baseline. Exit codes
(:attr:`GateResult.exit_code`, ``docs/sweeps.md``):

- ``0``: every point ran and every expectation (and the baseline) held;
- ``1``: an expectation or the baseline comparison failed;
- ``2``: usage or input error (raised before this module is reached);
- ``3``: points crashed (also when expectations failed: the gate is incomplete).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from dynarm_cli.errors import DynarmError
from dynarm_cli.metrics.expect import (
    Expectation,
    ExpectationCheck,
    check_expectation,
    resolve_expectations,
    robot_names,
)
from dynarm_cli.metrics.result import ResultFormatError
from dynarm_cli.metrics.summary import read_summary
from dynarm_cli.scenario import load_scenario
from dynarm_cli.scenario.expect import Bound
from dynarm_cli.sweep.baseline import (
    BaselineTable,
    PointComparison,
    Tolerances,
    compare_point,
    compared_columns,
    read_table_rows,
)
from dynarm_cli.sweep.errors import SweepError
from dynarm_cli.sweep.points import SweepPoint
from dynarm_cli.sweep.runner import POINTS_DIR, SUMMARY_FILE, PointResult
from dynarm_cli.sweep.spec import Sweep

__all__ = [
    "EXIT_CRASHED",
    "EXIT_FAILED",
    "EXIT_OK",
    "GatePlan",
    "GateResult",
    "PointGate",
    "evaluate_gate",
    "prepare_gate",
]

#: Exit codes of a gate (2, a usage or input error, is every DynarmError's).
EXIT_OK, EXIT_FAILED, EXIT_CRASHED = 0, 1, 3


@dataclass(frozen=True)
class GatePlan:
    """The expectations of every point, resolved before the run.

    Attributes:
        sweep_name: the sweep.
        expectations: point index -> its expectations (sweep ``expect`` merged over the base
            scenario's, wildcards expanded with the point's robot).
    """

    sweep_name: str
    expectations: dict[int, tuple[Expectation, ...]]

    @property
    def count(self) -> int:
        """Expectations per point (the largest number, for messages)."""
        return max((len(e) for e in self.expectations.values()), default=0)


def prepare_gate(sweep: Sweep, points: list[SweepPoint]) -> GatePlan:
    """Resolve the expectations of every point: the base scenario's ``expect`` with the sweep's
    ``expect`` over it (same key: the sweep's bound), checked against the point's robot.

    Raises:
        SweepError: an unknown metric, joint or rotor, a wildcard outside a name, a simulation
            metric in a plan sweep (``<file>: expect.<key>: … (allowed: …)``).
    """
    try:
        base = load_scenario(sweep.base_path)
    except DynarmError as exc:
        raise SweepError(f"{sweep.source}: base: {exc}") from None
    merged: dict[str, tuple[Bound, str]] = {
        k: (b, f"{base.source}: expect") for k, b in base.expect.items()
    }
    merged.update({k: (b, f"{sweep.source}: expect") for k, b in sweep.spec.expect.items()})
    names: dict[Path, tuple[tuple[str, ...], tuple[str, ...]]] = {}
    out: dict[int, tuple[Expectation, ...]] = {}
    mode: Literal["plan", "simulate"] = "simulate" if sweep.mode == "simulate" else "plan"
    for point in points:
        if point.robot_file not in names:
            names[point.robot_file] = robot_names(point.robot_file)
        joints, rotors = names[point.robot_file]
        resolved: list[Expectation] = []
        for key, (bound, origin) in merged.items():
            resolved += resolve_expectations(
                {key: bound},
                origin=origin,
                joints=joints,
                rotors=rotors,
                mode=mode,
                error=SweepError,
            )
        out[point.index] = tuple(resolved)
    return GatePlan(sweep_name=sweep.name, expectations=out)


@dataclass(frozen=True)
class PointGate:
    """One point's verdict.

    Attributes:
        point: the point.
        status: ``ok``, ``failed`` (crashed) or ``missing`` (no readable summary).
        error: why it crashed (``error_type: message``; ``""`` for ok points).
        wall_time: its wall time [s].
        checks: one per expectation (empty for a point without a summary).
        expectations: the point's expectations (also those not checked: crashed points).
        baseline: its comparison with the baseline (``None``: no baseline given).
    """

    point: SweepPoint
    status: str
    error: str
    wall_time: float
    checks: tuple[ExpectationCheck, ...]
    expectations: tuple[Expectation, ...]
    baseline: PointComparison | None = None

    @property
    def crashed(self) -> bool:
        """Whether the point has no result to check."""
        return self.status != "ok"

    @property
    def ok(self) -> bool:
        """Ran, every expectation held, and no baseline change."""
        baseline_ok = self.baseline is None or self.baseline.ok
        return not self.crashed and all(c.ok for c in self.checks) and baseline_ok

    def name(self) -> str:
        """``#2 3f2a9c01d4e5 (sim.joint_pd.kp=20)``: the point in messages."""
        label = self.point.label()
        return f"#{self.point.index} {self.point.point_id}" + (f" ({label})" if label else "")


@dataclass(frozen=True)
class GateResult:
    """The verdict of a gate sweep.

    Attributes:
        sweep_name: the sweep.
        points: one per point, in expansion order.
        baseline_path: the baseline table compared with (``None``: none).
        tolerances: the tolerances of the comparison.
        baseline_only_columns: metric columns of the baseline this run does not have (and the
            reverse: ``current_only_columns``) — a schema change, reported, not failed.
    """

    sweep_name: str
    points: tuple[PointGate, ...]
    baseline_path: Path | None = None
    tolerances: Tolerances | None = None
    baseline_only_columns: tuple[str, ...] = ()
    current_only_columns: tuple[str, ...] = ()

    def crashed(self) -> list[PointGate]:
        """Points that did not run to a summary."""
        return [p for p in self.points if p.crashed]

    def failed_checks(self) -> list[tuple[PointGate, ExpectationCheck]]:
        """Every failed expectation, by point."""
        return [(p, c) for p in self.points for c in p.checks if not c.ok]

    def baseline_changes(self) -> list[PointGate]:
        """Points whose baseline comparison failed."""
        return [p for p in self.points if p.baseline is not None and not p.baseline.ok]

    @property
    def checks(self) -> int:
        """Expectation checks made (point × expectation, crashed points excluded)."""
        return sum(len(p.checks) for p in self.points)

    @property
    def exit_code(self) -> int:
        """3 when points crashed, else 1 when a check failed, else 0."""
        if self.crashed():
            return EXIT_CRASHED
        if self.failed_checks() or self.baseline_changes():
            return EXIT_FAILED
        return EXIT_OK

    def verdict(self) -> str:
        """``passed``, ``failed`` or ``incomplete`` (points crashed)."""
        return {EXIT_OK: "passed", EXIT_FAILED: "failed"}.get(self.exit_code, "incomplete")

    def failure_lines(self) -> list[str]:
        """One line per failure, naming the point, the metric, the bound and the value."""
        lines = [f"point {p.name()}: crashed: {p.error}" for p in self.crashed()]
        lines += [f"point {p.name()}: {c.message()}" for p, c in self.failed_checks()]
        lines += [
            f"point {p.name()}: baseline: {p.baseline.message()}"
            for p in self.baseline_changes()
            if p.baseline is not None
        ]
        return lines


def evaluate_gate(
    plan: GatePlan,
    points: tuple[SweepPoint, ...],
    results: tuple[PointResult, ...],
    out_dir: Path,
    *,
    table_parquet: Path | None = None,
    baseline: BaselineTable | None = None,
    tolerances: Tolerances | None = None,
) -> GateResult:
    """Check every finished point's summary against its expectations, and the sweep's table
    against ``baseline``.

    Args:
        plan: from :func:`prepare_gate`.
        points: the sweep's points.
        results: their results (:attr:`~dynarm_cli.sweep.api.SweepResult.results`).
        out_dir: the sweep's output directory (the points' ``summary.json``).
        table_parquet: this run's table (needed with ``baseline``).
        baseline: the recorded table to compare with, or ``None``.
        tolerances: the comparison's tolerances (default: exact).
    """
    by_index: Mapping[int, PointResult] = {r.index: r for r in results}
    rows: dict[str, dict[str, object]] = {}
    columns: tuple[str, ...] = ()
    tolerances = tolerances or Tolerances()
    if baseline is not None and table_parquet is not None:
        columns, table_rows = read_table_rows(table_parquet)
        rows = {str(r["point.id"]): r for r in table_rows}
    gates: list[PointGate] = []
    for point in points:
        result = by_index.get(point.index)
        expectations = plan.expectations.get(point.index, ())
        status = result.status if result is not None else "missing"
        error = f"{result.error_type}: {result.error}" if result and result.status != "ok" else ""
        checks: tuple[ExpectationCheck, ...] = ()
        if status == "ok":
            try:
                summary = read_summary(Path(out_dir) / POINTS_DIR / point.point_id / SUMMARY_FILE)
            except ResultFormatError as exc:
                status, error = "missing", f"ResultFormatError: {exc}"
            else:
                checks = tuple(check_expectation(e, summary) for e in expectations)
        comparison = None
        if baseline is not None and status == "ok":
            comparison = compare_point(
                point.point_id, rows.get(point.point_id, {}), baseline, tolerances
            )
        gates.append(
            PointGate(
                point=point,
                status=status,
                error=error,
                wall_time=result.wall_time if result is not None else 0.0,
                checks=checks,
                expectations=expectations,
                baseline=comparison,
            )
        )
    ours = set(compared_columns(columns)) if baseline is not None else set()
    theirs = set(compared_columns(baseline.columns)) if baseline is not None else set()
    return GateResult(
        sweep_name=plan.sweep_name,
        points=tuple(gates),
        baseline_path=baseline.path if baseline is not None else None,
        tolerances=tolerances if baseline is not None else None,
        baseline_only_columns=tuple(sorted(theirs - ours)),
        current_only_columns=tuple(sorted(ours - theirs)),
    )
