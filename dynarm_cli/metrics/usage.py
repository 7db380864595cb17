"""Actuator usage of a recorded run: joint tracking and torques, rotor thrust, ID solve times.

* Joint errors: measured − commanded angle and velocity per joint (``q_des``, else ``q_id``).
* Torque usage per joint, of the ID torque ``tau``, the feed-forward command ``tau_ff`` and the
  measured effort ``tau_meas``: peak ``|τ|``, RMS, ratios of the peak to the rated and peak
  limits, time over rated, time over peak and time saturated (``|τ|`` within
  :data:`SATURATION_REL` of the peak limit).
* Thrust per rotor: range of the command after clamping (``thrust``) and before
  (``thrust_requested``), time at the limits (within :data:`THRUST_TOL`), and clamping computed
  on the raw requested samples (share and time clamped, largest excess over a limit, command vs
  clamped request).
* Solve times from the raw samples (not the resampled grid): count, mean, median, p95, p99, max.

Units: rad, rad/s, N·m, N, s; solve times µs.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli.metrics.analysis_types import (
    JointAnalysis,
    JointTotals,
    RequestedThrust,
    RotorAnalysis,
    RotorTotals,
    SolveTimeStats,
    ThrustLimits,
    ThrustUsage,
    TorqueLimits,
    TorqueTotals,
    TorqueUsage,
)
from dynarm_cli.metrics.result import num, ratio
from dynarm_cli.metrics.stats import series_stats
from dynarm_cli.runs.dataset import Dataset, Skipped

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel

#: A torque counts as saturated within this fraction of the peak limit.
SATURATION_REL = 1e-3
#: Absolute tolerance of the thrust limit checks [N].
THRUST_TOL = 1e-3
#: The torque series whose usage is reported, when logged.
TORQUE_SERIES: tuple[str, ...] = ("tau", "tau_ff", "tau_meas")


def torque_usage(
    tau: np.ndarray, rated: float, peak: float, dt: np.ndarray, t: np.ndarray
) -> TorqueUsage:
    """Peak / RMS / ratios / times over the limits of one joint's torque series."""
    ok = np.isfinite(tau)
    if not np.any(ok):
        return TorqueUsage(peak_abs=None)
    a = np.abs(np.where(ok, tau, 0.0))
    peak_abs = num(np.max(a))
    sat = np.isfinite(peak) and peak > 0
    return TorqueUsage(
        peak_abs=peak_abs,
        rms=num(np.sqrt(np.mean(tau[ok] ** 2))),
        t_peak=num(t[int(np.argmax(a))]),
        ratio_to_rated=ratio(peak_abs, rated),
        ratio_to_peak=ratio(peak_abs, peak),
        time_over_rated=float(np.sum(dt[ok & (a > rated)])) if math.isfinite(rated) else None,
        time_over_peak=float(np.sum(dt[ok & (a > peak)])) if math.isfinite(peak) else None,
        time_saturated=float(np.sum(dt[ok & (a >= peak * (1.0 - SATURATION_REL))]))
        if sat
        else None,
    )


def joint_analysis(
    dataset: Dataset, robot: RobotModel | None, skipped: list[Skipped]
) -> tuple[dict[str, JointAnalysis], JointTotals]:
    """Per-joint errors and torque usage, and their totals over the joint groups."""
    names = list(robot.joint_names) if robot is not None else list(dataset.joint_names)
    t, dt = dataset.t, dataset.dt()
    target_name = "q_des" if dataset.has("q_des") else "q_id" if dataset.has("q_id") else ""
    vel_target = "qd_des" if dataset.has("qd_des") else "qd_id" if dataset.has("qd_id") else ""
    q_err = qd_err = None
    if dataset.has("q_meas") and target_name:
        q_err = dataset.get("q_meas", names) - dataset.get(target_name, names)
    else:
        skipped.append(Skipped("joint angle errors", "needs q_meas and q_des (or q_id)"))
    if dataset.has("qd_meas") and vel_target:
        qd_err = dataset.get("qd_meas", names) - dataset.get(vel_target, names)
    else:
        skipped.append(Skipped("joint velocity errors", "needs qd_meas and qd_des (or qd_id)"))
    if robot is None:
        skipped.append(
            Skipped("torque limits", "no robot model given: ratios and times over limits are null")
        )
    torques = [q for q in TORQUE_SERIES if dataset.has(q)]
    out: dict[str, JointAnalysis] = {}
    for j, name in enumerate(names):
        rated = float(robot.torque_rated[j]) if robot is not None else math.inf
        peak = float(robot.torque_peak[j]) if robot is not None else math.inf
        group = "other"
        if robot is not None:
            group = "skeleton" if name in robot.skeleton_joints else "vectoring"
        out[name] = JointAnalysis(
            group=group,
            limit=TorqueLimits(tau_rated=num(rated), tau_peak=num(peak)),
            q_error=series_stats(q_err[:, j], t) if q_err is not None else None,
            qd_error=series_stats(qd_err[:, j], t) if qd_err is not None else None,
            torques={
                q: torque_usage(dataset.get(q, [name])[:, 0], rated, peak, dt, t) for q in torques
            },
        )
    group_max: dict[str, float | None] = {}
    if robot is not None:
        for group, idx in (("skeleton", robot.skeleton_idx), ("vectoring", robot.vectoring_idx)):
            if q_err is not None and idx.size:
                group_max[f"{group}_q_error_max"] = series_stats(q_err[:, idx]).max
            if qd_err is not None and idx.size:
                group_max[f"{group}_qd_error_max"] = series_stats(qd_err[:, idx]).max
    series: dict[str, TorqueTotals] = {}
    for qname in torques:
        finite = [r for n in names if (r := out[n].torques[qname].ratio_to_rated) is not None]
        time_saturated = time_over_rated = None
        if robot is not None:
            sat = np.abs(dataset.get(qname, names))
            over = sat >= robot.torque_peak * (1.0 - SATURATION_REL)
            time_saturated = float(np.sum(dt[np.any(over, axis=1)]))
            time_over_rated = float(np.sum(dt[np.any(sat > robot.torque_rated, axis=1)]))
        series[qname] = TorqueTotals(
            max_ratio_to_rated=max(finite) if finite else None,
            time_saturated=time_saturated,
            time_over_rated=time_over_rated,
        )
    totals = JointTotals(
        q_error_target=target_name or None,
        qd_error_target=vel_target or None,
        skeleton_q_error_max=group_max.get("skeleton_q_error_max"),
        skeleton_qd_error_max=group_max.get("skeleton_qd_error_max"),
        vectoring_q_error_max=group_max.get("vectoring_q_error_max"),
        vectoring_qd_error_max=group_max.get("vectoring_qd_error_max"),
        torques=series,
    )
    return out, totals


def rotor_analysis(
    dataset: Dataset, robot: RobotModel | None, skipped: list[Skipped]
) -> tuple[dict[str, RotorAnalysis], RotorTotals]:
    """Per-rotor thrust command, request and clamping, and their totals."""
    names = list(robot.rotor_names) if robot is not None else list(dataset.rotor_names)
    dt, t = dataset.dt(), dataset.t
    has_cmd, has_req = dataset.has("thrust"), dataset.has("thrust_requested")
    if not has_cmd:
        skipped.append(Skipped("thrust command", "no thrust (after clamping) in the log"))
    if not has_req:
        skipped.append(
            Skipped("requested thrust", "no thrust_requested (before clamping) in the log")
        )
    if robot is None:
        skipped.append(
            Skipped("thrust limits", "no robot model given: saturation and clamping not checked")
        )
    out: dict[str, RotorAnalysis] = {}
    clamped_time = 0.0
    saturated_any = np.zeros(dataset.n_steps, dtype=bool)
    for r, name in enumerate(names):
        lo = float(robot.thrust_min[r]) if robot is not None else -math.inf
        hi = float(robot.thrust_max[r]) if robot is not None else math.inf
        usage = requested = versus = None
        if has_cmd:
            lam = dataset.get("thrust", [name])[:, 0]
            ok = np.isfinite(lam)
            if np.any(ok):
                at_max = ok & (lam >= hi - THRUST_TOL)
                at_min = ok & (lam <= lo + THRUST_TOL)
                saturated_any |= at_max | at_min
                usage = ThrustUsage(
                    max=num(np.max(lam[ok])),
                    min=num(np.min(lam[ok])),
                    mean=num(np.mean(lam[ok])),
                    t_max=num(t[int(np.argmax(np.where(ok, lam, -np.inf)))]),
                    ratio_to_max=ratio(num(np.max(lam[ok])), hi),
                    time_at_max=float(np.sum(dt[at_max])) if robot is not None else None,
                    time_at_min=float(np.sum(dt[at_min])) if robot is not None else None,
                )
        req = dataset.raw.get(f"thrust_requested.{name}")
        if has_req and req is not None and req.size:
            v = req.values
            clip = np.clip(v, lo, hi)
            excess = np.abs(v - clip)
            clamped = excess > THRUST_TOL
            share = float(np.mean(clamped))
            requested = RequestedThrust(
                max=num(np.max(v)),
                min=num(np.min(v)),
                samples=int(v.size),
                samples_clamped=int(np.count_nonzero(clamped)),
                share_clamped=share,
                time_clamped=share * dataset.duration,
                max_excess=num(np.max(excess)),
            )
            clamped_time = max(clamped_time, share * dataset.duration)
            cmd = dataset.raw.get(f"thrust.{name}")
            if cmd is not None and cmd.size:
                # Pair each request with the command of its own cycle (nearest in time).
                after = np.clip(np.searchsorted(cmd.t_ns, req.t_ns), 0, cmd.size - 1)
                before = np.clip(after - 1, 0, cmd.size - 1)
                closer = np.abs(cmd.t_ns[before] - req.t_ns) <= np.abs(cmd.t_ns[after] - req.t_ns)
                near = np.where(closer, before, after)
                versus = series_stats(cmd.values[near] - clip)
        out[name] = RotorAnalysis(
            limit=ThrustLimits(thrust_min=num(lo), thrust_max=num(hi)),
            thrust=usage,
            requested=requested,
            command_vs_clamped_request=versus,
        )
    max_thrust = time_saturated = None
    if has_cmd:
        lam = dataset.get("thrust", names)
        max_thrust = num(np.nanmax(lam)) if np.any(np.isfinite(lam)) else None
        if robot is not None:
            time_saturated = float(np.sum(dt[saturated_any]))
    totals = RotorTotals(
        max_thrust=max_thrust,
        time_saturated=time_saturated,
        time_clamped_max_rotor=clamped_time if has_req else None,
    )
    return out, totals


def solve_time_stats(dataset: Dataset, skipped: list[Skipped]) -> SolveTimeStats | None:
    """ID solve times of the raw samples [µs] (``None``: none logged)."""
    raw = dataset.raw.get("solve_time")
    if raw is None or raw.size == 0:
        skipped.append(Skipped("solve_time_us", "no ID solve time in the log"))
        return None
    us = raw.values[np.isfinite(raw.values)] * 1e6
    if us.size == 0:
        return SolveTimeStats(count=0)
    span = (raw.t_ns[-1] - raw.t_ns[0]) / 1e9 if raw.size > 1 else 0.0
    return SolveTimeStats(
        count=int(us.size),
        mean=num(np.mean(us)),
        median=num(np.median(us)),
        p95=num(np.percentile(us, 95.0)),
        p99=num(np.percentile(us, 99.0)),
        max=num(np.max(us)),
        min=num(np.min(us)),
        rate_hz=num((raw.size - 1) / span) if span > 0 else None,
    )
