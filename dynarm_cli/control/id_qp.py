"""Torque-thrust integrated inverse dynamics (paper Sec. III-C, eqs. 3-6).

    minimise   τᵀ W1 τ + λᵀ W2 λ                                   (3)
    subject to M q̈ + C q̇ + g = τ + B(q) λ                          (4)
               τ_min ≤ τ ≤ τ_max,   λ_min ≤ λ ≤ λ_max               (5), (6)

Two equivalent forms:

* ``full``: x = [τ; λ], P = 2 diag(W1, W2), equality [I  B] x = rnea, box bounds on x.
* ``reduced``: substitute τ = rnea − Bλ; x = λ, P = 2 (Bᵀ W1 B + W2), q = −2 Bᵀ W1 rnea,
  τ limits become B λ ≤ rnea − τ_min and −B λ ≤ τ_max − rnea, box bounds on λ.

Backends that stop at a tolerance (OSQP, ProxQP, Clarabel, HiGHS) get their point polished by an
active-set KKT solve (:mod:`dynarm_cli.control.polish`), which certifies the exact optimum, so all
backends agree to ~1e-12 N. The paper's strict inequalities are taken as ≤. When no (τ, λ) inside the limits satisfies (4), the
least-violation problem — (3) plus ρ‖rnea − τ − Bλ‖² with only the box limits, always feasible —
names the binding limits; the scenario decides whether that stops the run or is used and flagged.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import qpsolvers
from numpy.typing import NDArray

from dynarm_cli.control.polish import polish
from dynarm_cli.control.solvers import EXACT_SOLVERS, check_solver, solver_options
from dynarm_cli.errors import InfeasibleIDError
from dynarm_cli.model.dynamics import DynamicsTerms
from dynarm_cli.model.robot import RobotModel

FloatArray = NDArray[np.float64]
IDForm = Literal["reduced", "full"]
InfeasiblePolicy = Literal["stop", "least_violation"]

#: Penalty on the equation-of-motion residual in the least-violation problem [1/(N·m)²].
LEAST_VIOLATION_PENALTY = 1e6
#: A limit counts as active when the value is within this of it [N·m] or [N].
ACTIVE_TOL = 1e-6
#: Equality residual above which a backend's "solution" is rejected [N·m].
RESIDUAL_TOL = 1e-6


@dataclass(frozen=True)
class IDWeights:
    """Diagonals of W1 (joint torque, (Nq,)) and W2 (thrust, (Nr,)); all > 0."""

    torque: FloatArray
    thrust: FloatArray


@dataclass(frozen=True)
class IDLimits:
    """Bounds of eqs. (5)-(6): torque [N·m] (Nq,), thrust [N] (Nr,)."""

    tau_min: FloatArray
    tau_max: FloatArray
    thrust_min: FloatArray
    thrust_max: FloatArray


@dataclass(frozen=True)
class IDResult:
    """Solution of one ID QP with diagnostics."""

    tau: FloatArray  # joint torque [N·m] (Nq,)
    thrust: FloatArray  # λ [N] (Nr,)
    tau_by_thrust: FloatArray  # B λ, moment on each joint by thrust [N·m] (Nq,)
    rnea: FloatArray  # M q̈ + C q̇ + g [N·m] (Nq,)
    status: str  # "optimal"; "unverified": backend reported failure but its point passes the
    # limit and residual checks; "least_violation": limits could not all be met
    flagged: bool  # True when the limits could not all be met
    active_limits: tuple[str, ...]  # e.g. "tau.joint1_pitch:max", "thrust.thrust2:max"
    residual: float  # ‖rnea − τ − Bλ‖∞ [N·m]
    solve_time: float  # wall time of build + solve [s]
    objective: float  # τᵀW1τ + λᵀW2λ
    dual_eq: FloatArray | None  # multipliers of (4) (full form) or None
    dual_ineq: FloatArray | None  # multipliers of the torque-limit rows (reduced form) or None
    dual_box: FloatArray | None  # multipliers of the box bounds
    form: str
    solver: str


def build_id_problem(
    terms: DynamicsTerms, weights: IDWeights, limits: IDLimits, form: IDForm
) -> qpsolvers.Problem:
    """The QP of eqs. (3)-(6) in the requested form (see module docstring)."""
    B, rnea = terms.thrust_map, terms.rnea
    w1, w2 = weights.torque, weights.thrust
    if form == "full":
        nq, nr = B.shape
        P = 2.0 * np.diag(np.concatenate([w1, w2]))
        A = np.hstack([np.eye(nq), B])
        return qpsolvers.Problem(
            P,
            np.zeros(nq + nr),
            A=A,
            b=rnea.copy(),
            lb=np.concatenate([limits.tau_min, limits.thrust_min]),
            ub=np.concatenate([limits.tau_max, limits.thrust_max]),
        )
    W1B = w1[:, None] * B
    P = 2.0 * (B.T @ W1B + np.diag(w2))
    return qpsolvers.Problem(
        P,
        -2.0 * (W1B.T @ rnea),
        G=np.vstack([B, -B]),
        h=np.concatenate([rnea - limits.tau_min, limits.tau_max - rnea]),
        lb=limits.thrust_min.copy(),
        ub=limits.thrust_max.copy(),
    )


def build_least_violation_problem(
    terms: DynamicsTerms, weights: IDWeights, limits: IDLimits, penalty: float
) -> qpsolvers.Problem:
    """min (3) + penalty ‖rnea − τ − Bλ‖² over x = [τ; λ] inside the box limits only."""
    B, rnea = terms.thrust_map, terms.rnea
    nq, _ = B.shape
    A = np.hstack([np.eye(nq), B])
    P = 2.0 * (np.diag(np.concatenate([weights.torque, weights.thrust])) + penalty * A.T @ A)
    return qpsolvers.Problem(
        P,
        -2.0 * penalty * (A.T @ rnea),
        lb=np.concatenate([limits.tau_min, limits.thrust_min]),
        ub=np.concatenate([limits.tau_max, limits.thrust_max]),
    )


class TorqueThrustID:
    """The ID QP for one robot, weights and limit set; call :meth:`solve` every control cycle."""

    def __init__(
        self,
        robot: RobotModel,
        weights: IDWeights,
        limits: IDLimits,
        form: IDForm = "reduced",
        solver: str = "daqp",
        options: dict[str, Any] | None = None,
        on_infeasible: InfeasiblePolicy = "stop",
        polish_solution: bool | None = None,
    ) -> None:
        check_solver(solver)
        if weights.torque.shape != (robot.nq,) or weights.thrust.shape != (robot.nr,):
            raise ValueError("weight vectors must have Nq and Nr entries")
        self.robot = robot
        self.weights = weights
        self.limits = limits
        self.form: IDForm = form
        self.solver = solver
        self.options = solver_options(solver, options)
        self.on_infeasible: InfeasiblePolicy = on_infeasible
        #: Active-set polishing of the backend's point (default: for tolerance-based backends).
        self.polish = solver not in EXACT_SOLVERS if polish_solution is None else polish_solution
        self._labels = tuple(f"tau.{n}" for n in robot.joint_names) + tuple(
            f"thrust.{n}" for n in robot.rotor_names
        )
        self._lo = np.concatenate([limits.tau_min, limits.thrust_min])
        self._hi = np.concatenate([limits.tau_max, limits.thrust_max])

    def solve(self, terms: DynamicsTerms, t: float = 0.0) -> IDResult:
        """Joint torque and thrust realising ``terms`` (the desired motion) at time ``t`` [s].

        Raises :class:`InfeasibleIDError` when the limits cannot be met and the policy is "stop".
        """
        start = time.perf_counter()
        problem = build_id_problem(terms, self.weights, self.limits, self.form)
        sol = qpsolvers.solve_problem(problem, solver=self.solver, **self.options)
        nq = self.robot.nq
        tau = thrust = None
        status, flagged = ("optimal" if sol.found else "unverified"), False
        if sol.x is not None and sol.x.size and np.all(np.isfinite(sol.x)):
            if self.polish:
                x_polished, certified = polish(problem, sol.x)
                if certified:
                    sol.x, status = x_polished, "optimal"
            # Both forms take τ = rnea − Bλ from the solver's λ: in the full form this removes
            # the backend's equality error (up to ~1e-4 N·m for HiGHS) at a τ change of that size.
            thrust = sol.x[nq:] if self.form == "full" else sol.x
            tau = terms.rnea - terms.thrust_map @ thrust
            x = np.concatenate([tau, thrust])
            slack = 1e-6 + 1e-6 * np.abs(self._hi - self._lo)
            if np.any(x < self._lo - slack) or np.any(x > self._hi + slack):
                tau = thrust = None  # the backend's point lies outside the limits
        if tau is None or thrust is None:
            tau, thrust = self._least_violation(terms)
            status, flagged = "least_violation", True
        tau_by_thrust = terms.thrust_map @ thrust
        residual = float(np.max(np.abs(terms.rnea - tau - tau_by_thrust)))
        if not flagged and residual > RESIDUAL_TOL * max(1.0, float(np.max(np.abs(terms.rnea)))):
            tau, thrust = self._least_violation(terms)
            status, flagged = "least_violation", True
            tau_by_thrust = terms.thrust_map @ thrust
            residual = float(np.max(np.abs(terms.rnea - tau - tau_by_thrust)))
        active = self._active(np.concatenate([tau, thrust]))
        if flagged and self.on_infeasible == "stop":
            raise InfeasibleIDError(
                f"t={t:.4f} s: no joint torque and thrust within the limits realise the motion "
                f"(least-violation residual {residual:.3g} N·m; binding limits: "
                f"{', '.join(active) or 'none'}); relax id.torque_limits, the task speed or the "
                "weights, or set id.on_infeasible: least_violation"
            )
        return IDResult(
            tau=tau,
            thrust=thrust,
            tau_by_thrust=tau_by_thrust,
            rnea=terms.rnea,
            status=status,
            flagged=flagged,
            active_limits=active,
            residual=residual,
            solve_time=time.perf_counter() - start,
            objective=float(
                tau @ (self.weights.torque * tau) + thrust @ (self.weights.thrust * thrust)
            ),
            dual_eq=None if flagged else sol.y,
            dual_ineq=None if flagged else sol.z,
            dual_box=None if flagged else sol.z_box,
            form=self.form,
            solver=self.solver,
        )

    def _least_violation(self, terms: DynamicsTerms) -> tuple[FloatArray, FloatArray]:
        problem = build_least_violation_problem(
            terms, self.weights, self.limits, LEAST_VIOLATION_PENALTY
        )
        sol = qpsolvers.solve_problem(problem, solver=self.solver, **self.options)
        if not sol.found or sol.x is None:
            # A box-constrained QP always has a solution: fall back to an exact active-set solver.
            for fallback in ("daqp", "quadprog"):
                if fallback in qpsolvers.available_solvers and fallback != self.solver:
                    sol = qpsolvers.solve_problem(problem, solver=fallback)
                    break
        if sol.x is None:
            raise InfeasibleIDError(
                f"no backend solved the least-violation problem (solver {self.solver})"
            )
        x = np.clip(sol.x, self._lo, self._hi)
        nq = self.robot.nq
        return x[:nq], x[nq:]

    def _active(self, x: FloatArray) -> tuple[str, ...]:
        out = []
        for label, v, lo, hi in zip(self._labels, x, self._lo, self._hi, strict=True):
            if v >= hi - ACTIVE_TOL:
                out.append(f"{label}:max")
            elif v <= lo + ACTIVE_TOL:
                out.append(f"{label}:min")
        return tuple(out)
