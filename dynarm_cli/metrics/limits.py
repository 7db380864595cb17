"""Joint and rotor peaks against their limits, and saturation counts.

One definition of "at a limit": a value ``x`` is at its upper limit when ``x >= upper - tol`` and
at its lower limit when ``x <= lower + tol``, with the absolute tolerance :data:`LIMIT_TOL` (values
beyond a limit count as at it). Units: torque [N·m], joint speed [rad/s], thrust [N], time [s].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynarm_cli.log.records import LogData
from dynarm_cli.metrics.result import JsonResult, num, peak_abs, ratio

#: Absolute tolerance of every "at the limit" count [N·m], [N], [rad/s].
LIMIT_TOL = 1e-6


def steps_at_limit(
    values: np.ndarray,
    lower: np.ndarray | float,
    upper: np.ndarray | float,
    tol: float = LIMIT_TOL,
) -> int:
    """Rows of ``values`` ``(N, k)`` with any element at or beyond ``lower`` or ``upper`` ``(k,)``."""
    x = np.asarray(values, dtype=np.float64)
    if x.size == 0:
        return 0
    at = (x >= np.asarray(upper) - tol) | (x <= np.asarray(lower) + tol)
    return int(np.count_nonzero(np.any(at.reshape(x.shape[0], -1), axis=1)))


@dataclass(frozen=True)
class JointLimitSet:
    """The limits a joint is checked against.

    Attributes:
        tau_min, tau_max: torque bounds the ID used [N·m].
        tau_rated, tau_peak: rated and peak torque magnitude [N·m].
        velocity_max: speed limit magnitude [rad/s].
    """

    tau_min: float | None
    tau_max: float | None
    tau_rated: float | None
    tau_peak: float | None
    velocity_max: float | None


@dataclass(frozen=True)
class JointUsage(JsonResult):
    """One joint's peaks and limit checks over a run.

    Attributes:
        group: ``skeleton``, ``vectoring`` or ``other``.
        peak_abs_tau: peak ``|τ|`` of the ID torque [N·m].
        peak_abs_tau_by_thrust: peak ``|Bλ|`` [N·m].
        peak_abs_rnea: peak ``|M q̈ + h|`` [N·m].
        peak_abs_qd: peak ``|q̇|`` [rad/s].
        t_peak_abs_tau: time of the peak ``|τ|`` [s].
        limit: the limits.
        ratio_to_rated, ratio_to_peak: peak ``|τ|`` / rated, / peak.
        steps_at_limit, steps_at_max, steps_at_min: steps with τ at a bound of the ID.
        steps_over_rated, steps_over_peak: steps with ``|τ|`` beyond rated / peak (+ tol).
        steps_over_velocity_max: steps with ``|q̇|`` beyond the speed limit.
        peak_abs_tau_applied: peak applied ``|τ|`` [N·m] (simulations).
        max_abs_q_error, max_abs_qd_error: max ``|q − q_des|`` [rad], ``|q̇ − q̇_des|`` [rad/s]
            of the true state ``q_true`` (simulations; a log without it: of ``q_meas``, as
            :func:`~dynarm_cli.metrics.tracking.tracking`).
        steps_saturated: steps with the joint command at its actuator limit (simulations).
    """

    group: str
    peak_abs_tau: float | None
    peak_abs_tau_by_thrust: float | None
    peak_abs_rnea: float | None
    peak_abs_qd: float | None
    t_peak_abs_tau: float | None
    limit: JointLimitSet
    ratio_to_rated: float | None
    ratio_to_peak: float | None
    steps_at_limit: int
    steps_at_max: int
    steps_at_min: int
    steps_over_rated: int
    steps_over_peak: int
    steps_over_velocity_max: int
    peak_abs_tau_applied: float | None = None
    max_abs_q_error: float | None = None
    max_abs_qd_error: float | None = None
    steps_saturated: int | None = None


@dataclass(frozen=True)
class RotorLimitSet:
    """Thrust bounds of a rotor [N] (``None``: unbounded)."""

    thrust_min: float | None
    thrust_max: float | None


@dataclass(frozen=True)
class RotorUsage(JsonResult):
    """One rotor's thrust range over a run.

    Attributes:
        max_thrust, min_thrust: range of the ID thrust λ [N].
        t_max_thrust: time of the max [s].
        limit: the bounds.
        steps_at_max, steps_at_min: steps with λ at a bound.
        max_thrust_applied: max applied thrust [N] (simulations).
    """

    max_thrust: float | None
    min_thrust: float | None
    t_max_thrust: float | None
    limit: RotorLimitSet
    steps_at_max: int
    steps_at_min: int
    max_thrust_applied: float | None = None


@dataclass(frozen=True)
class SaturationCount:
    """Steps saturated, for the command and the applied value (``None``: not logged)."""

    command: int | None
    applied: int | None


@dataclass(frozen=True)
class Saturation(JsonResult):
    """Saturated steps of a run (the one definition; see :func:`saturation`).

    Attributes:
        tolerance: the absolute tolerance of "at a limit" [N·m], [N].
        torque: steps with any ``|τ|`` at its limit.
        thrust: steps with any ``λ`` at its ``thrust_max``.
    """

    tolerance: float
    torque: SaturationCount
    thrust: SaturationCount


def _group(name: str, log: LogData) -> str:
    if name in log.meta.skeleton_joints:
        return "skeleton"
    if name in log.meta.vectoring_joints:
        return "vectoring"
    return "other"


def uses_peak(log: LogData) -> bool:
    """Whether the simulator saturated joint commands at the peak (else rated) limits."""
    return log.meta.settings.get("actuator_limits", "peak") != "rated"


def _count(mask: np.ndarray) -> int:
    return int(np.count_nonzero(mask))


def joint_usage(log: LogData) -> dict[str, JointUsage]:
    """Per-joint peaks and limit checks (see :class:`JointUsage`)."""
    meta, tol = log.meta, LIMIT_TOL
    q_sim = log.q_true if log.q_true is not None else log.q_meas
    qd_sim = log.qd_true if log.qd_true is not None else log.qd_meas
    out: dict[str, JointUsage] = {}
    for j, name in enumerate(meta.joint_names):
        tau, qd = log.tau[:, j], log.qd[:, j]
        tau_min, tau_max = float(meta.torque_min[j]), float(meta.torque_max[j])
        rated, peak = float(meta.torque_rated[j]), float(meta.torque_peak[j])
        vmax = float(meta.velocity_max[j])
        peak_tau = peak_abs(tau)
        at_max, at_min = tau >= tau_max - tol, tau <= tau_min + tol
        limit = peak if uses_peak(log) else rated
        out[name] = JointUsage(
            group=_group(name, log),
            peak_abs_tau=peak_tau,
            peak_abs_tau_by_thrust=peak_abs(log.tau_by_thrust[:, j]),
            peak_abs_rnea=peak_abs(log.rnea[:, j]),
            peak_abs_qd=peak_abs(qd),
            t_peak_abs_tau=num(log.t[int(np.argmax(np.abs(tau)))]) if tau.size else None,
            limit=JointLimitSet(num(tau_min), num(tau_max), num(rated), num(peak), num(vmax)),
            ratio_to_rated=ratio(peak_tau, rated),
            ratio_to_peak=ratio(peak_tau, peak),
            steps_at_limit=_count(at_max | at_min),
            steps_at_max=_count(at_max),
            steps_at_min=_count(at_min),
            steps_over_rated=_count(np.abs(tau) > rated + tol),
            steps_over_peak=_count(np.abs(tau) > peak + tol),
            steps_over_velocity_max=_count(np.abs(qd) > vmax + tol),
            peak_abs_tau_applied=peak_abs(log.tau_applied[:, j])
            if log.tau_applied is not None
            else None,
            max_abs_q_error=peak_abs(q_sim[:, j] - log.q_des[:, j]) if q_sim is not None else None,
            max_abs_qd_error=peak_abs(qd_sim[:, j] - log.qd_des[:, j])
            if qd_sim is not None
            else None,
            steps_saturated=steps_at_limit(log.tau_cmd[:, j : j + 1], -limit, limit)
            if log.tau_cmd is not None
            else None,
        )
    return out


def rotor_usage(log: LogData) -> dict[str, RotorUsage]:
    """Per-rotor thrust range and steps at the bounds (see :class:`RotorUsage`)."""
    meta = log.meta
    out: dict[str, RotorUsage] = {}
    for r, name in enumerate(meta.rotor_names):
        lam = log.thrust[:, r]
        lo, hi = float(meta.thrust_min[r]), float(meta.thrust_max[r])
        out[name] = RotorUsage(
            max_thrust=num(np.max(lam)) if lam.size else None,
            min_thrust=num(np.min(lam)) if lam.size else None,
            t_max_thrust=num(log.t[int(np.argmax(lam))]) if lam.size else None,
            limit=RotorLimitSet(num(lo), num(hi)),
            steps_at_max=_count(lam >= hi - LIMIT_TOL),
            steps_at_min=_count(lam <= lo + LIMIT_TOL),
            max_thrust_applied=num(np.max(log.thrust_applied[:, r]))
            if log.thrust_applied is not None and log.n_steps
            else None,
        )
    return out


def saturation(log: LogData) -> Saturation:
    """Saturated steps, command and applied separately.

    Torque: ``|τ|`` at its limit — for a plan the ID torque against the ID's limits
    (``torque_min``/``torque_max``), for a simulation the joint command before saturation
    (``tau_cmd``) and the applied torque against the actuator limit (peak or rated). Thrust: ``λ``
    at ``thrust_max`` — the ID thrust (plan), the command ``thrust_cmd`` and the applied thrust
    (sim); a rotor at ``thrust_min`` idles and is not saturated.
    """
    meta = log.meta
    floor = np.full(meta.nr, -np.inf)
    sim = meta.kind == "sim"

    def count(values: np.ndarray | None, lo: np.ndarray, hi: np.ndarray) -> int | None:
        return None if values is None else steps_at_limit(values, lo, hi)

    if sim and log.tau_cmd is not None:
        limit = meta.torque_peak if uses_peak(log) else meta.torque_rated
        torque = SaturationCount(
            count(log.tau_cmd, -limit, limit), count(log.tau_applied, -limit, limit)
        )
    else:
        torque = SaturationCount(count(log.tau, meta.torque_min, meta.torque_max), None)
    if sim and log.thrust_cmd is not None:
        thrust = SaturationCount(
            count(log.thrust_cmd, floor, meta.thrust_max),
            count(log.thrust_applied, floor, meta.thrust_max),
        )
    else:
        thrust = SaturationCount(count(log.thrust, floor, meta.thrust_max), None)
    return Saturation(tolerance=LIMIT_TOL, torque=torque, thrust=thrust)
