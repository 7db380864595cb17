"""Closed-loop tracking errors of a simulation: end effector and joints.

Two views of one run, side by side:

* :func:`tracking` — the **true** errors: the simulator's true joint state (``q_true``,
  ``qd_true``) and its end effector (``ee_pos``/``ee_vel``, the forward kinematics of the true
  state) against the targets. A log without a true state (written before dynarm recorded it, or a
  robot log) falls back to the measured joint state and says so in :attr:`Tracking.state`.
* :func:`measured_tracking` — the errors the robot itself would see: the measured joint state
  (``q_meas``/``qd_meas``, sensor noise included) and its end effector (``ee_pos_meas``).

Without sensor noise the two are equal. Joint errors are split into skeleton and
thrust-vectoring joints. Units: m, m/s, rad, rad/s, N·m, N, s.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from dynarm_cli.log.records import LogData
from dynarm_cli.metrics.result import JsonResult, num, peak_abs


@dataclass(frozen=True)
class Tracking(JsonResult):
    """Tracking errors of a simulation.

    Attributes:
        ee_pos_error_max, ee_pos_error_rms: max and RMS of ``‖ee_pos − ee_pos_target‖`` [m].
        ee_pos_error_max_xyz: max ``|ee_pos − ee_pos_target|`` per world axis [m].
        ee_vel_error_max, ee_vel_error_rms: of ``‖ee_vel − ee_vel_target‖`` [m/s].
        t_ee_pos_error_max: time of the largest position error [s].
        skeleton_q_error_max, skeleton_qd_error_max: max joint angle [rad] / speed [rad/s] error
            of the skeleton joints.
        vectoring_q_error_max, vectoring_qd_error_max: the same for the vectoring joints.
        peak_abs_tau_applied_skeleton: peak applied skeleton ``|τ|`` [N·m].
        max_thrust_applied: largest applied thrust [N].
        state: the joint state the errors are of: ``true`` (the simulator's) or ``measured``
            (sensor noise included; for :func:`tracking`, a log without the true state).
    """

    ee_pos_error_max: float | None
    ee_pos_error_rms: float | None
    ee_pos_error_max_xyz: tuple[float | None, float | None, float | None]
    ee_vel_error_max: float | None
    ee_vel_error_rms: float | None
    t_ee_pos_error_max: float | None
    skeleton_q_error_max: float | None
    skeleton_qd_error_max: float | None
    vectoring_q_error_max: float | None
    vectoring_qd_error_max: float | None
    peak_abs_tau_applied_skeleton: float | None = None
    max_thrust_applied: float | None = None
    state: Literal["true", "measured"] = "true"


def tracking(log: LogData) -> Tracking | None:
    """The true tracking errors of a simulation log (see the module docstring).

    ``None`` without a simulator joint state. A log without ``q_true``/``qd_true`` gives the
    errors of ``q_meas``/``qd_meas`` and ``ee_pos``/``ee_vel`` with ``state = "measured"``.
    """
    if log.n_steps == 0:
        return None
    if log.q_true is not None and log.qd_true is not None:
        return _tracking(log, log.q_true, log.qd_true, log.ee_pos, log.ee_vel, "true")
    if log.q_meas is None or log.qd_meas is None:
        return None
    return _tracking(log, log.q_meas, log.qd_meas, log.ee_pos, log.ee_vel, "measured")


def measured_tracking(log: LogData) -> Tracking | None:
    """The tracking errors of the measured state (``None``: the log has no measured state)."""
    if log.n_steps == 0 or log.q_meas is None or log.qd_meas is None:
        return None
    if log.ee_pos_meas is None or log.ee_vel_meas is None:
        return None
    return _tracking(log, log.q_meas, log.qd_meas, log.ee_pos_meas, log.ee_vel_meas, "measured")


def _tracking(
    log: LogData,
    q: np.ndarray,
    qd: np.ndarray,
    ee_pos: np.ndarray,
    ee_vel: np.ndarray,
    state: Literal["true", "measured"],
) -> Tracking:
    """Errors of the joint state ``q``, ``qd`` and end effector ``ee_pos``, ``ee_vel``."""
    meta = log.meta
    pos_err = np.linalg.norm(ee_pos - log.ee_pos_target, axis=1)
    vel_err = np.linalg.norm(ee_vel - log.ee_vel_target, axis=1)
    index = {n: i for i, n in enumerate(meta.joint_names)}
    sk = [index[n] for n in meta.skeleton_joints]
    vi = [index[n] for n in meta.vectoring_joints]
    q_err = np.abs(q - log.q_des)
    qd_err = np.abs(qd - log.qd_des)
    x, y, z = (num(v) for v in np.max(np.abs(ee_pos - log.ee_pos_target), axis=0))
    return Tracking(
        ee_pos_error_max=num(np.max(pos_err)),
        ee_pos_error_rms=num(np.sqrt(np.mean(pos_err**2))),
        ee_pos_error_max_xyz=(x, y, z),
        ee_vel_error_max=num(np.max(vel_err)),
        ee_vel_error_rms=num(np.sqrt(np.mean(vel_err**2))),
        t_ee_pos_error_max=num(log.t[int(np.argmax(pos_err))]),
        skeleton_q_error_max=peak_abs(q_err[:, sk]) if sk else None,
        skeleton_qd_error_max=peak_abs(qd_err[:, sk]) if sk else None,
        vectoring_q_error_max=peak_abs(q_err[:, vi]) if vi else None,
        vectoring_qd_error_max=peak_abs(qd_err[:, vi]) if vi else None,
        peak_abs_tau_applied_skeleton=peak_abs(log.tau_applied[:, sk])
        if log.tau_applied is not None and sk
        else None,
        max_thrust_applied=num(np.max(log.thrust_applied))
        if log.thrust_applied is not None
        else None,
        state=state,
    )
