"""Configuration-dependent dynamics terms of eq. (2)/(4).

    M(q) q̈ + C(q, q̇) q̇ + g(q) = τ + B(q) λ,   B(q) = [J_1ᵀ w_1, …, J_Nrᵀ w_Nr],  w_i = [b3; σ_i b3]

with J_i the 6×Nq Jacobian of rotor frame i expressed in that rotor frame (Pinocchio ``LOCAL``:
rows [v; ω]), so the column of rotor i is ``J_i[2] + σ_i J_i[5]``. The right-hand side RNEA torque
``M q̈ + C q̇ + g`` comes from Pinocchio's recursive Newton-Euler algorithm.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.model.kernels import thrust_map_from_jacobians
from dynarm_cli.model.robot import RobotModel

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DynamicsTerms:
    """Dynamics terms at one (q, q̇, q̈); read-only."""

    rnea: FloatArray  # M q̈ + C q̇ + g [N·m], (Nq,)
    thrust_map: FloatArray  # B(q) [N·m/N], (Nq, Nr)


def as_6xn(jacobian: np.ndarray) -> np.ndarray:
    """A Pinocchio Jacobian (or ``data.J`` / ``data.dJ``) as 6×Nv: a single-DoF model's come
    back as a (6,) vector, which the compiled kernels cannot take."""
    return jacobian.reshape(6, 1) if jacobian.ndim == 1 else jacobian


def thrust_map(robot: RobotModel, data: pin.Data) -> FloatArray:
    """B(q) (Nq, Nr) from the joint Jacobians already in ``data`` (after ``computeJointJacobians``).

    Column i is the generalized force produced by 1 N of thrust of rotor i together with its
    counter-torque σ_i [N·m] about the rotor's +z axis: ``J_i[2] + σ_i J_i[5]`` with J_i the
    rotor frame's Jacobian in that frame. One Pinocchio call per rotor, then one compiled loop.
    """
    model, local = robot.model, pin.ReferenceFrame.LOCAL
    jacobians = tuple(
        [pin.getFrameJacobian(model, data, fid, local) for fid in robot.rotor_frame_ids]
    )
    if robot.nq == 1:  # Pinocchio returns (6,) for a single-DoF model
        jacobians = tuple(as_6xn(J) for J in jacobians)
    return thrust_map_from_jacobians(jacobians, robot.sigma)


def compute_dynamics_terms(
    robot: RobotModel,
    data: pin.Data,
    q: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
) -> DynamicsTerms:
    """RNEA torque and B(q) at one state, with a single kinematics pass for all rotor Jacobians."""
    rnea = pin.rnea(robot.model, data, q, qd, qdd)  # a new array on every call
    pin.computeJointJacobians(robot.model, data, q)
    return DynamicsTerms(rnea=rnea, thrust_map=thrust_map(robot, data))


def rnea_batch(robot: RobotModel, q: FloatArray, qd: FloatArray, qdd: FloatArray) -> FloatArray:
    """M q̈ + C q̇ + g [N·m] of N states at once, (N, Nq); inputs (N, Nq) [rad], [rad/s], [rad/s²].

    Pinocchio's ``rneaInParallel`` on one thread (sweeps already run one process per core); the
    same algorithm as :func:`compute_dynamics_terms`, bit for bit, without N Python calls.
    """
    pool = pin.ModelPool(robot.model, 1)
    tau = pin.rneaInParallel(1, pool, q.T, qd.T, qdd.T)
    # (Nq, N); a single-DoF model's comes back as (N,)
    return np.ascontiguousarray(np.asarray(tau, dtype=float).reshape(robot.model.nv, len(q)).T)


def thrust_map_at(robot: RobotModel, data: pin.Data, q: FloatArray) -> FloatArray:
    """B(q) (Nq, Nr) at configuration ``q`` [rad] (one kinematics pass, then :func:`thrust_map`)."""
    pin.computeJointJacobians(robot.model, data, q)
    return thrust_map(robot, data)
