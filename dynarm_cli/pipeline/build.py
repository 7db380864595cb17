"""Turn a validated :class:`~dynarm_cli.scenario.Scenario` into the objects of the pipeline.

Robot-dependent checks that the scenario schema cannot do (joint and rotor names in gains, weights
and the initial posture; vector lengths) happen here and raise :class:`ScenarioError` naming the
scenario file and key.
"""

from __future__ import annotations

import platform
from collections.abc import Mapping, Sequence
from importlib import metadata

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli import __version__
from dynarm_cli.control.id_qp import TorqueThrustID
from dynarm_cli.control.id_result import IDLimits, IDWeights
from dynarm_cli.control.qp_import import qpsolvers
from dynarm_cli.errors import RobotModelError, ScenarioError
from dynarm_cli.log.records import LogMeta
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.planning.ik import IKSettings
from dynarm_cli.planning.joint_planner import PlannerSettings
from dynarm_cli.scenario import (
    CircleTask,
    FigureEightTask,
    MinJerkTask,
    Scenario,
    WaypointsTask,
    scenario_to_yaml,
)
from dynarm_cli.trajectory import (
    Circle,
    FigureEight,
    Lemniscate,
    MinimumJerk,
    Trajectory,
    Waypoints,
)

FloatArray = NDArray[np.float64]


def _err(s: Scenario, key: str, msg: str) -> ScenarioError:
    return ScenarioError(f"{s.source}: {key}: {msg}")


def per_name_vector(
    s: Scenario,
    key: str,
    spec: float | Sequence[float] | Mapping[str, float],
    names: Sequence[str],
    default: float,
) -> FloatArray:
    """A scalar, a list (one entry per name) or a name → value mapping as a vector over ``names``."""
    if isinstance(spec, Mapping):
        out = np.full(len(names), default, dtype=float)
        index = {n: i for i, n in enumerate(names)}
        for name, value in spec.items():
            if name not in index:
                raise _err(s, f"{key}.{name}", f"unknown name (allowed: {', '.join(names)})")
            out[index[name]] = value
        return out
    if isinstance(spec, int | float):
        return np.full(len(names), float(spec))
    values = np.asarray(spec, dtype=float)
    if values.shape != (len(names),):
        raise _err(
            s,
            key,
            f"list has {values.size} entries, the robot has {len(names)} ({', '.join(names)})",
        )
    return values


def robot_base(s: Scenario, robot: RobotModel) -> str:
    """The base of the run: the scenario's ``base`` if set, else the robot file's."""
    return s.base if s.base is not None else robot.spec.base


def load_robot(s: Scenario) -> RobotModel:
    """The scenario's robot; robot-file problems are reported against the robot file.

    A floating base (``base: floating``) is rejected here: this is the fixed-base pipeline;
    ``dynarm plan`` / ``simulate`` send flight to :mod:`dynarm_cli.pipeline.flight_runs`
    (docs/flight.md), and so do sweeps (:func:`~dynarm_cli.pipeline.runs.prepare_run`);
    ``dynarm tune`` does not fly.
    """
    robot = RobotModel.from_file(s.robot_file)
    if robot_base(s, robot) == "floating":
        where = f"{s.source}: base" if s.base is not None else f"{robot.spec_path}: base"
        raise ScenarioError(
            f"{where}: 'floating': the fixed-base pipeline does not fly (dynarm plan, simulate "
            "and sweep do, docs/flight.md; dynarm tune does not) (allowed here: fixed)"
        )
    return robot


def build_trajectory(s: Scenario) -> Trajectory:
    """The end-effector reference of ``task:``."""
    task = s.task
    try:
        if isinstance(task, MinJerkTask):
            return MinimumJerk(
                start=np.array(task.start), goal=np.array(task.goal), duration=task.duration
            )
        if isinstance(task, CircleTask):
            return Circle(
                center=np.array(task.center),
                radius=task.radius,
                speed=task.speed,
                plane=task.plane,
                laps=task.laps,
                ramp_time=task.ramp_time,
                start_angle=task.start_angle,
            )
        if isinstance(task, FigureEightTask) and task.shape == "lemniscate":
            return Lemniscate(
                center=np.array(task.center),
                radius=task.radius,
                speed=task.speed,
                plane=task.plane,
                laps=task.laps,
                ramp_time=task.ramp_time,
            )
        if isinstance(task, FigureEightTask):
            return FigureEight(
                center=np.array(task.center),
                radius=task.radius,
                speed=task.speed,
                plane=task.plane,
                laps=task.laps,
                ramp_time=task.ramp_time,
            )
        if isinstance(task, WaypointsTask):
            return Waypoints(
                points=np.array(task.points),
                times=np.array(task.times),
                stop_at_waypoints=task.stop_at_waypoints,
            )
    except ValueError as exc:
        raise _err(s, "task", str(exc)) from exc
    raise _err(s, "task.type", f"unsupported task {type(task).__name__}")


def initial_posture(s: Scenario, robot: RobotModel) -> FloatArray:
    """The IK seed at t = 0 from ``planner.initial_posture`` [rad]."""
    try:
        return robot.posture(dict(s.planner.initial_posture))
    except RobotModelError as exc:
        raise ScenarioError(f"{s.source}: {exc}") from exc


def planner_settings(s: Scenario, robot: RobotModel) -> PlannerSettings:
    """Eq. (7) gains and planner options as arrays over the robot's joints."""
    p = s.planner
    return PlannerSettings(
        kp=per_name_vector(s, "planner.kp", p.kp, robot.joint_names, 0.0),
        kd=per_name_vector(s, "planner.kd", p.kd, robot.joint_names, 0.0),
        acceleration=p.acceleration,
        vectoring=p.vectoring,
        ik=IKSettings(
            max_iterations=p.ik.max_iterations,
            tolerance=p.ik.tolerance,
            damping=p.ik.damping,
            max_step=p.ik.max_step,
        ),
    )


def id_weights(s: Scenario, robot: RobotModel) -> IDWeights:
    """W1 over all joints, W2 over all rotors (Table III case or explicit ``id.weights``)."""
    w1, w2 = s.weights_resolved()
    return IDWeights(
        torque=per_name_vector(s, "id.weights.torque", w1, robot.joint_names, 1.0),
        thrust=per_name_vector(s, "id.weights.thrust", w2, robot.rotor_names, 1.0),
    )


def id_limits(s: Scenario, robot: RobotModel) -> IDLimits:
    """Eqs. (5)-(6) bounds for the scenario's limit set."""
    lo, hi = robot.torque_limits(s.id.torque_limits)
    return IDLimits(lo, hi, robot.thrust_min.copy(), robot.thrust_max.copy())


def build_id(s: Scenario, robot: RobotModel) -> TorqueThrustID:
    """The ID QP of the scenario (checks the backend is installed)."""
    return TorqueThrustID(
        robot,
        id_weights(s, robot),
        id_limits(s, robot),
        form=s.id.form,
        solver=s.id.solver,
        options=dict(s.id.solver_options),
        on_infeasible=s.id.on_infeasible,
    )


def software_versions(solver: str, kind: str = "plan") -> dict[str, str]:
    """Versions of dynarm and the libraries a result depends on."""

    def version(dist: str) -> str:
        try:
            return metadata.version(dist)
        except metadata.PackageNotFoundError:
            return "not installed"

    backend_dist = {
        "daqp": "daqp",
        "quadprog": "quadprog",
        "osqp": "osqp",
        "proxqp": "proxsuite",
        "clarabel": "clarabel",
        "highs": "highspy",
    }.get(solver, solver)
    versions = {
        "dynarm": __version__,
        "pinocchio": str(pin.__version__),
        "qpsolvers": str(qpsolvers.__version__),
        f"solver.{solver}": version(backend_dist),
        "numpy": np.__version__,
        "python": platform.python_version(),
    }
    if kind == "sim":
        versions["dartpy"] = version("dartpy")
    return versions


def log_meta(s: Scenario, robot: RobotModel, kind: str) -> LogMeta:
    """Run metadata for the log of ``s`` on ``robot``."""
    lim = id_limits(s, robot)
    w1, w2 = s.weights_resolved()
    return LogMeta(
        kind=kind,
        robot_name=robot.name,
        joint_names=robot.joint_names,
        skeleton_joints=robot.skeleton_joints,
        vectoring_joints=robot.vectoring_joints,
        rotor_names=robot.rotor_names,
        torque_min=lim.tau_min,
        torque_max=lim.tau_max,
        torque_rated=robot.torque_rated,
        torque_peak=robot.torque_peak,
        velocity_max=robot.velocity_max,
        thrust_min=lim.thrust_min,
        thrust_max=lim.thrust_max,
        rate_hz=s.rate_hz,
        scenario_name=s.name,
        scenario_yaml=scenario_to_yaml(s),
        scenario_hash=s.scenario_hash,
        versions=software_versions(s.id.solver, kind),
        settings={
            "solver": s.id.solver,
            "form": s.id.form,
            "case": s.id.case or "",
            "weights.torque": repr(w1),
            "weights.thrust": repr(w2),
            "torque_limits": s.id.torque_limits,
            "on_infeasible": s.id.on_infeasible,
            "acceleration": s.planner.acceleration,
            "vectoring": s.planner.vectoring,
            "acceleration_step_threshold": repr(float(s.planner.acceleration_step_threshold)),
            "robot_file": str(s.robot_file),
            "source": s.source,
            **(_sim_settings(s) if kind == "sim" else {}),
        },
        sim_realism=sim_realism(s) if kind == "sim" else {},
    )


def sim_realism(s: Scenario) -> dict[str, float | int]:
    """The realism settings of the simulated robot, exact (the log's ``sim_realism``)."""
    c = s.sim
    return {
        "mass_scale": float(c.model_mismatch.mass_scale),
        "inertia_scale": float(c.model_mismatch.inertia_scale),
        "sensor_noise_q": float(c.sensor_noise.q),
        "sensor_noise_qd": float(c.sensor_noise.qd),
        "thrust_noise": float(c.thrust_noise),
        "rotor_time_constant": float(c.rotor_time_constant),
        "step_hz": float(c.step_hz),
        "seed": int(c.seed),
    }


def _sim_settings(s: Scenario) -> dict[str, str]:
    c = s.sim
    return {
        "engine": "dart",
        "controller": c.controller,
        "step_hz": f"{c.step_hz:g}",
        "actuator_limits": c.actuator_limits,
        "gimbal_feedforward": str(c.gimbal_feedforward).lower(),
        "joint_pd": f"kp={c.joint_pd.kp!r} kd={c.joint_pd.kd!r}",
        "gimbal_pd": f"kp={c.gimbal_pd.kp!r} kd={c.gimbal_pd.kd!r}",
        "eq7_gains": f"kp={s.planner.kp!r} kd={s.planner.kd!r}",
        "rotor_time_constant": f"{c.rotor_time_constant:g}",
        "thrust_noise": f"{c.thrust_noise:g}",
        "sensor_noise": f"q={c.sensor_noise.q:g} qd={c.sensor_noise.qd:g}",
        "model_mismatch": (
            f"mass={c.model_mismatch.mass_scale:g} inertia={c.model_mismatch.inertia_scale:g}"
        ),
        "seed": str(c.seed),
    }
