"""Run-wide statistics of a log: steps, duration, ID residual and solve times, flagged steps."""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

import numpy as np

from dynarm_cli.log.records import LogData
from dynarm_cli.metrics.result import JsonResult, num, peak_abs


@dataclass(frozen=True)
class SolveTimes(JsonResult):
    """Median, 95th percentile (linear interpolation) and max of the ID solve time [µs]."""

    median: float | None
    p95: float | None
    max: float | None


def solve_times(solve_time_s: np.ndarray) -> SolveTimes:
    """:class:`SolveTimes` of solve times given in seconds."""
    us = np.asarray(solve_time_s, dtype=np.float64) * 1e6
    if us.size == 0:
        return SolveTimes(None, None, None)
    return SolveTimes(
        median=num(np.median(us)), p95=num(np.percentile(us, 95.0)), max=num(np.max(us))
    )


@dataclass(frozen=True)
class RunTotals(JsonResult):
    """Run-wide statistics.

    Attributes:
        steps: control steps.
        duration: time of the last step minus the first [s].
        max_residual: largest ``‖τ + Bλ − rnea‖∞`` [N·m].
        solve_time_us: ID solve times [µs].
        flagged_steps: least-violation steps.
        first_flagged_t: time of the first one [s].
        status_counts: ID status → steps.
        peak_ee_speed: largest ``‖ee_vel‖`` [m/s].
        max_ee_pos_error: largest ``‖ee_pos − ee_pos_target‖`` [m].
        peak_abs_tau: largest ID ``|τ|`` of any joint [N·m].
        max_thrust: largest ID thrust of any rotor [N].
    """

    steps: int
    duration: float | None
    max_residual: float | None
    solve_time_us: SolveTimes
    flagged_steps: int
    first_flagged_t: float | None
    status_counts: dict[str, int]
    peak_ee_speed: float | None
    max_ee_pos_error: float | None
    peak_abs_tau: float | None
    max_thrust: float | None


def run_totals(log: LogData) -> RunTotals:
    """:class:`RunTotals` of a log."""
    n = log.n_steps
    flagged = np.flatnonzero(np.asarray(log.flagged, dtype=bool))
    ee_speed = np.linalg.norm(log.ee_vel, axis=1) if n else np.empty(0)
    ee_err = np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1) if n else np.empty(0)
    return RunTotals(
        steps=n,
        duration=num(log.t[-1] - log.t[0]) if n else 0.0,
        max_residual=peak_abs(np.asarray(log.residual)),
        solve_time_us=solve_times(log.solve_time),
        flagged_steps=int(flagged.size),
        first_flagged_t=num(log.t[flagged[0]]) if flagged.size else None,
        status_counts=dict(sorted(Counter(log.status).items())),
        peak_ee_speed=num(np.max(ee_speed)) if n else None,
        max_ee_pos_error=num(np.max(ee_err)) if n else None,
        peak_abs_tau=peak_abs(log.tau),
        max_thrust=num(np.max(log.thrust)) if log.thrust.size else None,
    )
