"""Joint trajectory generator (paper Sec. IV-A, eq. 7).

Each control cycle:
1. q_des of the skeleton joints by warm-started IK of the end-effector target position;
2. q̇_des = J(q)⁺ v from the target velocity at the actual joints;
3. q̈_ff = J⁺(a − J̇ q̇) from the target acceleration (``acceleration="pinv"``, the paper), or the exact
   time derivative of J⁺v, q̈_ff = J⁺(a − J̇ q̇) + (I − J⁺J) J̇ᵀ (J Jᵀ)⁻¹ v (``"consistent"``): the
   first drops the null-space part of d(J⁺)/dt · v;
4. thrust-vectoring joints from eq. (8) at the target skeleton motion (or held, ``vectoring="hold"``);
5. eq. (7): q̈_des = q̈_ff + Kp (q_des − q) + Kd (q̇_des − q̇), for every joint.

J is the 3×Ns world-frame linear Jacobian of the end-effector point over the skeleton joints.
In planning (no measured state) the actual state is the planned one, so the feedback terms vanish.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.model.dynamics import as_6xn
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.planning.ik import IKSettings, PositionIK
from dynarm_cli.planning.kernels import (
    ee_drift_world,
    eq7_acceleration,
    pinv_acceleration,
    pinv_velocity,
    predict_configuration,
)
from dynarm_cli.planning.vectoring import VerticalThrustRule
from dynarm_cli.trajectory import EEReference

FloatArray = NDArray[np.float64]
AccelerationMode = Literal["pinv", "consistent"]
VectoringMode = Literal["vertical", "hold"]


@dataclass(frozen=True)
class PlannerSettings:
    """Planner options (scenario ``planner:``)."""

    kp: FloatArray  # (Nq,) [1/s²]
    kd: FloatArray  # (Nq,) [1/s]
    acceleration: AccelerationMode = "pinv"
    vectoring: VectoringMode = "vertical"
    ik: IKSettings = field(default_factory=IKSettings)
    first_ik_iterations: int = 500


@dataclass(slots=True)  # per-cycle object: not frozen, which costs ~0.3 µs per field
class JointReference:
    """Joint targets of one control cycle, full Nq vectors in the model's joint order."""

    t: float  # [s]
    q_des: FloatArray  # [rad]
    qd_des: FloatArray  # [rad/s]
    qdd_ff: FloatArray  # feed-forward acceleration [rad/s²]
    qdd_des: FloatArray  # eq. (7) acceleration handed to the ID [rad/s²]
    q: FloatArray  # the state the references were built at [rad]
    qd: FloatArray  # [rad/s]
    ik_iterations: int
    ik_error: float  # [m]
    ee_pos_des_world: FloatArray  # end-effector position at q_des [m] (3,)
    ee_vel_world: FloatArray  # J(q) q̇_des: end-effector velocity of the skeleton rates [m/s] (3,)


def lstsq_pinv(J: FloatArray, damping: float, vel_world: FloatArray) -> FloatArray:
    """(J Jᵀ + δI)⁻¹ [J | v] by least squares (3, Ns + 1): the fallback of ``pinv_velocity`` when
    J Jᵀ + δI is singular (δ = 0 at a singular posture)."""
    A = J @ J.T + damping * np.eye(3)
    X: FloatArray = np.linalg.lstsq(A, np.column_stack([J, vel_world]), rcond=None)[0]
    return X


def _lstsq_velocity(J: FloatArray, damping: float, ref: EEReference) -> FloatArray:
    """Jᵀ (J Jᵀ + δI)⁻¹ v [rad/s] by least squares (the skeleton rates at a singular J)."""
    y: FloatArray = J.T @ lstsq_pinv(J, damping, ref.vel_world)[:, -1]
    return y


class JointPlanner:
    """Stateful per-cycle planner; warm-starts the IK from the previous cycle."""

    def __init__(self, robot: RobotModel, settings: PlannerSettings, q_seed: FloatArray) -> None:
        self.robot = robot
        self.settings = settings
        self.ik = PositionIK(robot, settings.ik)
        self.data = robot.model.createData()
        self.vectoring = VerticalThrustRule(robot)
        self._q_prev: FloatArray = q_seed.copy()
        self._q_hold = q_seed[robot.vectoring_idx].copy()
        self._first = True
        self._ee_support = robot.support_mask(robot.ee_frame_id)
        self._pinv = np.empty((robot.skeleton_idx.size, 3))  # J⁺ of the current cycle
        self._y = np.empty(3)  # (J Jᵀ + δI)⁻¹ v of the current cycle
        self._zeros = np.zeros(robot.nq)
        self._qd_prev: FloatArray | None = None  # the IK predictor's rates [rad/s]
        self._qd_plan = np.zeros(robot.nq)  # J(q_des)⁺ v of the current cycle (closed loop)
        self._t_prev = 0.0

    @property
    def held_vectoring_angles(self) -> FloatArray:
        """The gimbal angles of ``vectoring: hold`` [rad] (the seed's; ``robot.vectoring_idx``
        order), a copy."""
        return self._q_hold.copy()

    @property
    def warm_start(self) -> tuple[FloatArray, FloatArray | None, float]:
        """(q [rad], q̇ [rad/s], t [s]) the next cycle's IK predictor starts from: the previous
        cycle's q_des, its rates (None before the first cycle) and time (copies)."""
        qd = None if self._qd_prev is None else self._qd_prev.copy()
        return self._q_prev.copy(), qd, self._t_prev

    def resume(self, q_prev: FloatArray, qd_prev: FloatArray, t_prev: float) -> None:
        """Continue after cycles planned elsewhere (the compiled open-loop plan,
        :mod:`dynarm_cli.planning.references`): the next cycle's IK predictor starts from q_prev
        [rad] advanced along qd_prev [rad/s] from t_prev [s], as after a :meth:`step` that gave
        them (copied)."""
        self._q_prev = np.array(q_prev, dtype=float)
        self._qd_prev = np.array(qd_prev, dtype=float)
        self._t_prev = float(t_prev)
        self._first = False

    def step(
        self,
        ref: EEReference,
        t: float,
        q: FloatArray | None = None,
        qd: FloatArray | None = None,
    ) -> JointReference:
        """Targets for one cycle. ``q``/``qd`` are the measured state; None plans open loop."""
        robot, s = self.robot, self.settings
        model, data = robot.model, self.data
        sk, vi = robot.skeleton_idx, robot.vectoring_idx
        fid = robot.ee_frame_id
        iters = s.first_ik_iterations if self._first else None
        if self._qd_prev is not None:
            # Predictor: advance the previous target along its velocity, so one Newton step of
            # the IK usually reaches the tolerance.
            seed = predict_configuration(self._q_prev, self._qd_prev, t - self._t_prev)
            ik = self.ik.solve(ref.pos_world, seed, t=t, max_iterations=iters, seed_is_scratch=True)
        else:
            ik = self.ik.solve(ref.pos_world, self._q_prev, t=t, max_iterations=iters)
        self._first = False
        q_des = ik.q
        planning = q is None
        q_act = q_des if q is None else q
        # Skeleton velocity and feed-forward acceleration at the actual joints.
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        J6 = (
            ik.jacobian_ee_world
            if planning
            else as_6xn(pin.computeFrameJacobian(model, data, q_act, fid, lwa))
        )
        qd_des = np.zeros(robot.nq)
        ee_vel = np.empty(3)
        pinv, y = self._pinv, self._y
        if not pinv_velocity(J6, sk, s.ik.damping, ref.vel_world, qd_des, pinv, y, ee_vel):
            # J Jᵀ + δI singular (δ = 0 at a singular posture): least-squares fallback.
            J = J6[:3, sk]
            X = lstsq_pinv(J, s.ik.damping, ref.vel_world)
            pinv[:] = X[:, :-1].T
            y[:] = X[:, -1]
            qd_des[sk] = J.T @ y
            ee_vel[:] = J @ qd_des[sk]
        qd_act = qd_des if qd is None else qd
        qdd_ff = np.zeros(robot.nq)
        # ``data`` holds computeJointJacobiansTimeVariation(q_des, q̇_des) once ``shared`` is set
        # (planning: the actual state is the planned one), so eq. (8) below reuses it.
        shared = False
        if s.acceleration == "consistent":
            pin.computeJointJacobiansTimeVariation(model, data, q_act, qd_act)
            shared = planning
            Jdot = as_6xn(pin.getFrameJacobianTimeVariation(model, data, fid, lwa))
            drift = Jdot[:3, sk] @ qd_act[sk]
            pinv_acceleration(J6, sk, pinv, y, ref.acc_world, drift, Jdot, True, qdd_ff)
        elif planning and self.vectoring.from_jacobians:
            # J̇ q̇ from the world Jacobian and its derivative: the pass eq. (8) below needs anyway.
            pin.computeJointJacobiansTimeVariation(model, data, q_des, qd_des)
            shared = True
            drift = ee_drift_world(
                as_6xn(data.J), as_6xn(data.dJ), qd_des, self._ee_support, ik.ee_pos_world
            )
            pinv_acceleration(J6, sk, pinv, y, ref.acc_world, drift, J6, False, qdd_ff)
        else:
            # J̇ q̇ is the end effector's classical acceleration at q̈ = 0.
            pin.forwardKinematics(model, data, q_act, qd_act, self._zeros)
            drift = pin.getFrameClassicalAcceleration(model, data, fid, lwa).linear
            pinv_acceleration(J6, sk, pinv, y, ref.acc_world, drift, J6, False, qdd_ff)
        # Thrust-vectoring joints: eq. (8) at the target skeleton motion.
        if vi.size:
            if s.vectoring == "vertical" and self.vectoring.from_jacobians:
                if not shared:
                    pin.computeJointJacobiansTimeVariation(model, data, q_des, qd_des)
                qv, qdv, qddv = self.vectoring.targets_from_jacobians(data, qd_des, qdd_ff)
            elif s.vectoring == "vertical":
                pin.forwardKinematics(model, data, q_des, qd_des, qdd_ff)
                qv, qdv, qddv = self.vectoring.targets(data)
            else:
                qv, qdv, qddv = self._q_hold, np.zeros(vi.size), np.zeros(vi.size)
            q_des[vi] = qv
            qd_des[vi] = qdv
            qdd_ff[vi] = qddv
        if planning:
            self._qd_prev = qd_des
        else:
            # The IK's predictor follows the planned rates J(q_des)⁺ v, not the measured state:
            # q_des depends on the target alone, as in `dynarm plan` (and the precomputed targets
            # of the closed loop, planning/targets.py).
            qd_plan, scratch = self._qd_plan, np.empty(3)
            if not pinv_velocity(
                ik.jacobian_ee_world, sk, s.ik.damping, ref.vel_world, qd_plan, pinv, y, scratch
            ):
                qd_plan[sk] = _lstsq_velocity(ik.jacobian_ee_world[:3, sk], s.ik.damping, ref)
            self._qd_prev = qd_plan.copy()
        self._t_prev = t
        self._q_prev = q_des
        if planning:
            q_act, qd_act = q_des, qd_des
            qdd_des = qdd_ff.copy()
        else:
            qdd_des = eq7_acceleration(qdd_ff, s.kp, s.kd, q_des, q_act, qd_des, qd_act)
        return JointReference(
            t=t,
            q_des=q_des,
            qd_des=qd_des,
            qdd_ff=qdd_ff,
            qdd_des=qdd_des,
            q=q_act,
            qd=qd_act,
            ik_iterations=ik.iterations,
            ik_error=ik.error,
            ee_pos_des_world=ik.ee_pos_world,
            ee_vel_world=ee_vel,
        )
