"""The flight controller's task accelerations in compiled calls (issue 15, "Speed").

:func:`base_pd_into` is :func:`~dynarm_cli.control.flight_tasks.base_acceleration_target`
(the base-pose PD with the integral term) written out: ~15 small numpy calls and Pinocchio's
``log3`` (~1–3 µs each) in one call. :func:`joint_targets_into` is the joint task of
:class:`~dynarm_cli.control.flight_controller.FlightController`: the skeleton PD with
feed-forward and the gimbal servo, in the same floating-point operations as the numpy code.
``tests/test_flight_task_kernels.py`` checks both against the numpy/Pinocchio references.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Above this rotation angle [rad] (near π) :func:`base_pd_into` declines (returns ``False``):
#: the rotation vector of R − Rᵀ loses its precision there and the caller takes Pinocchio's log3.
NEAR_PI = np.pi - 1e-2
#: Below this angle [rad] θ / sin θ is its series 1 + θ²/6 (error < 1e-17).
SMALL_ANGLE = 6e-6


@njit(cache=True, nogil=True)
def base_pd_into(
    pos_world: FloatArray,
    rot_world: FloatArray,
    v_base: FloatArray,
    target_pos: FloatArray,
    target_rot: FloatArray,
    target_lin_vel: FloatArray,
    target_ang_vel: FloatArray,
    target_lin_acc: FloatArray,
    target_ang_acc: FloatArray,
    gains: FloatArray,
    integral_world: FloatArray,
    out: FloatArray,
) -> bool:
    """Desired free-flyer acceleration [v̇_B; ω̇_B] (6,), base frame, into ``out``.

    Args:
        pos_world: base position [m]; rot_world: R_WB; v_base: [v_B; ω_B] (6,) [m/s, rad/s].
        target_*: the held base motion, world frame (:class:`~dynarm_cli.control.flight_tasks.BaseTarget`).
        gains: [kp_pos, kd_pos, kp_rot, kd_rot] [1/s², 1/s].
        integral_world: the integral term (6,), world frame [m/s², rad/s²] (zeros: the PD).

    Returns ``False`` (``out`` unspecified) when the attitude error is within 1e-2 rad of π.
    """
    R = rot_world
    # E = R_WBᵀ R_target; its rotation vector r = log3(E)
    E = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            E[i, j] = (
                R[0, i] * target_rot[0, j]
                + R[1, i] * target_rot[1, j]
                + (R[2, i] * target_rot[2, j])
            )
    cos_angle = 0.5 * (E[0, 0] + E[1, 1] + E[2, 2] - 1.0)
    cos_angle = min(max(cos_angle, -1.0), 1.0)
    angle = np.arccos(cos_angle)
    if angle > NEAR_PI:
        return False
    half_ratio = 0.5 * (angle / np.sin(angle) if angle > SMALL_ANGLE else 1.0 + angle * angle / 6.0)
    r0 = half_ratio * (E[2, 1] - E[1, 2])
    r1 = half_ratio * (E[0, 2] - E[2, 0])
    r2 = half_ratio * (E[1, 0] - E[0, 1])
    kp_pos, kd_pos, kp_rot, kd_rot = gains[0], gains[1], gains[2], gains[3]
    p_ddot = np.empty(3)
    w_dot = np.empty(3)
    for i in range(3):
        p_dot_i = R[i, 0] * v_base[0] + R[i, 1] * v_base[1] + R[i, 2] * v_base[2]
        w_world_i = R[i, 0] * v_base[3] + R[i, 1] * v_base[4] + R[i, 2] * v_base[5]
        rot_err_i = R[i, 0] * r0 + R[i, 1] * r1 + R[i, 2] * r2
        p_ddot[i] = (
            target_lin_acc[i]
            + kp_pos * (target_pos[i] - pos_world[i])
            + kd_pos * (target_lin_vel[i] - p_dot_i)
        ) + integral_world[i]
        w_dot[i] = (
            target_ang_acc[i] + kp_rot * rot_err_i + kd_rot * (target_ang_vel[i] - w_world_i)
        ) + integral_world[3 + i]
    vx, vy, vz = v_base[0], v_base[1], v_base[2]
    wx, wy, wz = v_base[3], v_base[4], v_base[5]
    cross = (wy * vz - wz * vy, wz * vx - wx * vz, wx * vy - wy * vx)
    for i in range(3):
        out[i] = R[0, i] * p_ddot[0] + R[1, i] * p_ddot[1] + R[2, i] * p_ddot[2] - cross[i]
        out[3 + i] = R[0, i] * w_dot[0] + R[1, i] * w_dot[1] + R[2, i] * w_dot[2]
    return True


@njit(cache=True, nogil=True)
def joint_targets_into(
    q_joints: FloatArray,
    qd_joints: FloatArray,
    q_ref: FloatArray,
    qd_ref: FloatArray,
    qdd_ref: FloatArray,
    skeleton: IntArray,
    gimbal: IntArray,
    gimbal_command: FloatArray,
    gains: FloatArray,
    out: FloatArray,
) -> None:
    """Task accelerations of every joint [rad/s²] into ``out`` (n,).

    Skeleton joints: q̈_ref + kp (q_ref − q) + kd (q̇_ref − q̇); gimbal joints (``gimbal[k]``):
    gkp (gimbal_command[k] − q) − gkd q̇. ``gains``: [kp, kd, gkp, gkd] [1/s², 1/s].
    """
    kp, kd, gkp, gkd = gains[0], gains[1], gains[2], gains[3]
    for j in skeleton:
        out[j] = qdd_ref[j] + kp * (q_ref[j] - q_joints[j]) + kd * (qd_ref[j] - qd_joints[j])
    for k in range(gimbal.shape[0]):
        j = gimbal[k]
        out[j] = gkp * (gimbal_command[k] - q_joints[j]) - gkd * qd_joints[j]


@njit(cache=True, nogil=True)
def along_axes_into(vectors: FloatArray, axes: FloatArray, out: FloatArray) -> None:
    """out[i] = vectors[i]·axes[i] (rows of (Nr, 3)) [N for thrust vectors on unit axes].

    The products are summed as (x + z) + y, the order of numpy's ``einsum("ij,ij->i")`` on this
    machine, so the flight log stays bit for bit the same as with einsum.
    """
    for i in range(vectors.shape[0]):
        x = vectors[i, 0] * axes[i, 0]
        y = vectors[i, 1] * axes[i, 1]
        z = vectors[i, 2] * axes[i, 2]
        out[i] = (x + z) + y
