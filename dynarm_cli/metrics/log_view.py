"""The report's view of a run: a :class:`~dynarm_cli.log.records.LogData` of a dataset.

The report draws dynarm logs; :func:`log_view` gives any run (a bag included) that form, with the
best available quantity in each field (see its docstring). A dataset read from a dynarm log gives
back that log unchanged.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli import __version__
from dynarm_cli.log.records import LogData, LogMeta
from dynarm_cli.metrics.ee import ee_actual
from dynarm_cli.metrics.id_check import logged_thrust
from dynarm_cli.runs.dataset import Dataset

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel


def log_view(dataset: Dataset, robot: RobotModel | None) -> LogData:
    """A ``kind="sim"`` :class:`~dynarm_cli.log.records.LogData` of the dataset: the form the
    report draws and :func:`~dynarm_cli.metrics.summary.summarize` summarises.

    Fields: ``q``/``qd`` the ID's (``q_id``/``qd_id``, else the commands), ``qdd``, ``q_des``/
    ``qd_des`` the commands (else the ID's), ``tau`` the ID torque (else ``tau_ff``),
    ``tau_by_thrust``, ``rnea``, ``thrust`` the requested thrust (fresh samples) over the clamped
    command, ``ee_pos``/``ee_vel`` ground truth or FK, the ee targets, ``solve_time`` [s],
    ``residual`` ``|τ + Bλ − rnea|∞`` of the logged values, ``q_meas``/``qd_meas`` (``None``
    without joint_states), ``tau_applied`` the measured effort, ``thrust_cmd`` the request,
    ``thrust_applied`` the clamped command. A field with no data is NaN; the names of such
    fields are in ``meta.settings["unfilled"]``. A dataset read from a dynarm log gives back
    that log unchanged.
    """

    if dataset.log is not None and (
        robot is None or tuple(robot.joint_names) == dataset.log.meta.joint_names
    ):
        return dataset.log
    joints = tuple(robot.joint_names) if robot is not None else dataset.joint_names
    rotors = tuple(robot.rotor_names) if robot is not None else dataset.rotor_names
    n, nq, nr = dataset.n_steps, len(joints), len(rotors)
    unfilled: list[str] = []

    def first(field: str, *options: str, labels: tuple[str, ...] = joints) -> np.ndarray:
        for name in options:
            if dataset.has(name):
                return dataset.get(name, labels)
        unfilled.append(field)
        return np.full((n, len(labels)), np.nan)

    def optional(*options: str, labels: tuple[str, ...] = joints) -> np.ndarray | None:
        for name in options:
            if dataset.has(name):
                return dataset.get(name, labels)
        return None

    xyz = ("x", "y", "z")
    pos, vel, _source, _extra = ee_actual(dataset, robot)
    if pos is None:
        unfilled.append("ee_pos")
        pos = np.full((n, 3), np.nan)
    if vel is None:
        unfilled.append("ee_vel")
        vel = np.full((n, 3), np.nan)
    tau = first("tau", "tau", "tau_ff")
    tbt = first("tau_by_thrust", "tau_by_thrust")
    rnea = first("rnea", "rnea")
    lam, lam_src = logged_thrust(dataset, list(rotors))
    if not lam_src:
        unfilled.append("thrust")
    solve = dataset.get("solve_time", ("",))[:, 0] if dataset.has("solve_time") else None
    if solve is None:
        unfilled.append("solve_time")
        solve = np.full(n, np.nan)
    with np.errstate(invalid="ignore"):
        residual = np.max(np.abs(tau + tbt - rnea), axis=1) if nq else np.zeros(n)
    if robot is not None:
        rated, peak, vmax = robot.torque_rated, robot.torque_peak, robot.velocity_max
        tmin, tmax = robot.thrust_min, robot.thrust_max
        skeleton, vectoring = robot.skeleton_joints, robot.vectoring_joints
        robot_name = robot.name
    else:
        rated = peak = vmax = np.full(nq, np.inf)
        tmin, tmax = np.full(nr, -np.inf), np.full(nr, np.inf)
        skeleton, vectoring, robot_name = (), (), "unknown"
    q = first("q", "q_id", "q_des")
    qd = first("qd", "qd_id", "qd_des")
    qdd = first("qdd", "qdd")
    q_des = first("q_des", "q_des", "q_id")
    qd_des = first("qd_des", "qd_des", "qd_id")
    pos_target = first("ee_pos_target", "ee_pos_target", labels=xyz)
    vel_target = first("ee_vel_target", "ee_vel_target", labels=xyz)
    acc_target = first("ee_acc_target", "ee_acc_target", labels=xyz)
    dt = np.median(np.diff(dataset.t)) if n > 1 else 0.0
    meta = LogMeta(
        kind="sim",
        robot_name=robot_name,
        joint_names=joints,
        skeleton_joints=skeleton,
        vectoring_joints=vectoring,
        rotor_names=rotors,
        torque_min=-peak,
        torque_max=peak,
        torque_rated=rated,
        torque_peak=peak,
        velocity_max=vmax,
        thrust_min=tmin,
        thrust_max=tmax,
        rate_hz=1.0 / dt if dt > 0 else 1.0,
        scenario_name=dataset.name,
        scenario_yaml="",
        scenario_hash="",
        versions={"dynarm": __version__},
        settings={
            "source": dataset.source_format,
            "files": ", ".join(dataset.files),
            "topic_map": dataset.topic_map,
            "grid": dataset.grid,
            "actuator_limits": "peak",
            "torque_limits": "peak",
            "unfilled": ",".join(unfilled),
        },
    )
    thrust_cmd = optional("thrust_requested", labels=rotors)
    return LogData(
        meta=meta,
        t=dataset.t.copy(),
        q=q,
        qd=qd,
        qdd=qdd,
        q_des=q_des,
        qd_des=qd_des,
        tau=tau,
        tau_by_thrust=tbt,
        rnea=rnea,
        thrust=lam,
        ee_pos=pos,
        ee_vel=vel,
        ee_pos_target=pos_target,
        ee_vel_target=vel_target,
        ee_acc_target=acc_target,
        status=["logged"] * n,
        solve_time=solve,
        residual=residual,
        active_limits=[()] * n,
        flagged=np.zeros(n, dtype=bool),
        q_meas=optional("q_meas"),
        qd_meas=optional("qd_meas"),
        tau_applied=optional("tau_meas"),
        thrust_cmd=thrust_cmd,
        thrust_applied=optional("thrust", labels=rotors),
        complete=True,
        error="",
        path=dataset.files[0] if dataset.files else None,
    )
