"""The ``flight_metrics`` section of a run summary: the worst base and end-effector errors of a
``base: floating`` run (docs/flight.md, docs/summary.md).

``dynarm plan`` / ``dynarm simulate`` of a floating base write these numbers to ``flight.json``
and, as :class:`FlightMetrics`, to ``summary.json``'s ``flight_metrics`` section, so a sweep's
table and gates (``expect:``, ``--baseline``) can use them:
``flight_metrics.max_base_position_error``, ….
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from dynarm_cli.metrics.result import JsonResult, num
from dynarm_cli.quaternion import quat_multiply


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
        max_thrust_ratio: simulation: largest commanded λ / λ_max over the rotors.
        max_torque_ratio: simulation: largest |τ| / τ_peak over the skeleton joints.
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


def final_errors(
    base_pose: np.ndarray,
    base_pose_target: np.ndarray,
    ee_pos: np.ndarray,
    ee_pos_target: np.ndarray,
) -> dict[str, float]:
    """The ``final_*`` errors of one step: base position [m], the angle of the rotation from the
    target attitude to the base's [rad] (poses [p (3); quat x, y, z, w (4)]), ee position [m]."""
    pose, target = np.asarray(base_pose, float), np.asarray(base_pose_target, float)
    conj = target[3:7] * np.array([-1.0, -1.0, -1.0, 1.0])
    rel = quat_multiply(conj, pose[3:7])
    return {
        "final_base_position_error": float(np.linalg.norm(pose[:3] - target[:3])),
        "final_base_attitude_error": float(
            2.0 * np.arctan2(np.linalg.norm(rel[:3]), abs(float(rel[3])))
        ),
        "final_ee_error": float(np.linalg.norm(np.asarray(ee_pos) - np.asarray(ee_pos_target))),
    }


def flight_metrics(numbers: Mapping[str, Any]) -> FlightMetrics:
    """The :class:`FlightMetrics` of a flight run's ``flight.json`` numbers (a plan's or a
    simulation's outcome; the keys it does not have are ``None``)."""
    return FlightMetrics(**{f.name: num(numbers.get(f.name)) for f in fields(FlightMetrics)})
