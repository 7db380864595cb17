"""What a ``base: floating`` plan or simulation is built from (issue #15; docs/flight.md).

A flight scenario holds the base at ``flight.base_position`` (identity orientation) while the
end effector follows ``task:`` (world frame). The joint references come from the fixed-base
:class:`~dynarm_cli.planning.joint_planner.JointPlanner` of the same robot with its root placed at
the base target: with the base where it should be, the joint motion that puts the end effector on
its target is the fixed-base IK of ``target − base_position``. The whole-body flight ID then
decides q̈ (base rows included), τ and the thrust vectors so that the base stays and the joints
follow.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.control.flight_tasks import BaseTarget, PoseGains
from dynarm_cli.control.flight_types import ConeForm, FlightLimits, FlightWeights
from dynarm_cli.errors import ScenarioError
from dynarm_cli.log.records import LogMeta
from dynarm_cli.model.floating import FlightModel
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import (
    build_trajectory,
    id_weights,
    initial_posture,
    log_meta,
    planner_settings,
    robot_base,
)
from dynarm_cli.pipeline.flight_realism import base_noise_realism
from dynarm_cli.pipeline.limits import check_run_size
from dynarm_cli.planning.joint_planner import JointPlanner
from dynarm_cli.scenario import Scenario
from dynarm_cli.trajectory import Trajectory

FloatArray = NDArray[np.float64]
#: The flight ID's backends: the cone form needs Clarabel; the polyhedral form takes any.
CONE_SOLVER = "clarabel"


def is_flight(s: Scenario) -> bool:
    """True when the run's base (the scenario's ``base``, else the robot file's) is floating."""
    return robot_base(s, RobotModel.from_file(s.robot_file)) == "floating"


@dataclass(frozen=True)
class FlightSetup:
    """The objects of one flight run.

    Attributes:
        robot: the robot; model: its free-flyer model.
        trajectory: end-effector target (world frame).
        planner: joint references for the base at its target (module docstring).
        base_target: the held base pose; base_gains: its PID (the integral, ``flight.base_ki``,
            acts in ``simulate`` only: a plan is the nominal model, with no steady error).
        weights, limits: of the flight ID (W1, W2 from ``id.case``/``id.weights``).
        form, solver: cone form through Clarabel when ``id.solver`` is clarabel, else the
            polyhedral inner approximation through ``id.solver``.
        q0: initial configuration (base at its target, joints at ``planner.initial_posture``).
        times: control instants [s].
        meta: log metadata (``settings.base = floating``).
    """

    robot: RobotModel
    model: FlightModel
    trajectory: Trajectory
    planner: JointPlanner
    base_target: BaseTarget
    base_gains: PoseGains
    weights: FlightWeights
    limits: FlightLimits
    form: ConeForm
    solver: str
    q0: FloatArray
    times: FloatArray
    meta: LogMeta

    @property
    def base_position(self) -> FloatArray:
        """Held base position, world frame [m]."""
        return self.base_target.pos_world


def flight_setup(s: Scenario, kind: str) -> FlightSetup:
    """Build and check everything a flight run needs (``kind``: ``plan`` or ``sim``).

    Raises :class:`ScenarioError` naming the key when the robot cannot fly it (no rotor with a
    gimbal, the scenario's controller for a plan).
    """
    check_run_size(s)
    robot = RobotModel.from_file(s.robot_file)
    fm = FlightModel(robot, "floating")
    if kind == "plan" and s.flight.controller != "whole_body":
        raise ScenarioError(
            f"{s.source}: flight.controller: {s.flight.controller!r} is a closed-loop baseline; "
            "plan it with whole_body (allowed for plan: whole_body)"
        )
    f = s.flight
    if f.base_ki >= f.base_kp * f.base_kd:
        raise ScenarioError(
            f"{s.source}: flight.base_ki: {f.base_ki:g} (allowed: 0 <= base_ki < base_kp · "
            f"base_kd = {f.base_kp * f.base_kd:g}, the stability bound of the base PID)"
        )
    traj = build_trajectory(s)
    base_pos = np.array(s.flight.base_position, dtype=float)
    planner = JointPlanner(robot, planner_settings(s, robot), initial_posture(s, robot))
    w = id_weights(s, robot)
    weights = FlightWeights(
        torque=w.torque,
        thrust=w.thrust,
        base=np.full(6, 1e4),
        ee=np.full(3, s.flight.ee_weight),
        joints=np.ones(robot.nq),
        acceleration=1e-6,
    )
    lo, hi = robot.torque_limits(s.id.torque_limits)
    limits = FlightLimits(lo, hi, robot.thrust_min.copy(), robot.thrust_max.copy())
    form: ConeForm = "cone" if s.id.solver == CONE_SOLVER else "polyhedral"
    duration = traj.duration + s.task.hold_after
    n = int(np.ceil(duration * s.rate_hz - 1e-9)) + 1
    meta = log_meta(s, robot, kind)
    settings = dict(meta.settings)
    settings.update(
        {
            "base": "floating",
            **({"controller": f"flight.{s.flight.controller}"} if kind == "sim" else {}),
            "flight.controller": s.flight.controller,
            "flight.form": form,
            "flight.base_position": repr(list(s.flight.base_position)),
            **({"flight.base_ki": f"{f.base_ki:g}"} if kind == "sim" and f.base_ki > 0 else {}),
        }
    )
    realism = dict(meta.sim_realism)
    if kind == "sim":
        realism.update(base_noise_realism(s.sim))
    meta = LogMeta(**{**meta.__dict__, "settings": settings, "sim_realism": realism})
    return FlightSetup(
        robot=robot,
        model=fm,
        trajectory=traj,
        planner=planner,
        base_target=BaseTarget.hold(base_pos, np.eye(3)),
        base_gains=PoseGains(
            f.base_kp,
            f.base_kd,
            f.base_kp,
            f.base_kd,
            ki_pos=f.base_ki,
            ki_rot=f.base_ki,
            integral_limit=f.base_integral_limit,
        ),
        weights=weights,
        limits=limits,
        form=form,
        solver=s.id.solver,
        q0=fm.configuration(initial_posture(s, robot), base_pos),
        times=np.arange(n) / s.rate_hz,
        meta=meta,
    )
