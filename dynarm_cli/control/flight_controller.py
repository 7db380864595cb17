"""Flight controller with gimbal lag: desired thrust vectors steer the gimbals, the wrench applied
now uses the rotors' actual axes.

Each control cycle, at the measured state (q, v):

1. **Direction** — the flight ID over thrust *vectors* (:class:`~dynarm_cli.control.flight_qp.FlightID`,
   ``thrust_model="vector"``) gives the thrust f_i* each rotor should exert. Its direction, in the
   gimbal's zero frame, becomes the gimbal command (φ, θ) (:func:`gimbal_angles`, clipped to the
   gimbal's joint limits); a rotor asked for less than ``min_thrust_for_direction`` keeps its
   previous command (no direction to follow).
2. **Wrench now** — the flight ID over thrust *along each rotor's actual +z*
   (``thrust_model="axis"``, B(q) at the measured gimbal angles) gives the (τ, λ) applied this
   cycle. Its limits are boxes on τ and λ (no cone), so it is solved by daqp
   (:data:`APPLIED_SOLVER`) whatever the direction stage's solver. Its joint task drives the skeleton joints towards their references and the gimbal joints
   towards the new command (servo PD: q̈ = Kp (φ_cmd − φ) − Kd φ̇), so τ includes the gimbal torques
   that steer them; the base task is soft (weight ``base_weight``) so a lagging gimbal degrades the
   base tracking for a few cycles instead of making the step infeasible.

The gimbals therefore never need to be where the ideal vector solution wants them: the applied
wrench is always one the rotors can produce at their actual orientation. For the same reason the
direction stage may run slower than the applied one (``step(..., run_direction=False)`` keeps the
last commands; ``flight.direction_rate_hz`` in a simulation, docs/flight.md).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.control.flight_qp import FlightID
from dynarm_cli.control.flight_steering import GimbalSteering
from dynarm_cli.control.flight_task_kernels import along_axes_into, joint_targets_into
from dynarm_cli.control.flight_tasks import BaseIntegrator, BaseTarget, PoseGains, base_pid_target
from dynarm_cli.control.flight_types import (
    ConeForm,
    FlightIDResult,
    FlightLimits,
    FlightTargets,
    FlightWeights,
)
from dynarm_cli.model.floating import FlightModel, FlightTerms

FloatArray = NDArray[np.float64]
#: The applied stage's backend: its QP has box limits only (τ, λ along the actual axes), the
#: active-set solver daqp solves it exactly and ~10× faster than Clarabel's interior point.
APPLIED_SOLVER = "daqp"


@dataclass(frozen=True)
class FlightControllerSettings:
    """Gains and options of :class:`FlightController`.

    Attributes:
        joint_kp, joint_kd: skeleton-joint PD [1/s², 1/s] towards the posture reference.
        gimbal_kp, gimbal_kd: gimbal servo PD [1/s², 1/s] towards the commanded angles.
        base_gains: base-pose PD.
        base_weight: weight of the soft base task in both stages.
        min_thrust_for_direction: below this ‖f_i*‖ [N] the gimbal command is kept.
        form, solver: the direction stage: cone form through Clarabel, or the polyhedral form
            with any backend (the applied stage uses :data:`APPLIED_SOLVER`).
        skip_qp_when_inactive: both stages return their optimum without the backend when no
            limit binds (:class:`~dynarm_cli.control.flight_qp.FlightID`, status
            ``"unconstrained"``); False: every step through the backends.
    """

    joint_kp: float = 100.0
    joint_kd: float = 20.0
    gimbal_kp: float = 400.0
    gimbal_kd: float = 40.0
    base_gains: PoseGains = field(default_factory=PoseGains)
    base_weight: float = 1e4
    min_thrust_for_direction: float = 0.5
    form: ConeForm = "cone"
    solver: str = "clarabel"
    skip_qp_when_inactive: bool = True


@dataclass(frozen=True)
class FlightCommand:
    """One cycle's output.

    Attributes:
        tau: joint torques (n,) [N·m]; thrust: λ along each rotor's actual +z (Nr,) [N].
        thrust_vector_desired: the direction stage's f* (Nr, 3) [N], world frame.
        thrust_vector_applied: λ_i z_i (Nr, 3) [N], world frame.
        gimbal_command: commanded angles of every vectoring joint (robot joint order) [rad].
        direction: stage-1 result; applied: stage-2 result.
    """

    tau: FloatArray
    thrust: FloatArray
    thrust_vector_desired: FloatArray
    thrust_vector_applied: FloatArray
    gimbal_command: FloatArray
    direction: FlightIDResult
    applied: FlightIDResult


class FlightController:
    """Two-stage flight controller of a floating ``model`` (see module docstring)."""

    def __init__(
        self,
        model: FlightModel,
        weights: FlightWeights,
        limits: FlightLimits,
        joint_reference: FloatArray,
        base_target: BaseTarget,
        settings: FlightControllerSettings | None = None,
        base_integrator: BaseIntegrator | None = None,
    ) -> None:
        if model.base != "floating":
            raise ValueError("the flight controller needs a floating-base model")
        self.model = model
        self.settings = settings or FlightControllerSettings()
        s = self.settings
        w = FlightWeights(
            torque=weights.torque,
            thrust=weights.thrust,
            base=np.full(6, s.base_weight),
            ee=np.zeros(3),
            joints=weights.joints,
            acceleration=weights.acceleration,
        )
        skip = s.skip_qp_when_inactive
        self.direction_id = FlightID(
            model, w, limits, "vector", s.form, s.solver, hard_tasks=("joints",),
            skip_qp_when_inactive=skip,
        )  # fmt: skip
        self.applied_id = FlightID(
            model, w, limits, "axis", "polyhedral", APPLIED_SOLVER, hard_tasks=("joints",),
            skip_qp_when_inactive=skip,
        )  # fmt: skip
        robot = model.robot
        self.joint_reference = np.asarray(joint_reference, dtype=float).copy()
        self.joint_velocity_reference = np.zeros_like(self.joint_reference)
        self.joint_acceleration_reference = np.zeros_like(self.joint_reference)
        self.base_target = base_target
        self.base_integrator = base_integrator  # the base task's integral action (None: PD)
        self._gimbal = robot.vectoring_idx
        self._skeleton = robot.skeleton_idx
        self.gimbal_command = self.joint_reference[self._gimbal].copy()
        self._steering = GimbalSteering(model, s.min_thrust_for_direction)
        self._last_direction: FlightIDResult | None = None
        self._skeleton_idx = np.asarray(self._skeleton, dtype=np.int64)
        self._gimbal_idx = np.asarray(self._gimbal, dtype=np.int64)
        self._no_joints = np.zeros(0, dtype=np.int64)
        self._joint_gains = np.array(
            [s.joint_kp, s.joint_kd, s.gimbal_kp, s.gimbal_kd], dtype=float
        )

    def set_joint_reference(
        self, q_ref: FloatArray, qd_ref: FloatArray, qdd_ref: FloatArray
    ) -> None:
        """Skeleton-joint references of this cycle: angle [rad], rate [rad/s] and feed-forward
        acceleration [rad/s²] (robot joint order; the gimbal entries are ignored)."""
        sk = self._skeleton
        self.joint_reference[sk] = np.asarray(q_ref, dtype=float)[sk]
        self.joint_velocity_reference[sk] = np.asarray(qd_ref, dtype=float)[sk]
        self.joint_acceleration_reference[sk] = np.asarray(qdd_ref, dtype=float)[sk]

    def _joint_targets(self, qj: FloatArray, qdj: FloatArray) -> FloatArray:
        """Task accelerations of every joint [rad/s²]: the skeleton PD with feed-forward, and the
        gimbal servo towards the current :attr:`gimbal_command` (one compiled call,
        :func:`~dynarm_cli.control.flight_task_kernels.joint_targets_into`)."""
        a = np.empty(qj.shape[0])
        joint_targets_into(
            qj, qdj, self.joint_reference, self.joint_velocity_reference,
            self.joint_acceleration_reference, self._skeleton_idx, self._gimbal_idx,
            self.gimbal_command, self._joint_gains, a,
        )  # fmt: skip
        return a

    def _gimbal_targets(self, a: FloatArray, qj: FloatArray, qdj: FloatArray) -> None:
        """The gimbal rows of :meth:`_joint_targets` again (after a new :attr:`gimbal_command`)."""
        joint_targets_into(
            qj, qdj, self.joint_reference, self.joint_velocity_reference,
            self.joint_acceleration_reference, self._no_joints, self._gimbal_idx,
            self.gimbal_command, self._joint_gains, a,
        )  # fmt: skip

    def step(
        self,
        q: FloatArray,
        v: FloatArray,
        t: float = 0.0,
        terms: FlightTerms | None = None,
        *,
        run_direction: bool = True,
    ) -> FlightCommand:
        """Commands for the measured state (q, v) (free-flyer coordinates) at time ``t`` [s].

        ``terms``: the model's terms at (q, v) when the caller has them already
        (:meth:`~dynarm_cli.model.floating.FlightModel.compute`), else computed here.
        ``run_direction``: solve the direction stage this cycle (the default); ``False`` keeps
        the gimbal commands and the direction result of the last cycle that solved it (a
        direction stage slower than the control rate, ``flight.direction_rate_hz``; the first
        call always solves it).
        """
        m = self.model
        if terms is None:
            terms = m.compute(q, v)
        pos, R = m.base_pose(q)
        base_acc = base_pid_target(
            pos, R, v[:6], self.base_target, self.settings.base_gains, self.base_integrator
        )
        qj, qdj = np.ascontiguousarray(q[7:], dtype=float), np.ascontiguousarray(v[6:], dtype=float)
        joint_acc = self._joint_targets(qj, qdj)
        direction = self._last_direction
        if run_direction or direction is None:
            direction = self.direction_id.solve(
                terms, FlightTargets(base=base_acc, joints=joint_acc.copy()), t
            )
            self._last_direction = direction
            self._steering.update(
                terms.nominal_axis_world,
                terms.roll_axis_world,
                direction.thrust,
                self.gimbal_command,
            )
            self._gimbal_targets(joint_acc, qj, qdj)  # the servo towards the new command
        applied = self.applied_id.solve(terms, FlightTargets(base=base_acc, joints=joint_acc), t)
        thrust = np.empty(applied.thrust.shape[0])  # λ along each actual axis
        along_axes_into(applied.thrust, terms.rotor_axis_world, thrust)
        return FlightCommand(
            tau=applied.tau,
            thrust=thrust,
            thrust_vector_desired=direction.thrust,
            thrust_vector_applied=applied.thrust,
            gimbal_command=self.gimbal_command.copy(),
            direction=direction,
            applied=applied,
        )
