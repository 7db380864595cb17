"""The summary of a recorded run (``summary.json``): one versioned schema for plan, sim, analyze.

:func:`summarize` turns a run (a :class:`~dynarm_cli.runs.dataset.Dataset` of any source, or the
log view of one) into a :class:`RunSummary`; :func:`write_summary` writes it atomically and
:func:`read_summary` reads it back (the one typed way in: sweeps resume from it).
Every field and its unit is documented in ``docs/summary.md``.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.log.records import LogData
from dynarm_cli.metrics.analysis_types import RunAnalysis
from dynarm_cli.metrics.flight import FlightMetrics
from dynarm_cli.metrics.limits import (
    JointUsage,
    RotorUsage,
    Saturation,
    joint_usage,
    rotor_usage,
    saturation,
)
from dynarm_cli.metrics.log_view import log_view
from dynarm_cli.metrics.result import JsonResult, ResultFormatError
from dynarm_cli.metrics.solver import RunTotals, run_totals
from dynarm_cli.metrics.tracking import Tracking, measured_tracking, tracking
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.trajectory.diagnostics import (
    DEFAULT_ACCELERATION_STEP_THRESHOLD,
    acceleration_steps,
)

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel

#: Version of the summary schema (2: typed schema of docs/summary.md, ``saturation``, ``timing``).
SUMMARY_VERSION = 2


@dataclass(frozen=True)
class RunTiming(JsonResult):
    """Wall-clock cost of a simulation.

    Attributes:
        wall_time: controller + engine time, set-up excluded [s].
        real_time_factor: simulated seconds per wall-clock second (``None``: unmeasurably fast).
    """

    wall_time: float
    real_time_factor: float | None


#: Most steps listed by :class:`ReferenceSteps` (the count is of all of them).
MAX_LISTED_STEPS = 20


@dataclass(frozen=True)
class ReferenceSteps(JsonResult):
    """Steps in the end-effector reference acceleration larger than a threshold
    (:mod:`dynarm_cli.trajectory.diagnostics`; the paper's figure-eight has one at each crossing).

    Attributes:
        threshold: the scenario's ``planner.acceleration_step_threshold`` [m/s²].
        count: steps above it.
        largest: the largest step [m/s²] (``None``: none above the threshold).
        t_largest: its instant, the control step after the jump [s].
        times: the instants of the first :data:`MAX_LISTED_STEPS` steps [s].
        sizes: their sizes [m/s²].
    """

    threshold: float
    count: int
    largest: float | None
    t_largest: float | None
    times: tuple[float, ...]
    sizes: tuple[float, ...]


def reference_steps(log: LogData, threshold: float) -> ReferenceSteps | None:
    """The :class:`ReferenceSteps` of a log's ``ee_acc_target``; ``None`` without one."""
    acc = np.asarray(log.ee_acc_target, dtype=float)
    if acc.ndim != 2 or acc.shape[0] != log.n_steps or not np.isfinite(acc).any():
        return None
    steps = acceleration_steps(np.asarray(log.t, dtype=float), acc, threshold)
    big = max(steps, key=lambda st: st.size) if steps else None
    return ReferenceSteps(
        threshold=float(threshold),
        count=len(steps),
        largest=big.size if big is not None else None,
        t_largest=big.t_after if big is not None else None,
        times=tuple(st.t_after for st in steps[:MAX_LISTED_STEPS]),
        sizes=tuple(st.size for st in steps[:MAX_LISTED_STEPS]),
    )


def _threshold(settings: dict[str, str]) -> float:
    """The logged ``acceleration_step_threshold`` (older logs: the default) [m/s²]."""
    try:
        value = float(settings.get("acceleration_step_threshold", ""))
    except ValueError:
        return DEFAULT_ACCELERATION_STEP_THRESHOLD
    return value if value > 0 else DEFAULT_ACCELERATION_STEP_THRESHOLD


@dataclass(frozen=True)
class RunSummary(JsonResult):
    """Everything ``summary.json`` holds (see ``docs/summary.md``).

    Attributes:
        summary_version: :data:`SUMMARY_VERSION`.
        kind: ``plan`` or ``sim`` (a dynarm log), ``analysis`` (``dynarm analyze`` of any run).
        robot_name, scenario_name, scenario_hash: run identification.
        complete: ``False`` for a run that stopped early; ``error`` says why.
        settings: run settings as logged (solver, form, case, weights, ...).
        joints: per-joint peaks and limit checks.
        rotors: per-rotor thrust range.
        totals: run-wide statistics.
        tracking: closed-loop tracking errors of the true state (simulations; ``None``
            otherwise; ``tracking.state`` says ``measured`` for a log without the true state).
        tracking_measured: the same errors of the measured (noisy) state, side by side
            (``None`` without it).
        saturation: saturated steps, command and applied.
        timing: wall time and real-time factor (simulations run by dynarm; else ``None``).
        analysis: the metrics of ``dynarm analyze`` (``None`` for plan and sim).
        reference_steps: steps in the reference acceleration above the threshold (``None``:
            the run has no reference acceleration, or the summary predates the field).
        flight_metrics: worst base and end-effector errors of a ``base: floating`` plan or simulation
            (:mod:`dynarm_cli.metrics.flight`; ``None`` for a fixed base and for analyze).
    """

    summary_version: int
    kind: str
    robot_name: str
    scenario_name: str
    scenario_hash: str
    complete: bool
    error: str
    settings: dict[str, str]
    joints: dict[str, JointUsage]
    rotors: dict[str, RotorUsage]
    totals: RunTotals
    tracking: Tracking | None
    saturation: Saturation
    timing: RunTiming | None = None
    tracking_measured: Tracking | None = None
    analysis: RunAnalysis | None = field(default=None)
    reference_steps: ReferenceSteps | None = None
    flight_metrics: FlightMetrics | None = None

    def skeleton_joints(self) -> dict[str, JointUsage]:
        """The skeleton joints' entries."""
        return {n: j for n, j in self.joints.items() if j.group == "skeleton"}

    def _skeleton_peaks(self) -> list[tuple[float, float | None]]:
        """(peak |τ| [N·m], rated [N·m]) per skeleton joint: applied torque for simulations."""
        out = []
        for j in self.skeleton_joints().values():
            peak = j.peak_abs_tau_applied if self.kind == "sim" else None
            peak = j.peak_abs_tau if peak is None else peak
            if peak is not None:
                out.append((peak, j.limit.tau_rated))
        return out

    def peak_skeleton_abs_tau(self) -> float | None:
        """Largest peak ``|τ|`` over the skeleton joints [N·m] (simulations: applied torque)."""
        peaks = self._skeleton_peaks()
        return max(p for p, _ in peaks) if peaks else None

    def peak_skeleton_tau_ratio_rated(self) -> float | None:
        """Largest peak ``|τ|`` / rated torque over the skeleton joints (rated > 0 only)."""
        ratios = [p / r for p, r in self._skeleton_peaks() if r is not None and r > 0]
        return max(ratios) if ratios else None

    def max_thrust_used(self) -> float | None:
        """Largest thrust [N]: applied (simulations), else the ID's."""
        applied = self.tracking.max_thrust_applied if self.tracking is not None else None
        return applied if self.kind == "sim" and applied is not None else self.totals.max_thrust

    def peak_thrust_ratio(self) -> float | None:
        """Largest ``max λ / thrust_max`` over the rotors (applied thrust for simulations)."""
        ratios = []
        for r in self.rotors.values():
            peak = r.max_thrust_applied if self.kind == "sim" else None
            peak = r.max_thrust if peak is None else peak
            if peak is not None and r.limit.thrust_max:
                ratios.append(peak / r.limit.thrust_max)
        return max(ratios) if ratios else None


def summarize(
    run: Dataset | LogData,
    timing: RunTiming | None = None,
    *,
    robot: RobotModel | None = None,
) -> RunSummary:
    """The :class:`RunSummary` of a run.

    Args:
        run: the run's :class:`~dynarm_cli.runs.dataset.Dataset` (plan, simulate and analyze
            load theirs through the adapter of the source, :mod:`dynarm_cli.runs.sources`), or
            its :class:`~dynarm_cli.log.records.LogData` view when the caller already has it.
            A dataset is summarised through :func:`~dynarm_cli.metrics.log_view.log_view`: a
            dynarm log's dataset gives the summary of the log itself.
        timing: wall time of the run that wrote it, if known.
        robot: the robot model of a dataset read from a bag (limits, FK); unused for a log.
    """
    log = log_view(run, robot) if isinstance(run, Dataset) else run
    meta = log.meta
    return RunSummary(
        summary_version=SUMMARY_VERSION,
        kind=meta.kind,
        robot_name=meta.robot_name,
        scenario_name=meta.scenario_name,
        scenario_hash=meta.scenario_hash,
        complete=bool(log.complete),
        error=log.error,
        settings=dict(meta.settings),
        joints=joint_usage(log),
        rotors=rotor_usage(log),
        totals=run_totals(log),
        tracking=tracking(log),
        saturation=saturation(log),
        timing=timing,
        tracking_measured=measured_tracking(log),
        reference_steps=reference_steps(log, _threshold(dict(meta.settings))),
    )


def summary_text(summary: JsonResult) -> str:
    """JSON text of a result (indent 2, ``null`` for undefined values, final newline)."""
    return json.dumps(summary.to_json(), indent=2, allow_nan=False, ensure_ascii=False) + "\n"


def write_summary(summary: JsonResult, path: Path) -> None:
    """Write a result as JSON to ``path`` atomically."""
    with atomic_write(Path(path)) as tmp:
        tmp.write_text(summary_text(summary), encoding="utf-8")


def read_summary(path: Path) -> RunSummary:
    """The :class:`RunSummary` of a ``summary.json``.

    Raises:
        ResultFormatError: unreadable file, not JSON, another schema version or a bad field.
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ResultFormatError(f"{path}: cannot read the summary ({exc})") from None
    version = data.get("summary_version") if isinstance(data, dict) else None
    if version != SUMMARY_VERSION:
        raise ResultFormatError(
            f"{path}: summary_version: {version!r} is not supported (allowed: {SUMMARY_VERSION}; "
            "re-run the plan or simulation to rewrite it)"
        )
    return RunSummary.from_json(data, str(path))


@dataclass(frozen=True)
class RunSummaries(JsonResult):
    """``summary.json`` of ``dynarm analyze`` over several runs: one summary per run."""

    summary_version: int
    runs: tuple[RunSummary, ...]
