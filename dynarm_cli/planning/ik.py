"""Position inverse kinematics of the end effector over the skeleton joints (paper Sec. IV-A-1).

Damped least squares (minimum-norm Newton steps, so a warm-started solve follows the same null-space
path as integrating q̇ = J⁺v), joint-limit aware: when the plain step would leave the joint limits,
the step is the bounded damped least-squares solution (scipy ``lsq_linear``) inside the limits and
the ``max_step`` trust region. Thrust-vectoring joints are untouched.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray
from scipy.optimize import lsq_linear

from dynarm_cli.errors import UnreachableTargetError
from dynarm_cli.model.dynamics import as_6xn
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.planning.kernels import (
    AT_LIMIT_TOL,
    CONVERGED,
    CONVERGED_AT_LIMIT,
    STEPPED,
    dls_step,
)

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class IKSettings:
    """IK tuning: iteration cap, position tolerance [m], damping [m²], max joint step [rad]."""

    max_iterations: int = 100
    tolerance: float = 1e-9
    damping: float = 1e-8
    max_step: float = 0.2


@dataclass(slots=True)  # per-cycle object: not frozen, which costs ~0.3 µs per field
class IKResult:
    """Converged configuration and diagnostics."""

    q: FloatArray  # full configuration [rad] (vectoring joints as given)
    error: float  # final ‖p_target − p(q)‖ [m]
    iterations: int
    at_limit: tuple[str, ...]  # skeleton joints clamped at a position limit
    jacobian_ee_world: (
        FloatArray  # (6, Nq) end-effector Jacobian at ``q``, rows [v; ω], world-aligned
    )
    ee_pos_world: FloatArray  # (3,) end-effector position at ``q`` [m]


class PositionIK:
    """Reusable IK solver; owns its Pinocchio data so the hot loop allocates little."""

    def __init__(self, robot: RobotModel, settings: IKSettings) -> None:
        self.robot = robot
        self.settings = settings
        self.data = robot.model.createData()
        self._lo = robot.q_lower[robot.skeleton_idx]
        self._hi = robot.q_upper[robot.skeleton_idx]
        self._eye_n = np.eye(robot.skeleton_idx.size)

    def ee_position(self, q: FloatArray) -> FloatArray:
        """End-effector position in the world frame [m]."""
        pin.forwardKinematics(self.robot.model, self.data, q)
        return np.array(
            pin.updateFramePlacement(
                self.robot.model, self.data, self.robot.ee_frame_id
            ).translation
        )

    def solve(
        self,
        target_world: FloatArray,
        q_seed: FloatArray,
        t: float = 0.0,
        max_iterations: int | None = None,
        seed_is_scratch: bool = False,
    ) -> IKResult:
        """Configuration whose end effector is at ``target_world`` [m], starting from ``q_seed``.

        ``seed_is_scratch``: ``q_seed`` is a fresh array the IK may overwrite (and return), which
        saves a copy. Raises :class:`UnreachableTargetError` when the tolerance is not met.
        """
        r, s = self.robot, self.settings
        model, data, fid = r.model, self.data, r.ee_frame_id
        sk = r.skeleton_idx
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        q = q_seed if seed_is_scratch else q_seed.copy()
        n_iter = s.max_iterations if max_iterations is None else max_iterations
        tol2 = s.tolerance * s.tolerance
        err2 = np.inf
        for it in range(n_iter + 1):
            # One call: forward kinematics and the Jacobian at q (6×Nq, rows [v; ω]).
            J6 = as_6xn(pin.computeFrameJacobian(model, data, q, fid, lwa))
            p = pin.updateFramePlacement(model, data, fid).translation
            # Checks convergence first; a step taken after the last allowed iteration is unused.
            code, err2 = dls_step(
                J6, target_world, p, q, sk, self._lo, self._hi, s.damping, s.max_step, tol2
            )
            if code == CONVERGED:
                return IKResult(q, math.sqrt(err2), it, (), J6, p)
            if code == CONVERGED_AT_LIMIT:
                return IKResult(q, math.sqrt(err2), it, self._at_limit(q), J6, p)
            if it == n_iter:
                break
            if code != STEPPED:  # the plain step leaves the limits, or J Jᵀ + δI is singular
                self._bounded_step(J6[:3, sk], target_world - p, q)
        err = math.sqrt(err2)
        raise UnreachableTargetError(
            f"t={t:.4f} s: end-effector target [{', '.join(f'{v:.4g}' for v in target_world)}] m "
            f"not reached by IK (residual {err:.3g} m > tolerance {s.tolerance:g} m after "
            f"{n_iter} iterations); check the task against the workspace and joint limits, or "
            "the planner.initial_posture seed"
        )

    def _bounded_step(self, J: FloatArray, e: FloatArray, q: FloatArray) -> None:
        """Bounded damped least squares (scipy ``lsq_linear``): the step stays inside the joint
        limits and the ``max_step`` trust region; updates ``q`` in place."""
        s, sk = self.settings, self.robot.skeleton_idx
        lo = np.maximum(self._lo - q[sk], -s.max_step)
        hi = np.minimum(self._hi - q[sk], s.max_step)
        A_ls = np.vstack([J, np.sqrt(max(s.damping, 1e-12)) * self._eye_n])
        b_ls = np.concatenate([e, np.zeros(sk.size)])
        dq = lsq_linear(A_ls, b_ls, bounds=(np.minimum(lo, 0.0), np.maximum(hi, 0.0))).x
        q[sk] = np.clip(q[sk] + dq, self._lo, self._hi)

    def _at_limit(self, q: FloatArray) -> tuple[str, ...]:
        qs = q[self.robot.skeleton_idx]
        hit = (qs <= self._lo + AT_LIMIT_TOL) | (qs >= self._hi - AT_LIMIT_TOL)
        if not hit.any():
            return ()
        return tuple(n for n, h in zip(self.robot.skeleton_joints, hit, strict=True) if h)
