"""The independent check of every design answer: a re-plan, then the paper's ID QP at the answer.

An answer of :mod:`~dynarm_cli.design.sizing` is a set of limits (joint torque bounds, thrust
bounds). It is checked by planning the scenario again (:func:`~dynarm_cli.design.motion.plan_motion`,
a fresh planner) and solving the scenario's own torque-thrust ID QP (eqs. 3-6, its weights and
backend, ``least_violation`` so that no step stops the check) at every step with those limits
widened by :data:`VERIFY_MARGIN`: a step the QP cannot solve within them is *flagged*. The QP is
a different algorithm from the design LPs (a weighted least-squares choice of (τ, λ), not a
min-max), so a wrong LP optimum shows as flagged steps or a limit ratio above 1.

The planner is deterministic: the re-plan reproduces the states of the first plan (what is
independent is the feasibility test, not the motion).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.control.id_qp import TorqueThrustID
from dynarm_cli.control.id_result import IDLimits
from dynarm_cli.design.motion import PlannedMotion
from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import id_weights
from dynarm_cli.scenario import Scenario

FloatArray = NDArray[np.float64]

__all__ = ["VERIFY_MARGIN", "LimitCheck", "check_limits", "check_plan_records"]

#: Relative widening of the answer's limits for the check (the LP optimum lies on its limits,
#: within HiGHS's tolerance of 1e-7) [-], plus 1e-9 N·m / N absolute.
VERIFY_MARGIN = 1e-6


#: A value within this of a zero limit counts as at it (the ID QP's tolerance) [N·m] or [N].
ZERO_LIMIT_TOL = 1e-6


def _ratio(value: FloatArray, limit: FloatArray) -> FloatArray:
    """max over steps of |value| / the widened ``limit`` per column; for a zero limit 0 when the
    value stays within :data:`ZERO_LIMIT_TOL`, else inf; 0 for an unbounded (inf) limit."""
    peak = np.abs(value).max(axis=0) if value.size else np.zeros(limit.shape)
    bound = widened(limit)
    out = np.zeros(limit.shape)
    pos = np.isfinite(limit) & (limit > 0)
    out[pos] = peak[pos] / bound[pos]
    zero = np.isfinite(limit) & (limit <= 0)
    out[zero] = np.where(peak[zero] <= ZERO_LIMIT_TOL, 0.0, np.inf)
    return out


def widened(limit: FloatArray) -> FloatArray:
    """A bound widened by :data:`VERIFY_MARGIN` (relative) and 1e-9 (absolute); inf stays."""
    return np.where(np.isfinite(limit), limit * (1.0 + VERIFY_MARGIN) + 1e-9, np.inf)


@dataclass(frozen=True)
class LimitCheck:
    """A re-plan's ID at a set of limits.

    Attributes:
        steps: control steps checked.
        flagged_steps: steps the ID could not solve within the limits (must be 0 for a
            feasible answer).
        first_flagged_time: the first such step's instant [s], or None.
        max_residual: largest ‖rnea − τ − Bλ‖∞ over the steps [N·m].
        torque_limit: the joint torque bound checked, per joint [N·m] (inf: not bounded).
        torque_ratio: max over steps of |τ_j| / the widened bound per joint [-] (≤ 1 within
            the limits; about 1 where the answer is tight).
        thrust_max: the upper thrust bound checked, per rotor [N].
        thrust_ratio: max over steps of λ_i / the widened bound per rotor [-].
    """

    steps: int
    flagged_steps: int
    first_flagged_time: float | None
    max_residual: float
    torque_limit: dict[str, float]
    torque_ratio: dict[str, float]
    thrust_max: dict[str, float]
    thrust_ratio: dict[str, float]

    @property
    def ok(self) -> bool:
        """No step flagged."""
        return self.flagged_steps == 0

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping (inf written as null)."""

        def fin(d: dict[str, float]) -> dict[str, float | None]:
            return {k: (v if np.isfinite(v) else None) for k, v in d.items()}

        return {
            "steps": self.steps,
            "flagged_steps": self.flagged_steps,
            "first_flagged_time": self.first_flagged_time,
            "max_residual": self.max_residual,
            "torque_limit": fin(self.torque_limit),
            "torque_ratio": fin(self.torque_ratio),
            "thrust_max": fin(self.thrust_max),
            "thrust_ratio": fin(self.thrust_ratio),
        }


def _check(
    robot: RobotModel,
    times: FloatArray,
    flagged: NDArray[np.bool_],
    residual: FloatArray,
    tau: FloatArray,
    thrust: FloatArray,
    tau_limit: FloatArray,
    thrust_max: FloatArray,
) -> LimitCheck:
    first = float(times[np.argmax(flagged)]) if flagged.any() else None
    return LimitCheck(
        steps=int(times.size),
        flagged_steps=int(flagged.sum()),
        first_flagged_time=first,
        max_residual=float(residual.max()) if residual.size else 0.0,
        torque_limit=dict(zip(robot.joint_names, map(float, tau_limit), strict=True)),
        torque_ratio=dict(zip(robot.joint_names, map(float, _ratio(tau, tau_limit)), strict=True)),
        thrust_max=dict(zip(robot.rotor_names, map(float, thrust_max), strict=True)),
        thrust_ratio=dict(
            zip(robot.rotor_names, map(float, _ratio(thrust, thrust_max)), strict=True)
        ),
    )


def check_limits(
    s: Scenario,
    robot: RobotModel,
    motion: PlannedMotion,
    tau_limit: FloatArray,
    thrust_min: FloatArray,
    thrust_max: FloatArray,
) -> LimitCheck:
    """Solve the scenario's ID QP at every step of ``motion`` (a re-plan) within ±``tau_limit``
    [N·m] (inf: unbounded) and [``thrust_min``, ``thrust_max``] [N], widened by
    :data:`VERIFY_MARGIN`."""
    hi_tau = np.where(np.isfinite(tau_limit), widened(tau_limit), 1e9)
    hi_thrust = np.where(np.isfinite(thrust_max), widened(thrust_max), 1e9)
    ident = TorqueThrustID(
        robot,
        id_weights(s, robot),
        IDLimits(-hi_tau, hi_tau, thrust_min.astype(float), hi_thrust),
        form=s.id.form,
        solver=s.id.solver,
        options=dict(s.id.solver_options),
        on_infeasible="least_violation",
    )
    batch = ident.solve_batch(motion.rnea, motion.thrust_map, motion.times)
    return _check(
        robot,
        motion.times,
        batch.flagged,
        batch.residual,
        batch.tau,
        batch.thrust,
        tau_limit,
        thrust_max,
    )


def check_fixed_thrust(
    robot: RobotModel,
    motion: PlannedMotion,
    thrust: FloatArray,
    tau_limit: FloatArray,
) -> LimitCheck:
    """A fixed thrust schedule ``thrust`` [N] (N, Nr) on ``motion``: τ = rnea − Bλ against
    ±``tau_limit`` [N·m] widened by :data:`VERIFY_MARGIN`; flagged = steps outside."""
    tau = motion.rnea - np.einsum("kjr,kr->kj", motion.thrust_map, thrust)
    bound = widened(tau_limit)
    flagged = np.any(np.abs(tau) > bound, axis=1)
    residual = np.zeros(motion.steps)
    return _check(robot, motion.times, flagged, residual, tau, thrust, tau_limit, robot.thrust_max)


def check_plan_records(
    robot: RobotModel, records: list[StepRecord], tau_limit: FloatArray, thrust_max: FloatArray
) -> LimitCheck:
    """The check of a plan run itself (its own ID at its own limits): the flagged steps, residual
    and limit ratios of the records ``dynarm plan`` would log."""
    return _check(
        robot,
        np.array([r.t for r in records]),
        np.array([r.flagged for r in records], dtype=bool),
        np.array([r.residual for r in records]),
        np.array([r.tau for r in records]),
        np.array([r.thrust for r in records]),
        tau_limit,
        thrust_max,
    )
