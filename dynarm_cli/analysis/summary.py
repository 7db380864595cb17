"""Summary of a log: peaks, limit checks and solver statistics as a JSON-ready dict.

Units: torques [N·m], joint speeds [rad/s], thrust [N], time [s], solve times [µs], positions [m],
speeds [m/s]. Values that are undefined or unbounded (a ratio to a zero limit, an infinite limit,
a peak of an empty log) are ``None`` (JSON ``null``), never NaN or infinity.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.log.records import LogData

#: Absolute tolerance of every "at the limit" count [N·m], [N], [rad/s].
LIMIT_TOL = 1e-6


def saturated_steps(
    values: np.ndarray | None, lower: np.ndarray, upper: np.ndarray, tol: float = LIMIT_TOL
) -> int | None:
    """Steps with any element at or beyond a limit: ``x >= upper - tol`` or ``x <= lower + tol``.

    The one definition of saturation (summary, console, report, sweep table). ``None`` when
    ``values`` is ``None`` (the log has no such channel).
    """
    if values is None:
        return None
    x = np.asarray(values, dtype=np.float64)
    at = (x >= np.asarray(upper) - tol) | (x <= np.asarray(lower) + tol)
    return int(np.count_nonzero(np.any(at, axis=1))) if x.size else 0


def _saturation(log: LogData) -> dict[str, Any]:
    """Steps saturated, for the command and the applied value separately (see
    :func:`saturated_steps`).

    Torque: ``|τ|`` at its limit — for a plan the ID torque against the ID's limits
    (``torque_min``/``torque_max``), for a simulation the joint command before saturation
    (``tau_cmd``) and the applied torque against the actuator limit (peak or rated). Thrust: ``λ``
    at ``thrust_max`` — the ID thrust (plan), the command ``thrust_cmd`` and the applied thrust
    (sim); a rotor at ``thrust_min`` idles and is not saturated.
    """
    meta = log.meta
    no_floor = np.full(meta.nr, -np.inf)
    if meta.kind == "sim" and log.tau_cmd is not None:
        limit = meta.torque_peak if _uses_peak(log) else meta.torque_rated
        torque = {
            "command": saturated_steps(log.tau_cmd, -limit, limit),
            "applied": saturated_steps(log.tau_applied, -limit, limit),
        }
    else:
        torque = {
            "command": saturated_steps(log.tau, meta.torque_min, meta.torque_max),
            "applied": None,
        }
    if meta.kind == "sim" and log.thrust_cmd is not None:
        thrust = {
            "command": saturated_steps(log.thrust_cmd, no_floor, meta.thrust_max),
            "applied": saturated_steps(log.thrust_applied, no_floor, meta.thrust_max),
        }
    else:
        thrust = {
            "command": saturated_steps(log.thrust, no_floor, meta.thrust_max),
            "applied": None,
        }
    return {"tolerance": LIMIT_TOL, "torque": torque, "thrust": thrust}


#: Version of the summary layout.
SUMMARY_VERSION = 1


def _num(value: float | np.floating[Any] | None) -> float | None:
    """A finite Python float, or ``None`` for missing / non-finite values."""
    if value is None:
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def _peak_abs(values: np.ndarray) -> float | None:
    """``max |values|`` or ``None`` when empty."""
    return _num(np.max(np.abs(values))) if values.size else None


def _ratio(num: float | None, den: float) -> float | None:
    """``num / den`` or ``None`` when undefined (no value, zero or non-finite limit)."""
    if num is None or not math.isfinite(den) or den == 0.0:
        return None
    return num / den


def _joint_group(name: str, log: LogData) -> str:
    """``"skeleton"``, ``"vectoring"`` or ``"other"``."""
    if name in log.meta.skeleton_joints:
        return "skeleton"
    if name in log.meta.vectoring_joints:
        return "vectoring"
    return "other"


def _joints(log: LogData) -> dict[str, Any]:
    """Per-joint peaks and limit checks."""
    meta = log.meta
    out: dict[str, Any] = {}
    for j, name in enumerate(meta.joint_names):
        tau = log.tau[:, j]
        qd = log.qd[:, j]
        tau_min = float(meta.torque_min[j])
        tau_max = float(meta.torque_max[j])
        rated = float(meta.torque_rated[j])
        peak = float(meta.torque_peak[j])
        vmax = float(meta.velocity_max[j])
        peak_tau = _peak_abs(tau)
        at_max = int(np.count_nonzero(tau >= tau_max - LIMIT_TOL))
        at_min = int(np.count_nonzero(tau <= tau_min + LIMIT_TOL))
        entry: dict[str, Any] = {
            "group": _joint_group(name, log),
            "peak_abs_tau": peak_tau,
            "peak_abs_tau_by_thrust": _peak_abs(log.tau_by_thrust[:, j]),
            "peak_abs_rnea": _peak_abs(log.rnea[:, j]),
            "peak_abs_qd": _peak_abs(qd),
            "t_peak_abs_tau": _num(log.t[int(np.argmax(np.abs(tau)))]) if tau.size else None,
            "limit": {
                "tau_min": _num(tau_min),
                "tau_max": _num(tau_max),
                "tau_rated": _num(rated),
                "tau_peak": _num(peak),
                "velocity_max": _num(vmax),
            },
            "ratio_to_rated": _ratio(peak_tau, rated),
            "ratio_to_peak": _ratio(peak_tau, peak),
            "steps_at_limit": int(
                np.count_nonzero((tau >= tau_max - LIMIT_TOL) | (tau <= tau_min + LIMIT_TOL))
            ),
            "steps_at_max": at_max,
            "steps_at_min": at_min,
            "steps_over_rated": int(np.count_nonzero(np.abs(tau) > rated + LIMIT_TOL)),
            "steps_over_peak": int(np.count_nonzero(np.abs(tau) > peak + LIMIT_TOL)),
            "steps_over_velocity_max": int(np.count_nonzero(np.abs(qd) > vmax + LIMIT_TOL)),
        }
        if log.tau_applied is not None:
            entry["peak_abs_tau_applied"] = _peak_abs(log.tau_applied[:, j])
        if log.q_meas is not None:
            entry["max_abs_q_error"] = _peak_abs(log.q_meas[:, j] - log.q_des[:, j])
        if log.qd_meas is not None:
            entry["max_abs_qd_error"] = _peak_abs(log.qd_meas[:, j] - log.qd_des[:, j])
        if log.tau_cmd is not None:
            limit = peak if _uses_peak(log) else rated
            entry["steps_saturated"] = saturated_steps(
                log.tau_cmd[:, j : j + 1], np.array([-limit]), np.array([limit])
            )
        out[name] = entry
    return out


def _uses_peak(log: LogData) -> bool:
    """Whether the simulator saturated joint commands at the peak (else rated) limits."""
    return log.meta.settings.get("actuator_limits", "peak") != "rated"


def _tracking(log: LogData) -> dict[str, Any]:
    """Closed-loop tracking errors and saturation counts (sim logs).

    End-effector errors compare the simulated ``ee_pos``/``ee_vel`` with the targets; joint errors
    compare the simulator's joint state with ``q_des``/``q̇_des``, split into skeleton and
    thrust-vectoring joints.
    """
    if log.q_meas is None or log.qd_meas is None or log.n_steps == 0:
        return {}
    meta = log.meta
    pos_err = np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1)
    vel_err = np.linalg.norm(log.ee_vel - log.ee_vel_target, axis=1)
    index = {n: i for i, n in enumerate(meta.joint_names)}
    sk = [index[n] for n in meta.skeleton_joints]
    vi = [index[n] for n in meta.vectoring_joints]
    q_err = np.abs(log.q_meas - log.q_des)
    qd_err = np.abs(log.qd_meas - log.qd_des)
    out: dict[str, Any] = {
        "ee_pos_error_max": _num(np.max(pos_err)),
        "ee_pos_error_rms": _num(np.sqrt(np.mean(pos_err**2))),
        "ee_pos_error_max_xyz": [
            _num(v) for v in np.max(np.abs(log.ee_pos - log.ee_pos_target), axis=0)
        ],
        "ee_vel_error_max": _num(np.max(vel_err)),
        "ee_vel_error_rms": _num(np.sqrt(np.mean(vel_err**2))),
        "t_ee_pos_error_max": _num(log.t[int(np.argmax(pos_err))]),
        "skeleton_q_error_max": _peak_abs(q_err[:, sk]) if sk else None,
        "skeleton_qd_error_max": _peak_abs(qd_err[:, sk]) if sk else None,
        "vectoring_q_error_max": _peak_abs(q_err[:, vi]) if vi else None,
        "vectoring_qd_error_max": _peak_abs(qd_err[:, vi]) if vi else None,
    }
    if log.tau_applied is not None:
        out["peak_abs_tau_applied_skeleton"] = _peak_abs(log.tau_applied[:, sk]) if sk else None
    if log.thrust_applied is not None:
        out["max_thrust_applied"] = _num(np.max(log.thrust_applied))
    return out


def _rotors(log: LogData) -> dict[str, Any]:
    """Per-rotor thrust range and saturation counts."""
    meta = log.meta
    out: dict[str, Any] = {}
    for r, name in enumerate(meta.rotor_names):
        lam = log.thrust[:, r]
        lo = float(meta.thrust_min[r])
        hi = float(meta.thrust_max[r])
        entry: dict[str, Any] = {
            "max_thrust": _num(np.max(lam)) if lam.size else None,
            "min_thrust": _num(np.min(lam)) if lam.size else None,
            "t_max_thrust": _num(log.t[int(np.argmax(lam))]) if lam.size else None,
            "limit": {"thrust_min": _num(lo), "thrust_max": _num(hi)},
            "steps_at_max": int(np.count_nonzero(lam >= hi - LIMIT_TOL)),
            "steps_at_min": int(np.count_nonzero(lam <= lo + LIMIT_TOL)),
        }
        if log.thrust_applied is not None:
            entry["max_thrust_applied"] = _num(np.max(log.thrust_applied[:, r]))
        out[name] = entry
    return out


def _solve_time_us(log: LogData) -> dict[str, float | None]:
    """Median, 95th percentile (linear interpolation) and max of the solve time [µs]."""
    us = np.asarray(log.solve_time, dtype=np.float64) * 1e6
    if us.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {
        "median": _num(np.median(us)),
        "p95": _num(np.percentile(us, 95.0)),
        "max": _num(np.max(us)),
    }


def _totals(log: LogData) -> dict[str, Any]:
    """Run-wide statistics."""
    n = log.n_steps
    flagged = np.flatnonzero(np.asarray(log.flagged, dtype=bool))
    ee_speed = np.linalg.norm(log.ee_vel, axis=1) if n else np.empty(0)
    ee_err = np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1) if n else np.empty(0)
    return {
        "steps": n,
        "duration": _num(log.t[-1] - log.t[0]) if n else 0.0,
        "max_residual": _peak_abs(np.asarray(log.residual)),
        "solve_time_us": _solve_time_us(log),
        "flagged_steps": int(flagged.size),
        "first_flagged_t": _num(log.t[flagged[0]]) if flagged.size else None,
        "status_counts": dict(sorted(Counter(log.status).items())),
        "peak_ee_speed": _num(np.max(ee_speed)) if n else None,
        "max_ee_pos_error": _num(np.max(ee_err)) if n else None,
        "peak_abs_tau": _peak_abs(log.tau),
        "max_thrust": _num(np.max(log.thrust)) if log.thrust.size else None,
    }


def summarize(log: LogData) -> dict[str, Any]:
    """JSON-ready summary of a log.

    Keys: ``summary_version``, run identification (``kind``, ``robot_name``, ``scenario_name``,
    ``scenario_hash``, ``complete``, ``error``, ``settings``), ``joints`` (per joint: peak
    ``|τ|``, ``|Bλ|``, ``|M q̈ + h|`` [N·m], peak ``|q̇|`` [rad/s], the ``limit`` set it is
    checked against — the ID's ``tau_min``/``tau_max`` plus ``tau_rated``/``tau_peak`` —, the
    ratios of peak ``|τ|`` to rated and peak, and step counts at/over each limit with tolerance
    :data:`LIMIT_TOL`), ``rotors`` (per rotor: max/min ``λ`` [N], steps at max/min) and
    ``totals`` (``steps``, ``duration`` [s], ``max_residual`` [N·m], ``solve_time_us``
    median/p95/max [µs], ``flagged_steps``, ``first_flagged_t`` [s], ``status_counts``,
    ``peak_ee_speed`` [m/s], ``max_ee_pos_error`` ``max ‖ee_pos − ee_pos_target‖`` [m]) and
    ``tracking`` (sim logs only, else empty: end-effector position/velocity error max and RMS
    [m], [m/s], skeleton/vectoring joint angle and velocity error max [rad], [rad/s]; see
    :func:`_tracking`) and ``saturation`` (steps at a limit, command and applied; see
    :func:`_saturation`).
    """
    meta = log.meta
    return {
        "summary_version": SUMMARY_VERSION,
        "kind": meta.kind,
        "robot_name": meta.robot_name,
        "scenario_name": meta.scenario_name,
        "scenario_hash": meta.scenario_hash,
        "complete": bool(log.complete),
        "error": log.error,
        "settings": dict(meta.settings),
        "joints": _joints(log),
        "rotors": _rotors(log),
        "totals": _totals(log),
        "tracking": _tracking(log),
        "saturation": _saturation(log),
    }


def json_ready(value: Any) -> Any:
    """Copy of ``value`` with numpy scalars as Python numbers and non-finite floats as None."""
    if isinstance(value, dict):
        return {str(k): json_ready(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_ready(v) for v in value]
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, (int, np.integer)):
        return int(value)
    if isinstance(value, (float, np.floating)):
        return _num(value)
    return value


def write_summary(summary: dict[str, Any], path: Path) -> None:
    """Write ``summary`` as JSON (indent 2, ``null`` for NaN/inf) to ``path`` atomically."""
    text = json.dumps(json_ready(summary), indent=2, allow_nan=False, ensure_ascii=False)
    with atomic_write(Path(path)) as tmp:
        tmp.write_text(text + "\n", encoding="utf-8")
