"""The flight table of the report: the must-show numbers of each flight run (issue 15).

One row per flight log (``base: floating``), in input order, from
:func:`~dynarm_cli.report.flight_data.flight_numbers` (the run's ``flight.json``, else the same
numbers computed from the log): base drift and attitude, end-effector error, the peak thrust and
joint-torque ratios to their limits, the dynamics residual of a plan, and whether the run meets
the issue's bounds for its task — a hover (the end-effector target does not move): drift ≤ 5 mm
and attitude ≤ 0.5°; a motion: end effector ≤ 1 cm, base within 2 cm and 2°; always thrust and
torque within their limits, and a plan's residual ≤ 1e-6 on all rows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from dynarm_cli.report.flight_data import FlightNumbers, flight_numbers
from dynarm_cli.report.flight_select import flight_controller, is_flight
from dynarm_cli.report.paper_tables import NA, TextTable
from dynarm_cli.report.select import LogInfo

#: Issue 15's bounds: hover drift [m] and attitude [deg]; swing ee [m], base [m] and [deg];
#: planned residual [N, N·m].
HOVER_DRIFT, HOVER_ATTITUDE_DEG = 5e-3, 0.5
SWING_EE, SWING_BASE, SWING_ATTITUDE_DEG = 1e-2, 2e-2, 2.0
PLAN_RESIDUAL = 1e-6

HEADER: tuple[str, ...] = (
    "#",
    "scenario",
    "run",
    "task",
    "time [s]",
    "base drift max [mm]",
    "attitude max [°]",
    "ee error max [mm]",
    "peak λ / λ_max",
    "peak |τ| / τ_peak",
    "residual max [N·m]",
    "issue 15 bounds",
)


def is_hover(info: LogInfo) -> bool:
    """The end-effector target does not move (a hover in a held posture)."""
    target = info.log.ee_pos_target
    return bool(target.size) and float(np.max(np.ptp(target, axis=0))) < 1e-9


def _num(value: float | None, fmt: str, scale: float = 1.0) -> str:
    if value is None or not math.isfinite(value):
        return NA
    return format(value * scale, fmt)


def bounds_text(n: FlightNumbers, hover: bool) -> str:
    """``"met"`` or ``"missed: ee 84.1 mm > 10 mm"`` (every bound the run misses)."""
    att = math.degrees(n.base_attitude_error)
    checks: list[tuple[bool, str]] = []
    if hover:
        checks.append(
            (
                n.base_position_error <= HOVER_DRIFT,
                f"drift {1e3 * n.base_position_error:.3g} mm > {1e3 * HOVER_DRIFT:g} mm",
            )
        )
        checks.append((att <= HOVER_ATTITUDE_DEG, f"attitude {att:.3g}° > {HOVER_ATTITUDE_DEG:g}°"))
    else:
        checks.append(
            (n.ee_error <= SWING_EE, f"ee {1e3 * n.ee_error:.3g} mm > {1e3 * SWING_EE:g} mm")
        )
        checks.append(
            (
                n.base_position_error <= SWING_BASE,
                f"base {1e3 * n.base_position_error:.3g} mm > {1e3 * SWING_BASE:g} mm",
            )
        )
        checks.append((att <= SWING_ATTITUDE_DEG, f"attitude {att:.3g}° > {SWING_ATTITUDE_DEG:g}°"))
    checks.append((n.thrust_ratio <= 1.0 + 1e-9, f"thrust {n.thrust_ratio:.3g} λ_max"))
    checks.append((n.torque_ratio <= 1.0 + 1e-9, f"torque {n.torque_ratio:.3g} τ_peak"))
    if n.residual is not None:
        checks.append((n.residual <= PLAN_RESIDUAL, f"residual {n.residual:.2g} > 1e-6"))
    missed = [text for ok, text in checks if not ok]  # a NaN compares False: missed
    return "met" if not missed else "missed: " + ", ".join(missed)


def flight_rows(infos: Sequence[LogInfo]) -> list[tuple[tuple[str, ...], FlightNumbers]]:
    """The cells of each flight log's row, with the numbers they show."""
    out: list[tuple[tuple[str, ...], FlightNumbers]] = []
    for info in infos:
        if not is_flight(info) or info.log.n_steps == 0:
            continue
        n = flight_numbers(info.log)
        hover = is_hover(info)
        run = info.kind + (f", {flight_controller(info)}" if flight_controller(info) else "")
        cells = (
            f"#{info.index}",
            info.log.meta.scenario_name,
            run,
            "hover" if hover else info.task_type or "task",
            _num(n.duration, ".3g"),
            _num(n.base_position_error, ".3g", 1e3),
            _num(n.base_attitude_error, ".3g", 180.0 / math.pi),
            _num(n.ee_error, ".3g", 1e3),
            _num(n.thrust_ratio, ".3f"),
            _num(n.torque_ratio, ".3f"),
            _num(n.residual, ".2g"),
            bounds_text(n, hover) + ("" if info.log.complete else f" ({info.incomplete_note})"),
        )
        out.append((cells, n))
    return out


def flight_table(infos: Sequence[LogInfo]) -> TextTable | None:
    """The flight table of the report's logs, or ``None`` when none is a flight log."""
    rows = flight_rows(infos)
    if not rows:
        return None
    sources = sorted({n.source for _, n in rows})
    return TextTable(
        key="flight",
        title="Flight: the must-show numbers (issue 15)",
        header=HEADER,
        rows=tuple(cells for cells, _ in rows),
        note=(
            "Worst over the run (simulation: the true DART state). Bounds: hover drift ≤ 5 mm, "
            "attitude ≤ 0.5°; motion ee ≤ 10 mm, base ≤ 20 mm and 2°; λ ≤ λ_max, |τ| ≤ τ_peak; "
            f"plan residual ≤ 1e-6 N·m. From {', '.join(sources)}."
        ),
    )
