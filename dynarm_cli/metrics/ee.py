"""End effector of a recorded run: actual position and velocity, and the tracking errors.

Actual position: the ground-truth quantity when present (``ee_pos_gt``), else forward kinematics
of the measured joints (``q_meas``) on the robot model; the velocity likewise (``ee_vel_gt`` or
``J(q) q̇_meas``). With both, ``fk_vs_ground_truth`` compares them. Errors are actual − target
per axis and as a norm. Units: m, m/s, s.

A flight run (``base: floating``) places the robot's root at the measured base pose
(:class:`BasePose`, from the log's flight channels): the world-frame end effector is
``p_B + R_WB p_ee^B`` and its velocity ``R_WB (v_B + ω_B × p_ee^B + ṗ_ee^B)`` (Pinocchio's
free-flyer twist ``[v_B; ω_B]`` in the base frame; ``p_ee^B``, ``ṗ_ee^B`` the fixed-base forward
kinematics of the joints).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli.metrics.analysis_types import AxisErrors, EndEffector
from dynarm_cli.metrics.stats import Stats, series_stats
from dynarm_cli.quaternion import quat_rotate
from dynarm_cli.runs.dataset import Dataset, Skipped
from dynarm_cli.runs.quantities import XYZ

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel


@dataclass(frozen=True)
class BasePose:
    """The measured pose and twist of a floating base on the dataset's grid.

    Attributes:
        pose: ``(N, 7)`` [p_WB (m); quaternion x, y, z, w] in the world frame.
        twist: ``(N, 6)`` [v_B (m/s); ω_B (rad/s)] in the base frame.
    """

    pose: np.ndarray
    twist: np.ndarray


def forward_kinematics(
    robot: RobotModel, dataset: Dataset, base: BasePose | None = None
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """End-effector position [m] and linear velocity [m/s] from the measured joints.

    Joints missing from ``q_meas`` take the commanded (``q_des``), then the ID's (``q_id``)
    value, then 0; missing velocities are 0. ``base``: the root's measured pose and twist of a
    flight run (module docstring); ``None``: the root fixed at the world origin.

    Returns:
        ``(N, 3)`` positions, ``(N, 3)`` velocities (NaN rows where a measured joint is NaN)
        and notes on substituted joints.
    """
    import pinocchio as pin

    names = list(robot.joint_names)
    q = dataset.get("q_meas", names)
    qd = dataset.get("qd_meas", names)
    notes: list[str] = []
    measured = np.any(np.isfinite(q), axis=0)
    for fallback in ("q_des", "q_id"):
        if np.all(measured):
            break
        sub = dataset.get(fallback, names)
        use = ~measured & np.any(np.isfinite(sub), axis=0)
        if np.any(use):
            q[:, use] = sub[:, use]
            notes.append(
                f"joints {', '.join(n for n, u in zip(names, use, strict=True) if u)} are not "
                f"measured: {fallback} used for forward kinematics"
            )
            measured = measured | use
    if not np.all(measured):
        missing = [n for n, m in zip(names, measured, strict=True) if not m]
        notes.append(f"joints {', '.join(missing)} have no angle: 0 used for forward kinematics")
        q[:, ~measured] = 0.0
    qd_missing = ~np.any(np.isfinite(qd), axis=0)
    qd[:, qd_missing] = 0.0
    model = robot.model
    data = model.createData()
    pos = np.full((dataset.n_steps, 3), np.nan)
    vel = np.full((dataset.n_steps, 3), np.nan)
    frame = robot.ee_frame_id
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(dataset.n_steps):
        if not np.all(np.isfinite(q[k])):
            continue
        v = qd[k] if np.all(np.isfinite(qd[k])) else np.zeros(robot.nq)
        pin.forwardKinematics(model, data, q[k], v)
        pos[k] = pin.updateFramePlacement(model, data, frame).translation
        if np.all(np.isfinite(qd[k])):
            vel[k] = pin.getFrameVelocity(model, data, frame, world).linear
    if base is not None:
        quat = base.pose[:, 3:7]
        v_b, w_b = base.twist[:, :3], base.twist[:, 3:6]
        vel = quat_rotate(quat, v_b + np.cross(w_b, pos) + vel)
        pos = base.pose[:, :3] + quat_rotate(quat, pos)
    return pos, vel, notes


def ee_actual(
    dataset: Dataset,
    robot: RobotModel | None,
    skipped: list[Skipped] | None = None,
    base: BasePose | str | None = None,
) -> tuple[np.ndarray | None, np.ndarray | None, str, Stats | None]:
    """Actual end-effector position and velocity: ground truth, else forward kinematics.

    ``base``: a flight run's measured base (:func:`forward_kinematics`), or why a flight run has
    none (no forward kinematics then; the reason goes to ``skipped``).

    Returns:
        ``(pos, vel, source, fk_vs_ground_truth)``: ``(N, 3)`` arrays or ``None``, the source
        (``ground_truth``, ``fk`` or ``""``) and ``‖FK − ground truth‖`` statistics [m] when
        both exist.
    """
    skipped = skipped if skipped is not None else []
    fk_pos = fk_vel = None
    if isinstance(base, str):
        skipped.append(Skipped("forward kinematics", base))
    elif robot is not None and dataset.has("q_meas"):
        fk_pos, fk_vel, notes = forward_kinematics(robot, dataset, base)
        for note in notes:
            skipped.append(Skipped("forward kinematics", note))
    elif robot is None:
        skipped.append(Skipped("forward kinematics", "no robot model given (--robot / --urdf)"))
    else:
        skipped.append(Skipped("forward kinematics", "no measured joint angles (q_meas)"))
    if dataset.has("ee_pos_gt"):
        pos = dataset.get("ee_pos_gt", XYZ)
        vel = dataset.get("ee_vel_gt", XYZ) if dataset.has("ee_vel_gt") else fk_vel
        fk_gt = None
        if fk_pos is not None:
            fk_gt = series_stats(np.linalg.norm(fk_pos - pos, axis=1), dataset.t)
        return pos, vel, "ground_truth", fk_gt
    if fk_pos is not None:
        return fk_pos, fk_vel, "fk", None
    return None, None, "", None


def end_effector(
    dataset: Dataset,
    robot: RobotModel | None,
    skipped: list[Skipped],
    base: BasePose | str | None = None,
) -> EndEffector:
    """The :class:`EndEffector` metrics; what cannot be computed goes to ``skipped``
    (``base``: see :func:`ee_actual`)."""
    pos, vel, source, fk_gt = ee_actual(dataset, robot, skipped, base)
    t = dataset.t
    errors: dict[str, AxisErrors | None] = {}
    for name, actual, target_q in (
        ("pos_error", pos, "ee_pos_target"),
        ("vel_error", vel, "ee_vel_target"),
    ):
        errors[name] = None
        if actual is None:
            skipped.append(
                Skipped(f"ee.{name}", "no actual end-effector data (ground truth or FK)")
            )
            continue
        if not dataset.has(target_q):
            skipped.append(Skipped(f"ee.{name}", f"no {target_q} in the log"))
            continue
        err = actual - dataset.get(target_q, XYZ)
        x, y, z = (series_stats(err[:, i], t) for i in range(3))
        errors[name] = AxisErrors(x=x, y=y, z=z, norm=series_stats(np.linalg.norm(err, axis=1), t))
    return EndEffector(
        source=source or None,
        fk_vs_ground_truth=fk_gt,
        pos_error=errors["pos_error"],
        vel_error=errors["vel_error"],
    )
