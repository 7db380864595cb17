"""What the flight figures and the flight table read from a ``base: floating`` log (no plotting).

A flight log (metadata ``settings.base = floating``; docs/flight.md) carries, next to the joint
channels every log has, the base pose and twist (planned or true, target and, in a simulation,
measured) and each rotor's thrust vector (:mod:`dynarm_cli.log.flight_channels`). The gimbal
commands are the gimbal joints' ``q_des`` (``/dynarm/joints_target``), their angles ``q_true``
(simulation) or ``q`` (plan). :func:`flight_view` turns these into the errors the figures draw;
:func:`flight_numbers` gives the must-show numbers of a run: those of its ``flight.json``
(next to the log, written by the run) when it describes this log, else the same numbers
computed from the log.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from dynarm_cli.log.flight_channels import FlightSeries
from dynarm_cli.log.records import LogData
from dynarm_cli.metrics.flight import (
    FlightChannelsError,
    flight_series,
    is_flight_log,
    log_flight_metrics,
    rotation_vectors,
)

__all__ = [
    "FLIGHT_JSON",
    "FlightDataError",
    "FlightNumbers",
    "FlightView",
    "flight_numbers",
    "flight_view",
    "gimbal_columns",
    "is_flight_log",
    "rotation_vectors",
]

#: The run's own numbers, next to its log (pipeline/flight_runs.py).
FLIGHT_JSON = "flight.json"


class FlightDataError(Exception):
    """A log lacks the flight channels a flight figure needs (the message is the reason)."""


@dataclass(frozen=True)
class FlightView:
    """The flight arrays of a log, on its steps (N).

    Attributes:
        base_pos_error: base position − target, world frame (N, 3) [m] (plan: planned; sim: true).
        base_rot_error: rotation vector of R_targetᵀ R_base (N, 3) [rad], target frame.
        base_pos_error_meas, base_rot_error_meas: the same of the measured state (simulation),
            else ``None``.
        thrust_vec: thrust vector of each rotor, world frame (N, Nr, 3) [N] (plan: the ID's f_i;
            sim: the applied λ_i along the rotor's actual axis).
        gimbals: the gimbal joint columns of each rotor (robot order; empty for a fixed rotor).
    """

    base_pos_error: np.ndarray
    base_rot_error: np.ndarray
    base_pos_error_meas: np.ndarray | None
    base_rot_error_meas: np.ndarray | None
    thrust_vec: np.ndarray
    gimbals: tuple[tuple[int, ...], ...]


def _series(log: LogData) -> FlightSeries:
    """The flight channels of the log's file, read once per file version
    (:func:`~dynarm_cli.metrics.flight.flight_series`)."""
    try:
        return flight_series(log)
    except FlightChannelsError as exc:
        raise FlightDataError(str(exc)) from None


def gimbal_columns(log: LogData) -> tuple[tuple[int, ...], ...]:
    """The gimbal joint columns of each rotor: from the log's robot model when it loads and
    matches the log, else the vectoring joints shared out evenly over the rotors in order."""
    from dynarm_cli.report.kinematics import SnapshotUnavailableError, load_log_robot

    meta = log.meta
    names = meta.joint_names
    try:
        robot = load_log_robot(log)
        if tuple(robot.joint_names) == names and tuple(robot.rotor_names) == meta.rotor_names:
            return tuple(tuple(r.vectoring_idx) for r in robot.rotors)
    except SnapshotUnavailableError:
        pass
    cols = [names.index(n) for n in meta.vectoring_joints]
    nr = max(1, meta.nr)
    per = len(cols) // nr if len(cols) % nr == 0 else 0
    if per == 0:
        return tuple(() for _ in range(meta.nr))
    return tuple(tuple(cols[i * per : (i + 1) * per]) for i in range(nr))


def flight_view(log: LogData) -> FlightView:
    """The flight arrays of ``log`` (see :class:`FlightView`).

    Raises:
        FlightDataError: the log has no flight channels (not read from a file, or not a flight
            log), or they hold fewer steps than the log.
    """
    series = _series(log)
    n = log.n_steps
    pose, target = series["base_pose"], series["base_pose_target"]
    if len(pose) < n or len(target) < n or len(series["thrust_vec"]) < n:
        raise FlightDataError(
            f"log {log.path}: its flight channels hold {len(pose)} steps, the log {n}"
        )
    pose, target = pose[:n], target[:n]
    meas = series.fields.get("base_pose_meas")
    meas = meas[:n] if meas is not None and len(meas) >= n else None
    return FlightView(
        base_pos_error=pose[:, :3] - target[:, :3],
        base_rot_error=rotation_vectors(pose[:, 3:], target[:, 3:]),
        base_pos_error_meas=None if meas is None else meas[:, :3] - target[:, :3],
        base_rot_error_meas=None if meas is None else rotation_vectors(meas[:, 3:], target[:, 3:]),
        thrust_vec=series["thrust_vec"][:n],
        gimbals=gimbal_columns(log),
    )


@dataclass(frozen=True)
class FlightNumbers:
    """The must-show numbers of a flight run (worst over the run; sim: of the true state).

    Attributes:
        duration: simulated or planned time [s].
        base_position_error: max ‖p_base − p_target‖ [m].
        base_attitude_error: max angle of R_targetᵀ R_base [rad].
        ee_error: max ‖p_ee − p_target‖ [m].
        thrust_ratio: max λ / λ_max over rotors and steps (sim: the command).
        torque_ratio: max |τ| / τ_peak over the skeleton joints.
        residual: max dynamics residual on all rows [N, N·m] (plan), else ``None``.
        source: ``"flight.json"`` or ``"log"`` (computed from the log's channels).
    """

    duration: float
    base_position_error: float
    base_attitude_error: float
    ee_error: float
    thrust_ratio: float
    torque_ratio: float
    residual: float | None
    source: str


def _from_log(log: LogData) -> dict[str, float]:
    """The numbers of ``log`` computed from its channels, as the run computes them
    (:func:`~dynarm_cli.metrics.flight.log_flight_metrics`; no base errors when the flight
    channels cannot be read)."""
    try:
        series: FlightSeries | None = _series(log)
    except FlightDataError:
        series = None
    metrics = log_flight_metrics(log, series).to_json()
    return {k: float(v) for k, v in metrics.items() if isinstance(v, (int, float))}


def _run_json(log: LogData) -> dict[str, float] | None:
    """The run's ``flight.json`` next to its log, when it is one of this log's steps."""
    if log.path is None or not log.complete:
        return None
    path = Path(log.path).with_name(FLIGHT_JSON)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(doc, dict) or doc.get("steps") != log.n_steps:
        return None
    return {k: float(v) for k, v in doc.items() if isinstance(v, (int, float))}


def flight_numbers(log: LogData) -> FlightNumbers:
    """The must-show numbers of a flight log: its run's ``flight.json`` where it has them,
    the rest (a plan's peak ratios; everything for a log without its ``flight.json``)
    computed from the log (see :class:`FlightNumbers`)."""
    given = _run_json(log) or {}
    computed = _from_log(log)
    merged = {**computed, **given}

    def pick(key: str) -> float:
        return merged.get(key, math.nan)

    return FlightNumbers(
        duration=float(log.t[-1] - log.t[0]) if log.n_steps else 0.0,
        base_position_error=pick("max_base_position_error"),
        base_attitude_error=pick("max_base_attitude_error"),
        ee_error=pick("max_ee_error"),
        thrust_ratio=pick("max_thrust_ratio"),
        torque_ratio=pick("max_torque_ratio"),
        residual=merged.get("max_residual") if log.meta.kind == "plan" else None,
        source=FLIGHT_JSON if given else "log",
    )
