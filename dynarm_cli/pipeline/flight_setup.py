"""What a ``base: floating`` plan or simulation is built from (issue #15; docs/flight.md).

A flight scenario holds the base at ``flight.base_position`` (identity orientation) while the
end effector follows ``task:`` (world frame). The joint references come from the fixed-base
:class:`~dynarm_cli.planning.joint_planner.JointPlanner` of the same robot with its root placed at
the base target: with the base where it should be, the joint motion that puts the end effector on
its target is the fixed-base IK of ``target − base_position``. The whole-body flight ID then
decides q̈ (base rows included), τ and the thrust vectors so that the base stays and the joints
follow.

Those references do not depend on the measured state (the planner runs open loop on the target),
so a simulation plans them ahead of the cycles, block by block (:class:`JointReferencePlan`), each
block in one compiled call (:mod:`dynarm_cli.planning.references`), as the fixed-base closed loop
plans its IK targets (issue 14, :mod:`dynarm_cli.planning.targets`).
"""

from __future__ import annotations

import time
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
from dynarm_cli.planning.joint_planner import JointPlanner, JointReference
from dynarm_cli.planning.references import OpenLoopReferences
from dynarm_cli.scenario import Scenario
from dynarm_cli.trajectory import EEReference, Trajectory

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


def direction_cycles(s: Scenario) -> int:
    """Control cycles per run of the whole-body controller's direction stage
    (``flight.direction_rate_hz``; unset: 1, every cycle).

    Raises :class:`ScenarioError` naming the key unless 0 < direction_rate_hz <= rate_hz with
    rate_hz an integer multiple of it.
    """
    rate = s.flight.direction_rate_hz
    if rate is None:
        return 1
    ratio = s.rate_hz / rate
    every = round(ratio)
    if rate <= 0.0 or rate > s.rate_hz * (1.0 + 1e-12) or abs(ratio - every) > 1e-9 * ratio:
        raise ScenarioError(
            f"{s.source}: flight.direction_rate_hz: {rate:g} Hz (allowed: > 0, <= rate_hz = "
            f"{s.rate_hz:g} Hz, with rate_hz an integer multiple of it)"
        )
    return int(every)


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
    direction_every = direction_cycles(s)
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
            **(
                {"flight.direction_rate_hz": f"{f.direction_rate_hz:g}"}
                if kind == "sim" and direction_every > 1
                else {}
            ),
            **(
                {"flight.qp_shortcut": "false"}
                if kind == "sim" and s.flight.controller == "whole_body" and not f.qp_shortcut
                else {}
            ),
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


class JointReferencePlan:
    """The joint references of a flight simulation, planned ahead in blocks of cycles.

    The references of cycle k are those of :meth:`JointPlanner.step` (open loop) on the target
    ``pos_world[k] − base_position`` at ``times[k]``, in cycle order, after the references at
    t = 0 that the run starts from (:attr:`first`). ``block_size`` cycles are planned at once
    (memory stays bounded on long runs), in one compiled call where the planner's options allow
    (:class:`~dynarm_cli.planning.references.OpenLoopReferences`: the planner's numbers to
    round-off, the planner itself for the cycles the kernel stops at); :attr:`plan_time` [s] is
    the time spent planning.

    Args:
        planner: the run's planner (stepped by this plan only).
        base_position: the held base position, world frame [m] (3,).
        pos_world, vel_world, acc_world: end-effector targets (N, 3) [m, m/s, m/s²], world frame.
        times: control instants (N,) [s].
        compiled: False steps the planner in every cycle (the reference path).
    """

    def __init__(
        self,
        planner: JointPlanner,
        base_position: FloatArray,
        pos_world: FloatArray,
        vel_world: FloatArray,
        acc_world: FloatArray,
        times: FloatArray,
        block_size: int = 500,
        compiled: bool = True,
    ) -> None:
        self.planner = planner
        self.references = OpenLoopReferences(planner, compiled)
        self._pos = np.ascontiguousarray(np.asarray(pos_world, dtype=float) - base_position)
        self._vel = np.ascontiguousarray(vel_world, dtype=float)
        self._acc = np.ascontiguousarray(acc_world, dtype=float)
        self._times = np.ascontiguousarray(times, dtype=float)
        self._block_size = block_size
        self.plan_time = 0.0
        #: the references at t = 0 (the initial posture and the controller's first target)
        self.first: JointReference = planner.step(
            EEReference(self._pos[0], self._vel[0], self._acc[0]), 0.0
        )
        nq = planner.robot.nq
        self._start, self._stop = 0, 0
        self._refs = np.empty((0, 3, nq))

    def _plan_block(self, k: int) -> None:
        t0 = time.perf_counter()
        stop = min(k + self._block_size, len(self._times))
        self._refs = self.references.block(
            self._pos[k:stop], self._vel[k:stop], self._acc[k:stop], self._times[k:stop]
        )
        self._start, self._stop = k, stop
        self.plan_time += time.perf_counter() - t0

    def at(self, k: int) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q_des [rad], q̇_des [rad/s], q̈_ff [rad/s²]) (n,) of cycle k; cycles asked in order."""
        if not self._start <= k < self._stop:
            if k != self._stop:
                raise ValueError(f"cycle {k} asked out of order (next: {self._stop})")
            self._plan_block(k)
        row = self._refs[k - self._start]
        return row[0], row[1], row[2]
