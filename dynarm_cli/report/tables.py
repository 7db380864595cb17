"""The report's tables as rows of text cells: metrics, provenance, Table II and Table III.

Metrics come from :func:`dynarm_cli.metrics.summary.summarize`; only what it does not hold (the
applied-torque ratios of a sim log) is derived here. Table II (the robot's parameters) is read
from the logs' metadata and robot model, Table III (the ID weights) from the logs' settings.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime

import numpy as np

from dynarm_cli import __version__
from dynarm_cli.metrics.summary import RunSummary, summarize
from dynarm_cli.report.select import LogInfo

#: Text of a value that does not apply (e.g. tracking error of a plan log).
NA = "–"

#: (header, tooltip) of every metrics column, in order.
METRIC_COLUMNS: tuple[tuple[str, str], ...] = (
    ("#", "position of the log in the report input"),
    ("scenario", "scenario name"),
    (
        "kind",
        "plan (open-loop inverse dynamics), sim (closed loop in DART) or robot (a recorded "
        "robot run read from a bag)",
    ),
    ("controller / case", "sim.controller (sim logs) and the Table III case or the weights"),
    (
        "ee err max [mm]",
        "max ‖p − p_target‖ of the simulated end effector's true position (sim logs); "
        "'(meas. x)': of the measured state, when sensor noise makes it differ",
    ),
    ("ee err RMS [mm]", "RMS of ‖p − p_target‖ (sim logs)"),
    ("peak |τ| [N·m]", "largest skeleton joint torque (sim: applied torque)"),
    ("|τ| / rated", "largest ratio of peak |τ| to the joint's rated torque"),
    ("|τ| / peak", "largest ratio of peak |τ| to the joint's peak torque"),
    ("max λ [N]", "largest rotor thrust (sim: applied thrust)"),
    ("λ limit [N]", "thrust_max of the rotors"),
    (
        "sat. τ / λ",
        "steps with a torque / thrust command at its limit (within 1e-6), and applied (sim)",
    ),
    ("flagged", "least-violation ID steps (no input within every limit)"),
    (
        "ID solve med / p95 [µs]",
        "wall time of the inverse-dynamics QP per step ('–': the controller solves no QP)",
    ),
    ("status", "complete, or incomplete with the error of a run that stopped early"),
)

#: Headers of the provenance table.
PROVENANCE_COLUMNS: tuple[str, ...] = (
    "#",
    "file",
    "scenario",
    "scenario hash",
    "robot",
    "dynarm",
    "pinocchio",
    "dartpy",
    "QP solver",
)


def _fmt(value: float | None, digits: int = 2, scale: float = 1.0) -> str:
    """``value * scale`` with ``digits`` decimals, or :data:`NA`."""
    if value is None or not math.isfinite(float(value)):
        return NA
    return f"{float(value) * scale:.{digits}f}"


def _span(values: np.ndarray) -> str:
    """``"38"`` or ``"20–38"`` for a set of limits."""
    finite = values[np.isfinite(values)]
    if finite.size == 0:
        return "∞"
    lo, hi = float(np.min(finite)), float(np.max(finite))
    return f"{hi:g}" if math.isclose(lo, hi) else f"{lo:g}–{hi:g}"


def _torque_metrics(info: LogInfo, summary: RunSummary) -> tuple[str, str, str]:
    """Peak skeleton |τ| and its largest ratios to the rated and peak limits."""
    names = info.log.meta.skeleton_joints or info.log.meta.joint_names
    applied = info.log.tau_applied is not None
    peaks: list[float] = []
    rated: list[float] = []
    peak: list[float] = []
    for name in names:
        j = summary.joints[name]
        value = j.peak_abs_tau_applied if applied else j.peak_abs_tau
        if value is None:
            continue
        peaks.append(value)
        for limit, out in ((j.limit.tau_rated, rated), (j.limit.tau_peak, peak)):
            if limit:
                out.append(value / limit)
    return (
        _fmt(max(peaks) if peaks else None),
        _fmt(max(rated) if rated else None),
        _fmt(max(peak) if peak else None),
    )


def _count(value: int | None) -> str:
    return NA if value is None else str(value)


def _saturation(summary: RunSummary) -> str:
    """``"torque / thrust"`` saturated command steps, and the applied ones of a simulation."""
    sat = summary.saturation
    text = f"{_count(sat.torque.command)} / {_count(sat.thrust.command)}"
    if sat.torque.applied is not None or sat.thrust.applied is not None:
        text += f" (applied {_count(sat.torque.applied)} / {_count(sat.thrust.applied)})"
    return text


def _measured_note(summary: RunSummary) -> str:
    """``" (meas. x)"``: the measured state's max ee error [mm] where it differs from the true."""
    true, meas = summary.tracking, summary.tracking_measured
    if true is None or meas is None or true.state != "true":
        return ""
    if meas.ee_pos_error_max == true.ee_pos_error_max:
        return ""
    return f" (meas. {_fmt(meas.ee_pos_error_max, 2, 1e3)})"


def _solve_text(median: float | None, p95: float | None, largest: float | None) -> str:
    """``"2.5 / 17.0"`` [µs], or :data:`NA` when no QP was solved (every solve time is 0)."""
    if largest is None or not math.isfinite(float(largest)) or float(largest) <= 0.0:
        return NA
    return f"{_fmt(median, 1)} / {_fmt(p95, 1)}"


def metrics_rows(infos: Sequence[LogInfo]) -> list[list[str]]:
    """One row of :data:`METRIC_COLUMNS` cells per log."""
    rows: list[list[str]] = []
    for info in infos:
        summary = summarize(info.log)
        totals, tracking = summary.totals, summary.tracking
        solve = totals.solve_time_us
        peak_tau, ratio_rated, ratio_peak = _torque_metrics(info, summary)
        max_thrust = totals.max_thrust
        if tracking is not None and tracking.max_thrust_applied is not None:
            max_thrust = tracking.max_thrust_applied
        variant = info.short_variant
        who = f"{info.controller}, {variant}" if info.controller else variant
        if info.kind == "robot":
            who = f"recorded ({info.recorded_format})"
        rows.append(
            [
                str(info.index),
                info.log.meta.scenario_name,
                info.kind,
                who,
                _fmt(tracking.ee_pos_error_max if tracking else None, 2, 1e3)
                + _measured_note(summary),
                _fmt(tracking.ee_pos_error_rms if tracking else None, 2, 1e3),
                peak_tau,
                ratio_rated,
                ratio_peak,
                _fmt(max_thrust),
                _span(info.log.meta.thrust_max),
                _saturation(summary),
                str(totals.flagged_steps),
                _solve_text(solve.median, solve.p95, solve.max),
                info.incomplete_note or "complete",
            ]
        )
    return rows


@dataclass(frozen=True)
class Provenance:
    """Where the report's numbers come from.

    Attributes:
        date: when the report was made (UTC).
        dynarm_version: version of the dynarm that made the report.
        rows: one row of :data:`PROVENANCE_COLUMNS` cells per log.
        folder: the folder of every log (``""``: none shared); the file cells are relative to it.
        hashes: full scenario hash of each log (``""``: none).
    """

    date: datetime
    dynarm_version: str
    rows: list[list[str]]
    folder: str = ""
    hashes: tuple[str, ...] = ()

    @property
    def date_text(self) -> str:
        """``YYYY-MM-DD HH:MM:SS UTC``."""
        return self.date.strftime("%Y-%m-%d %H:%M:%S UTC")


#: Hex digits of a scenario hash shown in the tables (the HTML gives the full hash on hover).
HASH_DIGITS = 12


def common_folder(paths: Sequence[str]) -> str:
    """The folder all ``paths`` share (``""`` for fewer than two, or none), ending in ``/``."""
    real = [p for p in paths if not p.startswith("<")]
    if len(real) < 2:
        return ""
    folder = os.path.commonpath([os.path.dirname(p) for p in real]) if real else ""
    return folder.rstrip("/") + "/" if folder not in ("", "/", ".") else ""


def provenance(infos: Sequence[LogInfo], date: datetime) -> Provenance:
    """File, scenario name and hash, robot and the versions each log was made with.

    The file column is relative to the folder every log shares (:attr:`Provenance.folder`), so
    the table shows whole file names; hashes are cut to :data:`HASH_DIGITS` digits (the full
    ones are in :attr:`Provenance.hashes`).
    """
    folder = common_folder([info.source for info in infos])
    rows = []
    hashes = []
    for info in infos:
        meta = info.log.meta
        versions = meta.versions
        solver = meta.settings.get("solver", "")
        solver_version = versions.get(f"solver.{solver}", "")
        solver_text = f"{solver} {solver_version}".strip() or NA
        qp = versions.get("qpsolvers")
        if qp:
            solver_text += f" (qpsolvers {qp})"
        source = info.source
        if folder and source.startswith(folder):
            source = source[len(folder) :]
        digest = meta.scenario_hash or ""
        hashes.append(digest)
        short = digest[:HASH_DIGITS] + ("…" if len(digest) > HASH_DIGITS else "")
        rows.append(
            [
                str(info.index),
                source,
                meta.scenario_name,
                short or NA,
                meta.robot_name,
                versions.get("dynarm", NA),
                versions.get("pinocchio", NA),
                versions.get("dartpy", NA),
                solver_text,
            ]
        )
    return Provenance(
        date=date, dynarm_version=__version__, rows=rows, folder=folder, hashes=tuple(hashes)
    )
