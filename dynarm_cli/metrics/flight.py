"""The ``flight_metrics`` section of a run summary: the worst base and end-effector errors of a
``base: floating`` run (docs/flight.md, docs/summary.md).

``dynarm plan`` / ``dynarm simulate`` of a floating base write these numbers to ``flight.json``
and, as :class:`FlightMetrics`, to ``summary.json``'s ``flight_metrics`` section, so a sweep's
table and gates (``expect:``, ``--baseline``) can use them:
``flight_metrics.max_base_position_error``, ….

``dynarm analyze`` (and the report's flight table) compute the same numbers from a flight log
after the fact: :func:`log_flight_metrics` over the log's steps and its flight channels
(:func:`flight_series`), with the definitions of the run's own per-cycle maxima
(``pipeline/flight_loop_kernels.cycle_errors``, ``pipeline/flight_plan.py``). The attitude
error of a base quaternion against its target is :func:`attitude_angles` (its rotation vector:
:func:`rotation_vectors`, the report's attitude panel): the one quaternion → attitude
implementation of the metrics and the report.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dynarm_cli.metrics.result import JsonResult, num
from dynarm_cli.quaternion import quat_multiply

if TYPE_CHECKING:
    from dynarm_cli.log.flight_channels import FlightSeries
    from dynarm_cli.log.records import LogData

#: The ``base`` setting of a flight log's metadata (``settings.base``).
FLOATING = "floating"


@dataclass(frozen=True)
class FlightMetrics(JsonResult):
    """Worst errors and limit ratios over a flight run (``None``: not defined for this kind).

    In a simulation the errors are those of the true DART state, the ``*_meas`` twins those of
    the state the controller measured (equal without sensor noise).

    Attributes:
        max_base_position_error: worst ‖p_base − p_target‖ [m].
        max_base_attitude_error: worst ‖log(R_WB)‖ from the held (identity) attitude [rad].
        max_ee_error: worst end-effector position error [m].
        max_residual: plan: worst ‖M q̈ + h − Sᵀτ − B f‖∞ over all rows, base rows included
            [N, N·m]; simulation: ``None``.
        max_thrust_ratio: largest commanded λ / λ_max over the rotors (``dynarm plan``'s
            summary: ``None``; ``dynarm analyze`` of a plan log: of the planned ‖f_i‖).
        max_torque_ratio: largest |τ| / τ_peak over the skeleton joints (the same).
        max_base_position_error_meas, max_base_attitude_error_meas, max_ee_error_meas:
            simulation: the same worst errors of the measured state [m, rad, m].
        final_base_position_error, final_base_attitude_error, final_ee_error: the same errors
            at the last logged step [m, rad, m] (a steady error, e.g. the sag of a heavier
            robot without the base integral, against the worst transient above).
    """

    max_base_position_error: float | None
    max_base_attitude_error: float | None
    max_ee_error: float | None
    max_residual: float | None = None
    max_thrust_ratio: float | None = None
    max_torque_ratio: float | None = None
    max_base_position_error_meas: float | None = None
    max_base_attitude_error_meas: float | None = None
    max_ee_error_meas: float | None = None
    final_base_position_error: float | None = None
    final_base_attitude_error: float | None = None
    final_ee_error: float | None = None


def relative_quaternions(quat: np.ndarray, quat_target: np.ndarray) -> np.ndarray:
    """``q_targetᵀ ⊗ q`` of ``(..., 4)`` quaternions ``[x, y, z, w]``, with ``w ≥ 0`` (the shorter
    way round)."""
    conj = np.asarray(quat_target, dtype=np.float64) * np.array([-1.0, -1.0, -1.0, 1.0])
    rel = quat_multiply(conj, np.asarray(quat, dtype=np.float64))
    return np.asarray(np.where(rel[..., 3:4] < 0.0, -rel, rel), dtype=np.float64)


def attitude_angles(quat: np.ndarray, quat_target: np.ndarray) -> np.ndarray:
    """Angles [rad] in [0, π] of the rotations from the target attitudes to the actual ones:
    ``‖log(R_targetᵀ R)‖ = 2 atan2(‖(x, y, z)‖, |w|)`` of :func:`relative_quaternions`, of
    ``(..., 4)`` quaternions ``[x, y, z, w]`` (shape ``(...)``)."""
    rel = relative_quaternions(quat, quat_target)
    return np.asarray(
        2.0 * np.arctan2(np.linalg.norm(rel[..., :3], axis=-1), rel[..., 3]), dtype=np.float64
    )


def rotation_vectors(quat: np.ndarray, quat_target: np.ndarray) -> np.ndarray:
    """Rotation vectors ``log(R_targetᵀ R)`` (N, 3) [rad] of unit quaternions ``[x, y, z, w]``
    (N, 4) against their targets, in the target frame; their norm is :func:`attitude_angles`."""
    rel = relative_quaternions(quat, quat_target)
    vec = rel[:, :3]
    s = np.linalg.norm(vec, axis=1)
    angle = attitude_angles(quat, quat_target)
    scale = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return np.asarray(vec * scale[:, None], dtype=np.float64)


def final_errors(
    base_pose: np.ndarray,
    base_pose_target: np.ndarray,
    ee_pos: np.ndarray,
    ee_pos_target: np.ndarray,
) -> dict[str, float]:
    """The ``final_*`` errors of one step: base position [m], the angle of the rotation from the
    target attitude to the base's [rad] (:func:`attitude_angles`; poses [p (3); quat x, y, z,
    w (4)]), ee position [m]."""
    pose, target = np.asarray(base_pose, float), np.asarray(base_pose_target, float)
    return {
        "final_base_position_error": float(np.linalg.norm(pose[:3] - target[:3])),
        "final_base_attitude_error": float(attitude_angles(pose[3:7], target[3:7])),
        "final_ee_error": float(np.linalg.norm(np.asarray(ee_pos) - np.asarray(ee_pos_target))),
    }


def flight_metrics(numbers: Mapping[str, Any]) -> FlightMetrics:
    """The :class:`FlightMetrics` of a flight run's ``flight.json`` numbers (a plan's or a
    simulation's outcome; the keys it does not have are ``None``)."""
    return FlightMetrics(**{f.name: num(numbers.get(f.name)) for f in fields(FlightMetrics)})


class FlightChannelsError(Exception):
    """A flight log's flight channels cannot be read (the message is the reason)."""


def is_flight_log(log: LogData) -> bool:
    """True for a log of a ``base: floating`` run (plan or simulation)."""
    return log.meta.settings.get("base") == FLOATING


_SERIES: dict[tuple[str, int, int], FlightSeries] = {}
#: Logs whose flight channels are kept (a report's flight logs; the oldest read is dropped).
_KEEP = 16


def flight_series(log: LogData) -> FlightSeries:
    """The flight channels of the log's file (:func:`~dynarm_cli.log.flight_read.read_flight_arrays`),
    read once per file version.

    Raises:
        FlightChannelsError: the log was not read from a file, the file is gone, or it has no
            base-pose channels.
    """
    from dynarm_cli.log.flight_read import read_flight_arrays

    if log.path is None:
        raise FlightChannelsError(
            "the log was not read from a file, so its flight channels are not known"
        )
    path = Path(log.path)
    try:
        stat = path.stat()
    except OSError as exc:
        raise FlightChannelsError(f"log {path}: {exc.strerror or exc}") from None
    key = (str(path.resolve()), stat.st_mtime_ns, stat.st_size)
    if key not in _SERIES:
        series = read_flight_arrays(path, log.meta.rotor_names)
        if "base_pose" not in series.fields or "base_pose_target" not in series.fields:
            raise FlightChannelsError(f"log {path}: no /dynarm/flight/base_pose channels")
        if len(_SERIES) >= _KEEP:
            del _SERIES[next(iter(_SERIES))]
        _SERIES[key] = series
    return _SERIES[key]


def _worst(values: np.ndarray) -> float:
    """The running maximum of the run's loop: max(0, values), NaN ignored."""
    return float(np.fmax.reduce(np.asarray(values, dtype=np.float64).ravel(), initial=0.0))


def log_flight_metrics(log: LogData, series: FlightSeries | None) -> FlightMetrics:
    """The :class:`FlightMetrics` of a flight log, computed from its steps and flight channels
    with the run's own definitions (module docstring): base errors of ``base_pose`` (plan: the
    planned state; simulation: the true DART state) against ``base_pose_target``, the ``_meas``
    twins of ``base_pose_meas`` / ``ee_pos_meas`` (simulation), the end-effector error of
    ``ee_pos``, the ratios of the commanded thrust ``thrust`` to ``thrust_max`` and of the
    skeleton joints' |τ| to ``torque_peak``, a plan's worst all-row residual, and the last
    step's errors (:func:`final_errors`).

    ``series`` ``None`` (flight channels unreadable): the base errors are ``None``.
    """
    meta, n = log.meta, log.n_steps
    if n == 0:
        return flight_metrics({})
    sk = [meta.joint_names.index(name) for name in meta.skeleton_joints]
    numbers: dict[str, float] = {
        "max_ee_error": _worst(np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1)),
        "max_thrust_ratio": _worst(log.thrust / meta.thrust_max),
        "max_torque_ratio": _worst(np.abs(log.tau[:, sk]) / meta.torque_peak[sk]),
    }
    if meta.kind == "plan":
        numbers["max_residual"] = _worst(log.residual)
    elif log.ee_pos_meas is not None:
        numbers["max_ee_error_meas"] = _worst(
            np.linalg.norm(log.ee_pos_meas - log.ee_pos_target, axis=1)
        )
    pose = series.fields.get("base_pose") if series is not None else None
    target = series.fields.get("base_pose_target") if series is not None else None
    if pose is None or target is None or len(pose) < n or len(target) < n:
        return flight_metrics(numbers)
    pose, target = pose[:n], target[:n]
    numbers["max_base_position_error"] = _worst(np.linalg.norm(pose[:, :3] - target[:, :3], axis=1))
    numbers["max_base_attitude_error"] = _worst(attitude_angles(pose[:, 3:], target[:, 3:]))
    meas = series.fields.get("base_pose_meas") if series is not None else None
    if meta.kind == "sim" and meas is not None and len(meas) >= n:
        meas = meas[:n]
        numbers["max_base_position_error_meas"] = _worst(
            np.linalg.norm(meas[:, :3] - target[:, :3], axis=1)
        )
        numbers["max_base_attitude_error_meas"] = _worst(
            attitude_angles(meas[:, 3:], target[:, 3:])
        )
    numbers.update(final_errors(pose[-1], target[-1], log.ee_pos[-1], log.ee_pos_target[-1]))
    return flight_metrics(numbers)
