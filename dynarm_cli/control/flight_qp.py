"""Whole-body flight ID: the paper's QP (eqs. 3-6) with the base pose in the configuration.

Decision x = (q̈ (nv), τ (n), u) with u = f, the stacked world-frame thrust vectors (3 Nr,
``thrust_model="vector"``), or λ, the thrusts along each rotor's actual axis (Nr, ``"axis"``)::

    minimise   Σ_tasks ‖A_k q̈ − a_k‖²_{W_k} + τᵀ W1 τ + Σ_i W2_i ‖u_i‖² + ε ‖q̈‖²
    subject to M q̈ + h = Sᵀ τ + B(q) u                  (all nv rows; the 6 base rows carry no τ)
               A_k q̈ = a_k                                (tasks declared hard)
               τ_min ≤ τ ≤ τ_max
               vector: ‖f_i‖ ≤ λ_max,i; f_i·n_i ≥ λ_min,i; angle(f_i, n_i) ≤ α_i; f_i ⟂ fixed axes
               axis:   λ_min,i ≤ λ_i ≤ λ_max,i

Tasks (targets in :class:`~dynarm_cli.control.flight_types.FlightTargets`): ``base`` (A = [I6 0],
base acceleration in the base frame), ``ee`` (A = J_ee, a = a_ee − J̇q̇, world frame), ``joints``
(A = [0 I_n]). n_i is the rotor's nominal axis (zero gimbal angles) and α_i its gimbal range
(:class:`~dynarm_cli.model.floating.FlightRotor`); a 1-DoF gimbal adds f_i·(roll axis) = 0, a
rotor without gimbal f_i ∥ its axis (two equalities).

The thrust set is a second-order cone (``form="cone"``, Clarabel's native cones) or the stated
polyhedral inner approximation of :mod:`dynarm_cli.control.flight_polytope` (``"polyhedral"``),
solvable by any qpsolvers backend. The structure (sizes, sparsity pattern, cone list) is built
once; each step refills the numeric data in preallocated arrays, and Clarabel's solver object is
updated in place (``DefaultSolver.update``), never rebuilt.

After the solve, q̈'s base block is corrected so the base rows hold exactly (M_bb δ = −r_base)
and τ is recomputed from the joint rows, so the returned (q̈, τ, u) satisfies the dynamics to
round-off on every row (``residual``; the correction is ``qdd_correction``).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from dynarm_cli.control.flight_backends import (
    active_labels,
    build_clarabel,
    solve_daqp,
    solve_qpsolvers,
)
from dynarm_cli.control.flight_kernels import (
    consistent_result,
    fill_thrust_rows,
    limit_codes,
    tight_facets,
)
from dynarm_cli.control.flight_polytope import stacked_facets, thrust_polytope
from dynarm_cli.control.flight_types import (
    TASK_NAMES,
    ConeForm,
    FlightIDResult,
    FlightLimits,
    FlightTargets,
    FlightWeights,
    TaskName,
    ThrustModel,
)
from dynarm_cli.control.solvers import check_solver, solver_options
from dynarm_cli.errors import FlightInfeasibleError, FlightSolverError, SolverNotAvailableError
from dynarm_cli.model.floating import FlightModel, FlightTerms

FloatArray = NDArray[np.float64]

#: A limit counts as active within this of it [N·m], [N] or [rad].
ACTIVE_TOL = 1e-6
#: Clarabel tolerances of the flight ID (tighter ones end in AlmostSolved on cone problems).
CLARABEL_SETTINGS: dict[str, float | int | bool] = {
    "tol_gap_abs": 1e-10,
    "tol_gap_rel": 1e-10,
    "tol_feas": 1e-10,
    "max_iter": 200,
    # Off: on these small, well-scaled KKT systems it changes x by ~1e-14 and costs ~25 % of
    # the solve (docs/performance.md, "Flight ID step").
    "iterative_refinement_enable": False,
}
_INFEASIBLE = {"PrimalInfeasible", "AlmostPrimalInfeasible"}
_SOLVED = {"Solved", "AlmostSolved"}
_HALF_SPACE = np.pi / 2 - 1e-9  # a gimbal range at least this is the half-space f·n ≥ 0


class FlightID:
    """The flight ID QP for one model, weights and limits; call :meth:`solve` every step."""

    def __init__(
        self,
        model: FlightModel,
        weights: FlightWeights,
        limits: FlightLimits,
        thrust_model: ThrustModel = "vector",
        form: ConeForm = "cone",
        solver: str = "clarabel",
        hard_tasks: tuple[TaskName, ...] = ("base",),
        facets: int = 8,
        rings: int = 2,
        options: dict[str, Any] | None = None,
    ) -> None:
        if solver != "clarabel":
            check_solver(solver)
            if form == "cone" and thrust_model == "vector":
                raise SolverNotAvailableError(
                    f"id.solver: {solver!r} has no second-order cones; the cone form needs "
                    "clarabel (allowed: clarabel, or form polyhedral with any installed backend)"
                )
        bad = [t for t in hard_tasks if t not in TASK_NAMES]
        if bad:
            raise ValueError(f"unknown task {bad[0]!r} (allowed: {', '.join(TASK_NAMES)})")
        self.model, self.weights, self.limits = model, weights, limits
        self.thrust_model: ThrustModel = thrust_model
        self.form: ConeForm = form if thrust_model == "vector" else "polyhedral"
        self.solver = solver
        self.hard = tuple(t for t in TASK_NAMES if t in hard_tasks and self._task_dim(t) > 0)
        self.soft = tuple(t for t in TASK_NAMES if t not in self.hard and self._task_dim(t) > 0)
        nv, n, nr = model.nv, model.n_joints, model.nr
        self.nu = 3 * nr if thrust_model == "vector" else nr
        self.nx = nv + n + self.nu
        self._iq, self._it, self._iu = 0, nv, nv + n
        self._labels = tuple(f"tau.{j}" for j in model.robot.joint_names)
        self._polytopes = [
            thrust_polytope(r.gimbal_range, float(limits.thrust_max[i]), facets, rings)
            if thrust_model == "vector" and self.form == "polyhedral" and r.gimbal_dofs > 0
            else None
            for i, r in enumerate(model.rotors)
        ]
        self._layout_rows()
        self._A = np.zeros((self._rows, self.nx))
        self._b = np.zeros(self._rows)
        self._P = np.zeros((self.nx, self.nx))
        self._q = np.zeros(self.nx)
        self._mask = np.zeros((self._rows, self.nx), dtype=bool)
        self._fill_static()
        self._options = (
            dict(CLARABEL_SETTINGS, **(options or {}))
            if solver == "clarabel"
            else solver_options(solver, options)
        )
        self._clarabel: Any = None
        cols, rows = np.nonzero(self._mask.T)  # column-major (CSC) order
        self._csc_rows, self._csc_cols = rows, cols
        self._csc_indptr = np.concatenate([[0], np.cumsum(np.bincount(cols, minlength=self.nx))])
        pcols, prows = np.nonzero(
            np.triu(np.ones((self.nx, self.nx), dtype=bool)).T & self._p_mask().T
        )
        self._p_rows, self._p_cols = prows, pcols
        self._p_indptr = np.concatenate([[0], np.cumsum(np.bincount(pcols, minlength=self.nx))])
        self._kernel_layout()
        #: Solve through daqp's own API (dense, no qpsolvers conversion per step); False: through
        #: qpsolvers (the reference path).
        self.direct_api = solver == "daqp"
        ne, ni = self.n_eq, self.n_ineq
        self._daqp_sense = np.zeros(ne + ni, dtype=np.intc)
        self._daqp_sense[:ne] = 5  # equality rows: active and immutable
        self._daqp_lower = np.full(ne + ni, -1e30)

    # -- structure (built once) ----------------------------------------------------------------

    def _task_dim(self, task: TaskName) -> int:
        return {"base": self.model.n_base, "ee": 3, "joints": self.model.n_joints}[task]

    def _layout_rows(self) -> None:
        """Row blocks: equalities (zero cone), inequalities (nonnegative cone), SOCs (4 rows each)."""
        m, nr = self.model, self.model.nr
        rows = {"dyn": m.nv}
        for t in self.hard:
            rows[f"task.{t}"] = self._task_dim(t)
        self._dir_eq: list[int] = []  # equality rows per rotor (vector model)
        if self.thrust_model == "vector":
            self._dir_eq = [{0: 2, 1: 1}.get(r.gimbal_dofs, 0) for r in m.rotors]
        rows["dir_eq"] = sum(self._dir_eq)
        self.n_eq = sum(rows.values())
        rows["tau"] = 2 * m.n_joints
        if self.thrust_model == "axis":
            rows["thrust"] = 2 * nr
            self._thrust_rows: list[int] = []
        else:
            per = []
            for poly in self._polytopes:
                count = 1  # f·n ≥ λ_min
                if self.form == "polyhedral":
                    count += 1 if poly is None else poly[0].shape[0]
                per.append(count)
            self._thrust_rows = per
            rows["thrust"] = sum(per)
        self.n_ineq = rows["tau"] + rows["thrust"]
        self._soc: list[tuple[int, str]] = []  # (rotor, "magnitude" | "direction")
        if self.thrust_model == "vector" and self.form == "cone":
            for i, r in enumerate(m.rotors):
                self._soc.append((i, "magnitude"))
                if r.gimbal_dofs > 0 and r.gimbal_range < _HALF_SPACE:
                    self._soc.append((i, "direction"))
        self._rows = self.n_eq + self.n_ineq + 4 * len(self._soc)
        start, self._blocks = 0, {}
        for name, size in rows.items():
            self._blocks[name] = start
            start += size

    def _kernel_layout(self) -> None:
        """Row indices and facet data of the thrust rows for :func:`fill_thrust_rows`."""
        m, nr = self.model, self.model.nr
        self._task_maps = {
            "base": np.eye(6, m.nv) if m.n_base else None,
            "joints": np.eye(m.n_joints, m.nv, m.n_base),
        }
        n, it, iu = m.n_joints, self._it, self._iu
        w2 = (
            self.weights.thrust
            if self.thrust_model == "axis"
            else np.repeat(self.weights.thrust, 3)
        )
        self._P_static = np.zeros((self.nx, self.nx))
        self._P_static[np.arange(m.nv), np.arange(m.nv)] = 2.0 * self.weights.acceleration
        self._P_static[it + np.arange(n), it + np.arange(n)] = 2.0 * self.weights.torque
        self._P_static[iu + np.arange(self.nu), iu + np.arange(self.nu)] = 2.0 * w2
        self._bases = np.zeros((nr, 3, 3))  # perpendicular_basis(n_i, roll_i) of this step
        dir_count = np.array(self._dir_eq or [0] * nr, dtype=np.int64)
        self._k_dir_count = dir_count
        self._k_dir_row = self._blocks["dir_eq"] + np.concatenate([[0], np.cumsum(dir_count)[:-1]])
        per = np.array(self._thrust_rows or [0] * nr, dtype=np.int64)
        self._k_thrust_row = self._blocks["thrust"] + np.concatenate([[0], np.cumsum(per)[:-1]])
        (
            self._k_facet_start,
            self._k_facet_count,
            self._k_facets,
            self._k_offsets,
            self._k_apex,
        ) = stacked_facets(self._polytopes)
        self._k_soc_row = np.full(nr, -1, dtype=np.int64)
        for k, (i, kind) in enumerate(self._soc):
            if kind == "direction":
                self._k_soc_row[i] = self.n_eq + self.n_ineq + 4 * k
        self._k_cos = np.cos([r.gimbal_range for r in m.rotors])
        self._fill_args = (
            self._iu, self._k_dir_row, self._k_dir_count, self._k_thrust_row,
            self._k_facet_start, self._k_facet_count, self._k_facets, self.form == "polyhedral",
            self._k_soc_row, self._k_cos, self._bases,
        )  # fmt: skip
        self._tight_args = (
            self._bases, self._k_facet_start, self._k_facet_count, self._k_facets,
            self._k_offsets, self._k_apex, ACTIVE_TOL,
        )  # fmt: skip
        self._polytope_any = any(p is not None for p in self._polytopes)
        self._cone_gimbal = [
            self.thrust_model == "vector"
            and self.form == "cone"
            and r.gimbal_dofs > 0
            and r.gimbal_range < _HALF_SPACE
            for r in m.rotors
        ]

    def _rotor_cols(self, i: int) -> slice:
        return slice(self._iu + 3 * i, self._iu + 3 * i + 3)

    def _p_mask(self) -> NDArray[np.bool_]:
        """Structural pattern of P: dense on q̈ (task Jacobians), diagonal on τ and u."""
        mask = np.zeros((self.nx, self.nx), dtype=bool)
        nv = self.model.nv
        mask[:nv, :nv] = True
        mask[np.arange(self.nx), np.arange(self.nx)] = True
        return mask

    def _fill_static(self) -> None:
        """Entries that never change, and the sparsity pattern of every changing block."""
        m, A, b, mask = self.model, self._A, self._b, self._mask
        nv, n, nb = m.nv, m.n_joints, m.n_base
        r0 = self._blocks["dyn"]
        mask[r0 : r0 + nv, :nv] = True  # M
        mask[r0 : r0 + nv, self._iu : self.nx] = True  # −B
        A[r0 + nb + np.arange(n), self._it + np.arange(n)] = -1.0  # −Sᵀ
        mask[r0 + nb + np.arange(n), self._it + np.arange(n)] = True
        for t in self.hard:
            r = self._blocks[f"task.{t}"]
            if t == "base":
                A[r + np.arange(6), np.arange(6)] = 1.0
                mask[r + np.arange(6), np.arange(6)] = True
            elif t == "joints":
                A[r + np.arange(n), nb + np.arange(n)] = 1.0
                mask[r + np.arange(n), nb + np.arange(n)] = True
            else:
                mask[r : r + 3, :nv] = True
        r = self._blocks["dir_eq"]
        for i, count in enumerate(self._dir_eq):
            mask[r : r + count, self._rotor_cols(i)] = True
            r += count
        r = self._blocks["tau"]
        A[r + np.arange(n), self._it + np.arange(n)] = 1.0
        A[r + n + np.arange(n), self._it + np.arange(n)] = -1.0
        b[r : r + n], b[r + n : r + 2 * n] = self.limits.tau_max, -self.limits.tau_min
        mask[r + np.arange(2 * n), self._it + np.tile(np.arange(n), 2)] = True
        r = self._blocks["thrust"]
        lim = self.limits
        if self.thrust_model == "axis":
            nr = m.nr
            A[r + np.arange(nr), self._iu + np.arange(nr)] = 1.0
            A[r + nr + np.arange(nr), self._iu + np.arange(nr)] = -1.0
            b[r : r + nr], b[r + nr : r + 2 * nr] = lim.thrust_max, -lim.thrust_min
            mask[r + np.arange(2 * nr), self._iu + np.tile(np.arange(nr), 2)] = True
        else:
            for i, count in enumerate(self._thrust_rows):
                mask[r : r + count, self._rotor_cols(i)] = True
                b[r] = -lim.thrust_min[i]
                poly = self._polytopes[i]
                if self.form == "polyhedral":
                    b[r + 1 : r + count] = lim.thrust_max[i] if poly is None else poly[1]
                r += count
        r = self.n_eq + self.n_ineq
        for i, kind in self._soc:
            cols = self._rotor_cols(i)
            A[r + 1 + np.arange(3), cols.start + np.arange(3)] = -1.0
            mask[r + 1 + np.arange(3), cols.start + np.arange(3)] = True
            if kind == "magnitude":
                b[r] = lim.thrust_max[i]
            else:
                mask[r, cols] = True
            r += 4

    # -- per step ------------------------------------------------------------------------------

    def _fill(self, terms: FlightTerms, targets: FlightTargets) -> None:
        """Write this step's numbers into the preallocated P, q, A, b (pattern unchanged)."""
        m, A, b, P, q = self.model, self._A, self._b, self._P, self._q
        nv = m.nv
        B = terms.thrust_map_vector if self.thrust_model == "vector" else terms.thrust_map_axis
        r0 = self._blocks["dyn"]
        A[r0 : r0 + nv, :nv] = terms.mass_matrix
        A[r0 : r0 + nv, self._iu :] = -B
        b[r0 : r0 + nv] = -terms.bias
        tasks = self._task_terms(terms, targets)
        for t in self.hard:
            r = self._blocks[f"task.{t}"]
            Jt, at = tasks[t]
            if Jt is None or at is None:
                raise ValueError(f"the hard task {t!r} needs a target every step")
            if t == "ee":
                A[r : r + 3, :nv] = Jt
            b[r : r + self._task_dim(t)] = at
        P[:] = self._P_static
        q[:] = 0.0
        for t in self.soft:
            Jt, at = tasks[t]
            if Jt is None or at is None:
                continue
            w = getattr(self.weights, t)
            P[:nv, :nv] += 2.0 * Jt.T @ (w[:, None] * Jt)
            q[:nv] -= 2.0 * Jt.T @ (w * at)
        if self.thrust_model == "vector":
            fill_thrust_rows(
                A, terms.rotor_axis_world, terms.nominal_axis_world, terms.roll_axis_world,
                *self._fill_args,
            )  # fmt: skip

    def _task_terms(
        self, terms: FlightTerms, targets: FlightTargets
    ) -> dict[str, tuple[FloatArray | None, FloatArray | None]]:
        out: dict[str, tuple[FloatArray | None, FloatArray | None]] = {}
        if self.model.n_base:
            out["base"] = (self._task_maps["base"], targets.base)
        out["ee"] = (
            terms.ee_jacobian_world,
            None if targets.ee is None else np.asarray(targets.ee) - terms.ee_drift_world,
        )
        out["joints"] = (self._task_maps["joints"], targets.joints)
        return out

    def solve(self, terms: FlightTerms, targets: FlightTargets, t: float = 0.0) -> FlightIDResult:
        """(q̈, τ, f) of this step. Raises :class:`FlightInfeasibleError` when the limits and hard
        tasks admit no solution, :class:`FlightSolverError` when the backend fails otherwise."""
        start = time.perf_counter()
        self._fill(terms, targets)
        if self.solver == "clarabel":
            x, status = self._solve_clarabel(t)
        elif self.direct_api:
            x, status = self._solve_daqp(t)
        else:
            x, status = self._solve_qpsolvers(t)
        return self._result(terms, targets, x, status, start)

    def _solve_clarabel(self, t: float) -> tuple[FloatArray, str]:
        a_data = self._A[self._csc_rows, self._csc_cols]
        p_data = self._P[self._p_rows, self._p_cols]
        if self._clarabel is None:
            shape = (self._rows, self.nx)
            A = sparse.csc_matrix((a_data, self._csc_rows, self._csc_indptr), shape=shape)
            P = sparse.csc_matrix((p_data, self._p_rows, self._p_indptr), shape=(self.nx,) * 2)
            self._clarabel = build_clarabel(
                P, self._q, A, self._b, self.n_eq, self.n_ineq, len(self._soc), self._options
            )
        else:
            self._clarabel.update(P=p_data, q=self._q, A=a_data, b=self._b)
        sol = self._clarabel.solve()
        status = str(sol.status)
        if status in _INFEASIBLE:
            raise self._infeasible(t, status)
        if status not in _SOLVED:
            raise FlightSolverError(f"t={t:.4f} s: flight ID: clarabel ended with status {status}")
        return np.asarray(sol.x, dtype=float), "optimal" if status == "Solved" else status

    def _solve_daqp(self, t: float) -> tuple[FloatArray, str]:
        rows = self.n_eq + self.n_ineq
        x = solve_daqp(
            self._P,
            self._q,
            self._A[:rows],
            self._b[:rows],
            self.n_eq,
            self._daqp_lower,
            self._daqp_sense,
            self._options,
        )
        if x is None:
            raise self._infeasible(t, "no solution")
        return x, "optimal"

    def _solve_qpsolvers(self, t: float) -> tuple[FloatArray, str]:
        x, found = solve_qpsolvers(
            self._P, self._q, self._A, self._b, self.n_eq, self.n_ineq, self.solver, self._options
        )
        if x is None:
            raise self._infeasible(t, "no solution")
        return x, "optimal" if found else "unverified"

    def _infeasible(self, t: float, status: str) -> FlightInfeasibleError:
        hard = ", ".join(self.hard) or "none"
        return FlightInfeasibleError(
            f"t={t:.4f} s: flight ID infeasible ({self.solver}: {status}): no (q̈, τ, f) within "
            f"the torque, thrust and gimbal limits meets the dynamics and the hard tasks "
            f"({hard}); relax the task, the limits, or make the tasks soft"
        )

    # -- result --------------------------------------------------------------------------------

    def _result(
        self,
        terms: FlightTerms,
        targets: FlightTargets,
        x: FloatArray,
        status: str,
        start: float,
    ) -> FlightIDResult:
        m = self.model
        qdd, tau = np.empty(m.nv), np.empty(m.n_joints)
        thrust, magnitude, along = np.empty((m.nr, 3)), np.empty(m.nr), np.empty(m.nr)
        vector = self.thrust_model == "vector"
        correction, residual, solver_residual = consistent_result(
            terms.mass_matrix,
            terms.bias,
            terms.thrust_map_vector if vector else terms.thrust_map_axis,
            np.ascontiguousarray(x, dtype=float),
            m.n_base,
            self._it,
            self._iu,
            vector,
            terms.rotor_axis_world,
            terms.nominal_axis_world,
            qdd,
            tau,
            thrust,
            magnitude,
            along,
        )
        lim = self.limits
        outside, joint, rotor_code = limit_codes(
            tau,
            lim.tau_min,
            lim.tau_max,
            magnitude,
            along,
            lim.thrust_min,
            lim.thrust_max,
            1e-6,
            ACTIVE_TOL,
        )
        if outside:
            status = "unverified"  # the backend's point leaves a limit by more than its tolerance
        tight = None
        if self._polytope_any:
            tight = tight_facets(thrust, *self._tight_args)
        active = active_labels(
            self._labels,
            [r.name for r in self.model.rotors],
            joint,
            rotor_code,
            tight,
            self._cone_gimbal,
            magnitude,
            along,
            self._k_cos,
            ACTIVE_TOL,
        )
        tasks = self._task_terms(terms, targets)
        objective = float(
            tau @ (self.weights.torque * tau)
            + (magnitude**2) @ self.weights.thrust
            + self.weights.acceleration * qdd @ qdd
        )
        for name in self.soft:
            Jt, at = tasks[name]
            if Jt is not None and at is not None:
                err = Jt @ qdd - at
                objective += float(err @ (getattr(self.weights, name) * err))
        return FlightIDResult(
            qdd=qdd,
            tau=tau,
            thrust=thrust,
            thrust_magnitude=magnitude,
            status=status,
            residual=residual,
            solver_residual=solver_residual,
            qdd_correction=correction,
            active_limits=active,
            solve_time=time.perf_counter() - start,
            objective=objective,
            solver=self.solver,
            form=self.form,
            thrust_model=self.thrust_model,
        )
