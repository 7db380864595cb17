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
from typing import Any, Literal

import daqp
import numpy as np
from numpy.typing import NDArray

from dynarm_cli.control.id_result import (
    BatchIDResult,
    IDLimits,
    IDResult,
    IDWeights,
    evaluated_result,
    unconstrained_result,
)
from dynarm_cli.control.kernels import (
    INSIDE,
    pack_parameters,
    reduced_qp_data,
    reduced_qp_result,
    unconstrained_optimum,
)
from dynarm_cli.control.polish import polish
from dynarm_cli.control.qp_import import qpsolvers
from dynarm_cli.control.solvers import EXACT_SOLVERS, check_solver, solver_options
from dynarm_cli.errors import InfeasibleIDError
from dynarm_cli.model.dynamics import DynamicsTerms
from dynarm_cli.model.robot import RobotModel

__all__ = [
    "ACTIVE_TOL",
    "LEAST_VIOLATION_PENALTY",
    "BatchIDResult",
    "IDForm",
    "IDLimits",
    "IDResult",
    "IDWeights",
    "InfeasiblePolicy",
    "TorqueThrustID",
    "build_id_problem",
    "build_least_violation_problem",
]

FloatArray = NDArray[np.float64]
IDForm = Literal["reduced", "full"]
InfeasiblePolicy = Literal["stop", "least_violation"]

#: Penalty on the equation-of-motion residual in the least-violation problem [1/(N·m)²].
LEAST_VIOLATION_PENALTY = 1e6
#: A limit counts as active when the value is within this of it [N·m] or [N].
ACTIVE_TOL = 1e-6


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
        skip_qp_when_inactive: bool = True,
        direct_api: bool = True,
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
        #: Active-limit labels by the bytes of daqp's activity codes (see ``_direct_result``).
        self._active_labels: dict[bytes, tuple[str, ...]] = {}
        self._lo = np.concatenate([limits.tau_min, limits.thrust_min])
        self._hi = np.concatenate([limits.tau_max, limits.thrust_max])
        #: Return the unconstrained optimum (one Nr×Nr solve) when it meets every limit: it is
        #: then the QP's optimum too, and the QP is skipped (status "unconstrained").
        self.skip_qp_when_inactive = skip_qp_when_inactive
        #: Solve the reduced form through daqp's own API (no qpsolvers conversion per step).
        self.direct_api = direct_api and solver == "daqp" and form == "reduced"
        nq, nr = robot.nq, robot.nr
        self._nq, self._nr = nq, nr
        self._w1 = np.ascontiguousarray(weights.torque, dtype=float)
        self._kernel_params = pack_parameters(self._w1, weights.thrust, self._lo, self._hi)
        self._w_all = np.concatenate([weights.torque, weights.thrust])
        self._w2_diag: FloatArray = np.diag(weights.thrust)
        self._daqp_H = np.empty((nr, nr))
        self._daqp_f = np.empty(nr)
        self._bupper = np.empty(nr + nq)
        self._blower = np.empty(nr + nq)
        self._bupper[:nr] = limits.thrust_max
        self._blower[:nr] = limits.thrust_min
        self._sense = np.zeros(nr + nq, dtype=np.intc)

    def solve(self, terms: DynamicsTerms, t: float = 0.0) -> IDResult:
        """Joint torque and thrust realising ``terms`` (the desired motion) at time ``t`` [s].

        Raises :class:`InfeasibleIDError` when the limits cannot be met and the policy is "stop".
        """
        start = time.perf_counter()
        if self.skip_qp_when_inactive:
            fast = self._unconstrained(terms, start)
            if fast is not None:
                return fast
        if self.direct_api:
            direct = self._solve_daqp(terms)
            if direct is not None:
                return self._direct_result(terms, *direct, start)
            return self._infeasible(terms, t, start)
        problem = build_id_problem(terms, self.weights, self.limits, self.form)
        sol = qpsolvers.solve_problem(problem, solver=self.solver, **self.options)
        status = "optimal" if sol.found else "unverified"
        if sol.x is None or not sol.x.size or not np.all(np.isfinite(sol.x)):
            return self._infeasible(terms, t, start)
        if self.polish:
            x_polished, certified = polish(problem, sol.x)
            if certified:
                sol.x, status = x_polished, "optimal"
        # Both forms take τ = rnea − Bλ from the solver's λ: in the full form this removes the
        # backend's equality error (up to ~1e-4 N·m for HiGHS) at a τ change of that size.
        thrust = sol.x[self.robot.nq :] if self.form == "full" else sol.x
        tau = terms.rnea - terms.thrust_map @ thrust
        x = np.concatenate([tau, thrust])
        slack = 1e-6 + 1e-6 * np.abs(self._hi - self._lo)
        if np.any(x < self._lo - slack) or np.any(x > self._hi + slack):
            return self._infeasible(terms, t, start)  # the backend's point is outside the limits
        return self._result(terms, tau, thrust, status, start, sol.y, sol.z, sol.z_box)

    def solve_batch(
        self, rnea: FloatArray, thrust_map: FloatArray, times: FloatArray
    ) -> BatchIDResult:
        """Solve many steps known in advance (planning): ``rnea`` (N, Nq), ``thrust_map`` (N, Nq, Nr).

        The unconstrained optima of all steps come from one vectorised solve; the QP runs only at
        steps where one of them violates a limit. Row k equals :meth:`solve` at step k; the
        ``solve_time`` of an unconstrained step is the batch's amortised time per step.
        Raises :class:`InfeasibleIDError` like :meth:`solve`.
        """
        start = time.perf_counter()
        n = rnea.shape[0]
        W1B = self._w1[None, :, None] * thrust_map
        H = np.einsum("kji,kjl->kil", thrust_map, W1B) + self._w2_diag
        g = np.einsum("kji,kj->ki", W1B, rnea)
        thrust = np.linalg.solve(H, g[..., None])[..., 0]
        tau_by_thrust = np.einsum("kij,kj->ki", thrust_map, thrust)
        tau = rnea - tau_by_thrust
        x = np.concatenate([tau, thrust], axis=1)
        inside: NDArray[np.bool_] = np.all((x >= self._lo) & (x <= self._hi), axis=1)
        if not self.skip_qp_when_inactive:
            inside[:] = False
        residual = np.abs(rnea - tau - tau_by_thrust).max(axis=1)
        objective = (x * x) @ self._w_all
        per_step = (time.perf_counter() - start) / max(n, 1)
        batch = BatchIDResult(
            tau=tau,
            thrust=thrust,
            tau_by_thrust=tau_by_thrust,
            rnea=rnea,
            status=["unconstrained"] * n,
            flagged=np.zeros(n, dtype=bool),
            active_limits=[()] * n,
            residual=residual,
            solve_time=np.full(n, per_step),
            objective=objective,
            qp_steps={},
            form=self.form,
            solver=self.solver,
            torque_weights=self._w1,
        )
        for k in np.flatnonzero(~inside):
            res = self.solve(DynamicsTerms(rnea=rnea[k], thrust_map=thrust_map[k]), float(times[k]))
            batch.set_step(int(k), res)
        return batch

    def _unconstrained(self, terms: DynamicsTerms, start: float) -> IDResult | None:
        """The optimum of (3)-(4) without (5)-(6) if it satisfies (5)-(6), else None.

        λ* = (Bᵀ W1 B + W2)⁻¹ Bᵀ W1 rnea, τ* = rnea − B λ*: one compiled call
        (:func:`~dynarm_cli.control.kernels.unconstrained_optimum`). This is the hot path of the
        online controller.
        """
        nq, nr = self._nq, self._nr
        out = np.empty(2 * nq + nr)
        code, residual, objective = unconstrained_optimum(
            terms.thrust_map, terms.rnea, self._kernel_params, out
        )
        if code != INSIDE:
            return None
        return unconstrained_result(
            self.form,
            self.solver,
            self._w1,
            out[:nq],
            out[nq : nq + nr],
            out[nq + nr :],
            terms.rnea,
            residual,
            objective,
            time.perf_counter() - start,
        )

    def _direct_result(
        self, terms: DynamicsTerms, thrust: FloatArray, lam: FloatArray, start: float
    ) -> IDResult:
        """:class:`IDResult` of daqp's reduced-form solution (one compiled pass, see
        :func:`~dynarm_cli.control.kernels.reduced_qp_result`). daqp's multipliers are > 0 at an
        upper bound and < 0 at a lower one; qpsolvers' reduced form has G = [B; −B], so its
        upper rows are the first block."""
        nq, nr = self._nq, self._nr
        out = np.empty(5 * nq + nr)
        residual, objective, n_active = reduced_qp_result(
            terms.thrust_map, terms.rnea, thrust, lam, self._kernel_params, ACTIVE_TOL, out
        )
        active: tuple[str, ...] = ()
        if n_active:
            codes = out[4 * nq :]
            key = codes.tobytes()  # the same limits bind on runs of steps: label them once
            cached = self._active_labels.get(key)
            if cached is None:
                cached = tuple(
                    f"{self._labels[i]}:{'max' if codes[i] > 0 else 'min'}"
                    for i in np.flatnonzero(codes)
                )
                if len(self._active_labels) < 4096:
                    self._active_labels[key] = cached
            active = cached
        # Positional, in field order (~0.5 µs less than keywords on this per-cycle path): tau,
        # thrust, tau_by_thrust, rnea, status, flagged, active_limits, residual, solve_time,
        # objective, dual_eq, dual_ineq, dual_box, form, solver.
        return IDResult(
            out[:nq], thrust, out[nq : 2 * nq], terms.rnea, "optimal", False, active, residual,
            time.perf_counter() - start, objective, None, out[2 * nq : 4 * nq], lam[:nr],
            self.form, self.solver,
        )  # fmt: skip

    def _solve_daqp(self, terms: DynamicsTerms) -> tuple[FloatArray, FloatArray] | None:
        """Reduced form through daqp's own API: (λ, multipliers) or None when infeasible."""
        B, H, f = terms.thrust_map, self._daqp_H, self._daqp_f
        reduced_qp_data(B, terms.rnea, self._kernel_params, H, f, self._bupper, self._blower)
        x, _, exitflag, info = daqp.solve(H, f, B, self._bupper, self._blower, self._sense)
        if exitflag <= 0:
            return None
        return np.asarray(x), np.asarray(info["lam"])

    def _infeasible(self, terms: DynamicsTerms, t: float, start: float) -> IDResult:
        """Least-violation solution; raises under the "stop" policy."""
        tau, thrust = self._least_violation(terms)
        result = self._result(terms, tau, thrust, "least_violation", start, None, None, None)
        if self.on_infeasible == "stop":
            raise InfeasibleIDError(
                f"t={t:.4f} s: no joint torque and thrust within the limits realise the motion "
                f"(least-violation residual {result.residual:.3g} N·m; binding limits: "
                f"{', '.join(result.active_limits) or 'none'}); relax id.torque_limits, the task "
                "speed or the weights, or set id.on_infeasible: least_violation"
            )
        return result

    def _result(
        self,
        terms: DynamicsTerms,
        tau: FloatArray,
        thrust: FloatArray,
        status: str,
        start: float,
        dual_eq: FloatArray | None,
        dual_ineq: FloatArray | None,
        dual_box: FloatArray | None,
    ) -> IDResult:
        x = np.concatenate([tau, thrust])
        return evaluated_result(
            terms,
            tau,
            thrust,
            status,
            active_limits=() if status == "unconstrained" else self._active(x),
            objective=float(x @ (self._w_all * x)),
            solve_time=time.perf_counter() - start,
            dual_eq=dual_eq,
            dual_ineq=dual_ineq,
            dual_box=dual_box,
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
        at_max = x >= self._hi - ACTIVE_TOL
        at_min = ~at_max & (x <= self._lo + ACTIVE_TOL)
        if not (at_max.any() or at_min.any()):
            return ()
        return tuple(
            f"{self._labels[i]}:{'max' if at_max[i] else 'min'}"
            for i in np.flatnonzero(at_max | at_min)
        )
