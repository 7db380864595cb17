"""Task accelerations of the flight ID: PD on the base pose and on the end-effector position.

The base task of :class:`~dynarm_cli.control.flight_qp.FlightID` is q̈'s base block, Pinocchio's
free-flyer acceleration [v̇_B; ω̇_B] in the base frame. It is not the classical acceleration: with
v_B = R_WBᵀ ṗ_W, ω_B = R_WBᵀ ω_W,

    p̈_W = R_WB (v̇_B + ω_B × v_B),      ω̇_W = R_WB ω̇_B,

so a desired world-frame (p̈, ω̇) maps to v̇_B = R_WBᵀ p̈ − ω_B × v_B, ω̇_B = R_WBᵀ ω̇.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class BaseTarget:
    """Desired base motion, all in the world frame.

    Attributes:
        pos_world: position [m]; rot_world: R_WB (3, 3).
        lin_vel_world: ṗ [m/s]; ang_vel_world: ω [rad/s].
        lin_acc_world: p̈ feed-forward [m/s²]; ang_acc_world: ω̇ feed-forward [rad/s²].
    """

    pos_world: FloatArray
    rot_world: FloatArray
    lin_vel_world: FloatArray
    ang_vel_world: FloatArray
    lin_acc_world: FloatArray
    ang_acc_world: FloatArray

    @classmethod
    def hold(cls, pos_world: FloatArray, rot_world: FloatArray) -> BaseTarget:
        """Hold a pose: zero velocity and acceleration."""
        z = np.zeros(3)
        return cls(np.asarray(pos_world, float), np.asarray(rot_world, float), z, z, z, z)


@dataclass(frozen=True)
class PoseGains:
    """PD gains: position [1/s²], [1/s]; orientation [1/s²], [1/s]."""

    kp_pos: float = 25.0
    kd_pos: float = 10.0
    kp_rot: float = 25.0
    kd_rot: float = 10.0


def base_acceleration_target(
    pos_world: FloatArray,
    rot_world: FloatArray,
    v_base: FloatArray,
    target: BaseTarget,
    gains: PoseGains,
) -> FloatArray:
    """Desired free-flyer acceleration [v̇_B; ω̇_B] (6,) in the base frame from a PD on the pose.

    Args:
        pos_world: current base position [m]; rot_world: current R_WB.
        v_base: current base twist [v_B; ω_B] (6,) in the base frame [m/s, rad/s].
        target: desired base motion; gains: PD gains.

    The orientation error is the world-frame rotation vector R_WB log(R_WBᵀ R_target).
    """
    R = np.asarray(rot_world, dtype=float)
    v_b, w_b = np.asarray(v_base[:3], float), np.asarray(v_base[3:6], float)
    p_dot, w_world = R @ v_b, R @ w_b
    p_ddot = (
        target.lin_acc_world
        + gains.kp_pos * (target.pos_world - pos_world)
        + gains.kd_pos * (target.lin_vel_world - p_dot)
    )
    rot_err_world = R @ pin.log3(R.T @ target.rot_world)
    w_dot = (
        target.ang_acc_world
        + gains.kp_rot * rot_err_world
        + gains.kd_rot * (target.ang_vel_world - w_world)
    )
    # ω_B × v_B written out: np.cross costs ~20 µs on 3-vectors (its axis handling), this ~1 µs
    cross = np.array(
        [
            w_b[1] * v_b[2] - w_b[2] * v_b[1],
            w_b[2] * v_b[0] - w_b[0] * v_b[2],
            w_b[0] * v_b[1] - w_b[1] * v_b[0],
        ]
    )
    return np.concatenate([R.T @ p_ddot - cross, R.T @ w_dot])


def ee_acceleration_target(
    pos_world: FloatArray,
    vel_world: FloatArray,
    pos_target: FloatArray,
    vel_target: FloatArray,
    acc_target: FloatArray,
    kp: float,
    kd: float,
) -> FloatArray:
    """Desired end-effector acceleration (3,) [m/s²], world frame: a + Kp e + Kd ė."""
    return (
        np.asarray(acc_target, float)
        + kp * (np.asarray(pos_target, float) - pos_world)
        + kd * (np.asarray(vel_target, float) - vel_world)
    )
