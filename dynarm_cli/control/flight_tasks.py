"""Task accelerations of the flight ID: PID on the base pose and PD on the end-effector position.

The base task of :class:`~dynarm_cli.control.flight_qp.FlightID` is q̈'s base block, Pinocchio's
free-flyer acceleration [v̇_B; ω̇_B] in the base frame. It is not the classical acceleration: with
v_B = R_WBᵀ ṗ_W, ω_B = R_WBᵀ ω_W,

    p̈_W = R_WB (v̇_B + ω_B × v_B),      ω̇_W = R_WB ω̇_B,

so a desired world-frame (p̈, ω̇) maps to v̇_B = R_WBᵀ p̈ − ω_B × v_B, ω̇_B = R_WBᵀ ω̇.

The base task's integral action (:class:`BaseIntegrator`, ``flight.base_ki``) is closed-loop
only: a plan is the nominal model, which has no steady error for an integrator to remove.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.control.flight_task_kernels import base_pd_into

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

    @cached_property
    def kernel_arrays(
        self,
    ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """(position, R, ṗ, ω, p̈, ω̇) as float arrays, converted once (the compiled PD's inputs;
        a BaseTarget is frozen, so they never go stale)."""
        return (
            np.asarray(self.pos_world, dtype=float), np.asarray(self.rot_world, dtype=float),
            np.asarray(self.lin_vel_world, dtype=float),
            np.asarray(self.ang_vel_world, dtype=float),
            np.asarray(self.lin_acc_world, dtype=float),
            np.asarray(self.ang_acc_world, dtype=float),
        )  # fmt: skip

    @classmethod
    def hold(cls, pos_world: FloatArray, rot_world: FloatArray) -> BaseTarget:
        """Hold a pose: zero velocity and acceleration."""
        z = np.zeros(3)
        return cls(np.asarray(pos_world, float), np.asarray(rot_world, float), z, z, z, z)


@dataclass(frozen=True)
class PoseGains:
    """PID gains of the base pose.

    Attributes:
        kp_pos, kd_pos: position PD [1/s²], [1/s]; kp_rot, kd_rot: orientation PD [1/s²], [1/s].
        ki_pos, ki_rot: integral gains [1/s³] (0: no integral action, the PD alone).
        integral_limit: anti-windup bound on each component of the integral term ki ∫e
            [m/s² for the position rows, rad/s² for the orientation rows].
    """

    kp_pos: float = 25.0
    kd_pos: float = 10.0
    kp_rot: float = 25.0
    kd_rot: float = 10.0
    ki_pos: float = 0.0
    ki_rot: float = 0.0
    integral_limit: float = 2.0

    @cached_property
    def pd_array(self) -> FloatArray:
        """[kp_pos, kd_pos, kp_rot, kd_rot] (the compiled PD's gains)."""
        return np.array([self.kp_pos, self.kd_pos, self.kp_rot, self.kd_rot], dtype=float)


def base_pose_error(pos_world: FloatArray, rot_world: FloatArray, target: BaseTarget) -> FloatArray:
    """Base pose error (6,), world frame: [p_target − p [m]; R_WB log(R_WBᵀ R_target) [rad]]."""
    R = np.asarray(rot_world, dtype=float)
    return np.concatenate(
        [target.pos_world - np.asarray(pos_world, float), R @ pin.log3(R.T @ target.rot_world)]
    )


class BaseIntegrator:
    """Integral of the base pose error with a clamp (anti-windup), reset at the start of a run.

    Each :meth:`update` advances the state by one control period: z ← clip(z + e Δt, ±z_max) with
    z_max = ``integral_limit`` / ki per row, so that every component of the integral term ki z
    stays within ±``integral_limit``. A row whose ki is 0 does not integrate.

    Args:
        gains: ``ki_pos``, ``ki_rot`` [1/s³] and ``integral_limit`` [m/s², rad/s²].
        period: control period Δt [s].
    """

    def __init__(self, gains: PoseGains, period: float) -> None:
        if not period > 0.0:
            raise ValueError(f"control period {period!r} s (allowed: > 0)")
        if gains.ki_pos < 0.0 or gains.ki_rot < 0.0 or not gains.integral_limit > 0.0:
            raise ValueError(
                f"ki_pos {gains.ki_pos!r}, ki_rot {gains.ki_rot!r} (allowed: >= 0), "
                f"integral_limit {gains.integral_limit!r} (allowed: > 0)"
            )
        self.period = float(period)
        self.ki = np.repeat([gains.ki_pos, gains.ki_rot], 3).astype(float)
        active = self.ki > 0.0
        self._bound = np.where(active, gains.integral_limit / np.where(active, self.ki, 1.0), 0.0)
        self.state = np.zeros(6)  # ∫e dt [m·s; rad·s], world frame

    @property
    def active(self) -> bool:
        """True when any row integrates (ki > 0)."""
        return bool(np.any(self.ki > 0.0))

    def reset(self) -> None:
        """Zero the integral (start of a run)."""
        self.state = np.zeros(6)

    def update(self, error_world: FloatArray) -> FloatArray:
        """Integrate one period of ``error_world`` (6,) (:func:`base_pose_error`); the clamped
        integral term ki z (6,), world frame [m/s²; rad/s²]."""
        self.state = np.clip(
            self.state + np.asarray(error_world, float) * self.period, -self._bound, self._bound
        )
        return self.ki * self.state


_NO_INTEGRAL = np.zeros(6)


def base_acceleration_target(
    pos_world: FloatArray,
    rot_world: FloatArray,
    v_base: FloatArray,
    target: BaseTarget,
    gains: PoseGains,
    integral_world: FloatArray | None = None,
) -> FloatArray:
    """Desired free-flyer acceleration [v̇_B; ω̇_B] (6,) in the base frame from a PD on the pose,
    plus the integral term when given (arguments: :func:`base_acceleration_target_reference`).

    One compiled call (:func:`~dynarm_cli.control.flight_task_kernels.base_pd_into`); an
    attitude error within 1e-2 rad of π takes the numpy/Pinocchio reference.
    """
    out = np.empty(6)
    done = base_pd_into(
        np.asarray(pos_world, dtype=float),
        np.asarray(rot_world, dtype=float),
        np.asarray(v_base, dtype=float),
        *target.kernel_arrays,
        gains.pd_array,
        _NO_INTEGRAL if integral_world is None else np.asarray(integral_world, dtype=float),
        out,
    )
    if done:
        return out
    return base_acceleration_target_reference(
        pos_world, rot_world, v_base, target, gains, integral_world
    )


def base_acceleration_target_reference(
    pos_world: FloatArray,
    rot_world: FloatArray,
    v_base: FloatArray,
    target: BaseTarget,
    gains: PoseGains,
    integral_world: FloatArray | None = None,
) -> FloatArray:
    """Desired free-flyer acceleration [v̇_B; ω̇_B] (6,) in the base frame from a PD on the pose,
    plus the integral term when given (numpy and Pinocchio: the reference of the compiled path).

    Args:
        pos_world: current base position [m]; rot_world: current R_WB.
        v_base: current base twist [v_B; ω_B] (6,) in the base frame [m/s, rad/s].
        target: desired base motion; gains: PD gains.
        integral_world: the integral term [p̈_I; ω̇_I] (6,), world frame [m/s², rad/s²]
            (:meth:`BaseIntegrator.update`); None: the PD alone.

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
    if integral_world is not None:
        p_ddot = p_ddot + integral_world[:3]
        w_dot = w_dot + integral_world[3:6]
    # ω_B × v_B written out: np.cross costs ~20 µs on 3-vectors (its axis handling), this ~1 µs
    cross = np.array(
        [
            w_b[1] * v_b[2] - w_b[2] * v_b[1],
            w_b[2] * v_b[0] - w_b[0] * v_b[2],
            w_b[0] * v_b[1] - w_b[1] * v_b[0],
        ]
    )
    return np.concatenate([R.T @ p_ddot - cross, R.T @ w_dot])


def base_pid_target(
    pos_world: FloatArray,
    rot_world: FloatArray,
    v_base: FloatArray,
    target: BaseTarget,
    gains: PoseGains,
    integrator: BaseIntegrator | None,
) -> FloatArray:
    """:func:`base_acceleration_target` with the integral of ``integrator`` advanced one period
    (the PD alone, bit for bit, when ``integrator`` is None or integrates no row)."""
    if integrator is None or not integrator.active:
        return base_acceleration_target(pos_world, rot_world, v_base, target, gains)
    integral = integrator.update(base_pose_error(pos_world, rot_world, target))
    return base_acceleration_target(pos_world, rot_world, v_base, target, gains, integral)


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
