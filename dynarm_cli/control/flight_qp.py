"""Whole-body flight ID: the paper's QP (eqs. 3-6) with the base pose in the configuration.

Decision (q̈ (nv), τ (n), u) with u = f, the stacked world-frame thrust vectors (3 Nr,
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
solvable by any qpsolvers backend.

``condensed=True`` (the default) solves the same problem over z = (q̈_j, u) only — q̈_j absent
when the joint task is hard: the dynamics' base rows give q̈_b and its joint rows τ, both affine
in z (:mod:`dynarm_cli.control.flight_condense`), so the direction stage of the flight controller
is a QP over the 3 Nr thrust components and its applied stage one over the Nr thrusts.
``condensed=False`` solves over the full x = (q̈, τ, u) with the dynamics as equality rows (the
reference the tests compare with). The structure (sizes, sparsity pattern, cone list) is built
once (:class:`~dynarm_cli.control.flight_layout.FlightLayout`); each step refills the numeric
data in preallocated arrays, and Clarabel's solver object is updated in place
(``DefaultSolver.update``), never rebuilt.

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
from dynarm_cli.control.flight_condense import expand, fill_condensed
from dynarm_cli.control.flight_kernels import fill_thrust_rows, finish_step
from dynarm_cli.control.flight_layout import (
    FlightLayout,
    fill_full,
    hard_and_soft,
    screen_pattern,
)
from dynarm_cli.control.flight_polytope import thrust_polytope
from dynarm_cli.control.flight_shortcut import UNCONSTRAINED, PackedStep, condensed_step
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
#: A returned point beyond a limit by more than this is "unverified" [N·m], [N].
RESULT_SLACK = 1e-6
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
#: On top of CLARABEL_SETTINGS in the condensed form: without equilibration Clarabel takes 8
#: instead of 15 iterations on the direction stage (docs/performance.md). A step these settings
#: do not end Solved, or AlmostSolved within the limits, is solved again with equilibration
#: (``FlightID._fallback_options``): each setting stalls on steps the other solves (a saturated
#: Fig. 5 case D step; dynarm4x2 with a hard end-effector task beyond its torque limits).
CONDENSED_CLARABEL_SETTINGS: dict[str, float | int | bool] = {"equilibrate_enable": False}
_INFEASIBLE = {"PrimalInfeasible", "AlmostPrimalInfeasible"}
_SOLVED = {"Solved", "AlmostSolved"}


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
        condensed: bool = True,
        skip_qp_when_inactive: bool = False,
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
        self.condensed = condensed
        dims: dict[TaskName, int] = {"base": model.n_base, "ee": 3, "joints": model.n_joints}
        self.hard, self.soft = hard_and_soft(hard_tasks, dims)
        polytopes = [
            thrust_polytope(r.gimbal_range, float(limits.thrust_max[i]), facets, rings)
            if thrust_model == "vector" and self.form == "polyhedral" and r.gimbal_dofs > 0
            else None
            for i, r in enumerate(model.rotors)
        ]
        self.layout = lay = FlightLayout(
            model, weights, limits, self.thrust_model, self.form, self.hard, polytopes, condensed
        )
        self.nx, self.n_eq, self.n_ineq = lay.nx, lay.n_eq, lay.n_ineq
        self._labels = tuple(f"tau.{j}" for j in model.robot.joint_names)
        self._rotor_names = [r.name for r in model.rotors]
        n = model.n_joints
        #: the working arrays (one buffer) and constants of the shortcut's compiled step
        self._pack = pack = PackedStep.of(lay, weights, limits, ACTIVE_TOL, RESULT_SLACK)
        # condensed: q̈ = q0 + Q z, τ = t0 + T z, z = z_hat + d (the backend solves for d)
        self._P, self._q, self._A, self._b, self._Q, self._q0, self._T, self._t0 = pack.views[:8]
        self._z_hat, self._d, self._x_full = pack.views[8:]
        self._A[:] = lay.A_static
        self._b[:] = lay.b_static
        self._task_maps = {
            "base": np.eye(6, model.nv) if model.n_base else None,
            "joints": np.eye(model.n_joints, model.nv, model.n_base),
        }
        self._work = (self._Q, self._q0, self._T, self._t0, self._z_hat)
        row = {t: lay.blocks.get(f"task.{t}", -1) for t in ("base", "ee")}
        self._condensed_layout = (
            model.n_base, lay.col_u, lay.joints_hard, row["base"], row["ee"], lay.blocks["tau"]
        )  # fmt: skip
        self._zero_tasks = (np.zeros(model.n_base), np.zeros(3), np.zeros(n))
        self._soft_flags = tuple(t in self.soft for t in TASK_NAMES)
        self._step_targets, self._step_weights = self._zero_tasks, self._zero_tasks
        #: Condensed form: return the optimum under the equality rows alone when it is inside
        #: every inequality row and cone by more than ACTIVE_TOL; it is then the QP's optimum
        #: (convexity) and the backend is skipped (status "unconstrained"; docs/model.md,
        #: "Unconstrained shortcut"). Off by default: the backends' own solutions.
        self.skip_qp_when_inactive = skip_qp_when_inactive and condensed
        self._shortcut_args = (pack.work, pack.consts, pack.ints, pack.apex, pack.bases)
        self._shortcut_codes = (pack.codes, pack.tight)
        user = options or {}
        if solver == "clarabel":
            self._options = {
                **CLARABEL_SETTINGS,
                **(CONDENSED_CLARABEL_SETTINGS if condensed else {}),
                **user,
            }
        else:
            self._options = solver_options(solver, options)
        #: Clarabel settings of a second try when the fast ones do not end Solved (condensed form:
        #: with equilibration); None: no second try.
        self._fallback_options: dict[str, Any] | None = None
        if solver == "clarabel" and condensed and not CONDENSED_CLARABEL_SETTINGS.keys() & user:
            self._fallback_options = {**CLARABEL_SETTINGS, "equilibrate_enable": True, **user}
        self._clarabel: Any = None
        self._clarabel_fallback: Any = None
        #: Clarabel, condensed form: first solve without the torque-limit rows (their dense
        #: 2n × nz block is most of A and halves Clarabel's time), accepted when every torque is
        #: then inside its limits by more than ACTIVE_TOL; otherwise the step is solved again
        #: with them (docs/model.md, "Screened torque rows"). False: always with them.
        self.screen_torque_rows = solver == "clarabel" and condensed
        #: Steps whose screened solve was not accepted (solved again with the torque rows).
        self.screen_fallbacks = 0
        self._screen = screen_pattern(lay) if self.screen_torque_rows else None
        self._clarabel_screened: Any = None
        self._torques_inside = False  # set by _result: every |τ − limit| > ACTIVE_TOL
        #: Solve through daqp's own API (dense, no qpsolvers conversion per step); False: through
        #: qpsolvers (the reference path).
        self.direct_api = solver == "daqp"
        ne, ni = self.n_eq, self.n_ineq
        self._daqp_sense = np.zeros(ne + ni, dtype=np.intc)
        self._daqp_sense[:ne] = 5  # equality rows: active and immutable
        self._daqp_lower = np.full(ne + ni, -1e30)
        #: solve_daqp's arrays: views of the preallocated P, q, A, b (written in place per step)
        self._daqp_args = (
            self._P, self._q, self._A[: ne + ni], self._b[: ne + ni], ne, self._daqp_lower,
            self._daqp_sense,
        )  # fmt: skip
        # finish_step's constant arguments
        self._result_layout = (
            model.n_base, model.nv, model.nv + model.n_joints, self.thrust_model == "vector",
            RESULT_SLACK, ACTIVE_TOL,
        )  # fmt: skip
        self._limit_arrays = (limits.tau_min, limits.tau_max, limits.thrust_min, limits.thrust_max)
        self._cost_weights = (weights.torque, weights.thrust, float(weights.acceleration))
        self._any_cone_gimbal = any(lay.cone_gimbal)
        self._codes = (pack.joint, pack.rotor, pack.tight)

    # -- per step ------------------------------------------------------------------------------

    def _fill(self, terms: FlightTerms, targets: FlightTargets) -> bool:
        """Write this step's numbers into the preallocated P, q, A, b (pattern unchanged);
        whether the QP was shifted to its unconstrained minimiser (condensed, P definite)."""
        lay = self.layout
        self._step_targets, self._step_weights = self._task_arrays(terms, targets)
        if self.thrust_model == "vector":
            fill_thrust_rows(
                self._A, terms.rotor_axis_world, terms.nominal_axis_world, terms.roll_axis_world,
                *lay.fill_args,
            )  # fmt: skip
        if not self.condensed:
            fill_full(
                lay, self.weights, self.soft, self._task_maps, terms, targets, self._P, self._q,
                self._A, self._b,
            )  # fmt: skip
            return False
        B = terms.thrust_map_vector if self.thrust_model == "vector" else terms.thrust_map_axis
        return fill_condensed(
            terms.mass_matrix, terms.bias, B, terms.ee_jacobian_world, self._step_targets,
            self._step_weights, self.weights.torque, self.weights.acceleration,
            self._condensed_layout, self.limits.tau_min, self.limits.tau_max, lay.P_static,
            lay.b_static, self._P, self._q, self._A, self._b, self._work,
        )  # fmt: skip

    def _task_arrays(
        self, terms: FlightTerms, targets: FlightTargets
    ) -> tuple[
        tuple[FloatArray, FloatArray, FloatArray], tuple[FloatArray, FloatArray, FloatArray]
    ]:
        """((a_base, a_ee − J̇q̇, a_joints), their cost weights): zeros for an absent target, zero
        weights for a hard or absent task. Raises ValueError when a hard task has no target."""
        given = {"base": targets.base, "ee": targets.ee, "joints": targets.joints}
        for t in self.hard:
            if given[t] is None:
                raise ValueError(f"the hard task {t!r} needs a target every step")
        zeros, w, drift = self._zero_tasks, self.weights, terms.ee_drift_world
        base = None if not self.model.n_base else targets.base
        values = (
            zeros[0] if base is None else np.asarray(base, dtype=float),
            zeros[1] if targets.ee is None else np.asarray(targets.ee, dtype=float) - drift,
            zeros[2] if targets.joints is None else np.asarray(targets.joints, dtype=float),
        )
        soft = self._soft_flags
        weights = (
            w.base if soft[0] and targets.base is not None else zeros[0],
            w.ee if soft[1] and targets.ee is not None else zeros[1],
            w.joints if soft[2] and targets.joints is not None else zeros[2],
        )
        return values, weights

    def solve(self, terms: FlightTerms, targets: FlightTargets, t: float = 0.0) -> FlightIDResult:
        """(q̈, τ, f) of this step. Raises :class:`FlightInfeasibleError` when the limits and hard
        tasks admit no solution, :class:`FlightSolverError` when the backend fails otherwise."""
        start = time.perf_counter()
        if self.skip_qp_when_inactive:
            shortcut = self._shortcut(terms, targets, start)
            if shortcut is not None:
                return shortcut
        else:
            self._fill(terms, targets)
        if self._screen is not None and self.screen_torque_rows:
            screened = self._solve_clarabel_screened()
            if screened is not None:
                result = self._result(terms, targets, self._full_x(screened[0]), screened[1], start)
                if self._torques_inside and result.status in ("optimal", "AlmostSolved"):
                    return result  # feasible for the full QP, so its optimum (convexity)
            self.screen_fallbacks += 1
        if self.solver == "clarabel":
            x, status = self._solve_clarabel(t, self._fallback_options is None)
        elif self.direct_api:
            x, status = self._solve_daqp(t)
        else:
            x, status = self._solve_qpsolvers(t)
        result = self._result(terms, targets, self._full_x(x), status, start)
        retry = self.solver == "clarabel" and self._fallback_options is not None
        if retry and result.status not in ("optimal", "AlmostSolved"):
            # the fast settings stalled, or stopped short outside a limit: the same QP (still
            # in the arrays) with Clarabel's equilibration
            x, status = self._solve_clarabel(t, True)
            result = self._result(terms, targets, self._full_x(x), status, start)
        return result

    def _shortcut(
        self, terms: FlightTerms, targets: FlightTargets, start: float
    ) -> FlightIDResult | None:
        """Fill the condensed QP and return its unconstrained optimum when that is the QP's
        (one compiled call, :func:`~dynarm_cli.control.flight_shortcut.condensed_step`); None
        (the QP filled) when the backend must solve it."""
        self._step_targets, self._step_weights = self._task_arrays(terms, targets)
        vector = self.thrust_model == "vector"
        out = self._outputs()
        step = condensed_step(
            terms.mass_matrix, terms.bias,
            terms.thrust_map_vector if vector else terms.thrust_map_axis,
            terms.ee_jacobian_world, terms.rotor_axis_world, terms.nominal_axis_world,
            terms.roll_axis_world, self._step_targets, self._step_weights, out,
            *self._shortcut_args, *self._shortcut_codes,
        )  # fmt: skip
        if step[0] != UNCONSTRAINED or step[4]:  # step[4]: outside a limit (not expected)
            return None
        return self._make_result(out, step[1:], "unconstrained", start)

    def _full_x(self, x: FloatArray) -> FloatArray:
        """The backend's point as (q̈, τ, u) (condensed: from z)."""
        if not self.condensed:
            return x
        lay = self.layout
        expand(x, self._z_hat, self._Q, self._q0, self._T, self._t0, lay.col_u, self._x_full)
        return self._x_full

    def _solve_clarabel(self, t: float, final: bool) -> tuple[FloatArray, str]:
        """Clarabel on this step's data: the fast settings, or (a second try) the fallback ones.
        ``final``: this try's failure is the step's (raises); otherwise it returns the status
        for :meth:`solve` to retry."""
        lay = self.layout
        # lists: Clarabel's update converts a list ~3x faster than an ndarray (234 values: 6
        # against 19 µs)
        a_data = self._A[lay.csc_rows, lay.csc_cols].tolist()
        p_data = self._P[lay.p_rows, lay.p_cols].tolist()
        q, b = self._q.tolist(), self._b.tolist()
        if final and self._fallback_options is not None:
            self._clarabel_fallback = self._run_clarabel(
                self._clarabel_fallback, self._fallback_options, p_data, q, a_data, b
            )
            sol = self._clarabel_fallback.solve()
        else:
            self._clarabel = self._run_clarabel(self._clarabel, self._options, p_data, q, a_data, b)
            sol = self._clarabel.solve()
        status = str(sol.status)
        if final and status in _INFEASIBLE:
            raise self._infeasible(t, status)
        if final and status not in _SOLVED:
            raise FlightSolverError(f"t={t:.4f} s: flight ID: clarabel ended with status {status}")
        if status == "Solved":
            return np.asarray(sol.x, dtype=float), "optimal"
        if status == "AlmostSolved":
            return np.asarray(sol.x, dtype=float), status
        return np.zeros(self.nx), status  # not a point: solve() retries

    def _solve_clarabel_screened(self) -> tuple[FloatArray, str] | None:
        """Clarabel (the fast settings) on this step's QP without the torque-limit rows; None
        unless it ends Solved or AlmostSolved."""
        assert self._screen is not None
        kept, value_rows, cols, indptr, n_ineq = self._screen
        lay = self.layout
        a_data = self._A[value_rows, cols].tolist()
        p_data = self._P[lay.p_rows, lay.p_cols].tolist()
        q, b = self._q.tolist(), self._b[kept].tolist()
        solver = self._clarabel_screened
        if solver is not None:
            solver.update(P=p_data, q=q, A=a_data, b=b)
        else:
            rows = np.searchsorted(kept, value_rows)  # row numbers within the screened A
            A = sparse.csc_matrix((a_data, rows, indptr), shape=(len(kept), self.nx))
            P = sparse.csc_matrix((p_data, lay.p_rows, lay.p_indptr), shape=(self.nx,) * 2)
            solver = self._clarabel_screened = build_clarabel(
                P, np.array(q), A, np.array(b), self.n_eq, n_ineq, len(lay.soc), self._options
            )
        sol = solver.solve()
        status = str(sol.status)
        if status == "Solved":
            return np.asarray(sol.x, dtype=float), "optimal"
        if status == "AlmostSolved":
            return np.asarray(sol.x, dtype=float), status
        return None

    def _run_clarabel(
        self,
        solver: Any,
        options: dict[str, Any],
        p_data: list[float],
        q: list[float],
        a_data: list[float],
        b: list[float],
    ) -> Any:
        """``solver`` with this step's data: built on first use, then updated in place."""
        if solver is not None:
            solver.update(P=p_data, q=q, A=a_data, b=b)
            return solver
        lay = self.layout
        shape = (lay.rows, self.nx)
        A = sparse.csc_matrix((a_data, lay.csc_rows, lay.csc_indptr), shape=shape)
        P = sparse.csc_matrix((p_data, lay.p_rows, lay.p_indptr), shape=(self.nx,) * 2)
        return build_clarabel(
            P, np.array(q), A, np.array(b), self.n_eq, self.n_ineq, len(lay.soc), options
        )

    def _solve_daqp(self, t: float) -> tuple[FloatArray, str]:
        x = solve_daqp(*self._daqp_args, self._options)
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
        vector = self.thrust_model == "vector"
        out = self._outputs()
        finish = finish_step(
            terms.mass_matrix, terms.bias,
            terms.thrust_map_vector if vector else terms.thrust_map_axis,
            np.ascontiguousarray(x, dtype=float), self._result_layout,
            terms.rotor_axis_world, terms.nominal_axis_world, out, self._codes,
            self._limit_arrays, self.layout.tight_args, self._cost_weights,
            terms.ee_jacobian_world, self._step_targets, self._step_weights,
        )  # fmt: skip
        return self._make_result(out, finish, status, start)

    def _outputs(self) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray]:
        """Fresh (q̈, τ, thrust vectors, magnitudes, along-axis) arrays of one result."""
        m = self.model
        return (
            np.empty(m.nv), np.empty(m.n_joints), np.empty((m.nr, 3)), np.empty(m.nr),
            np.empty(m.nr),
        )  # fmt: skip

    def _make_result(
        self,
        out: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
        finish: tuple[float, float, float, bool, float, bool, bool],
        status: str,
        start: float,
    ) -> FlightIDResult:
        """The result of finished ``out`` (finish_step's values ``finish``)."""
        lay = self.layout
        qdd, tau, thrust, magnitude, along = out
        joint, rotor_code, tight = self._codes  # rewritten every step; only read here
        correction, residual, solver_residual, outside, objective, anything, inside = finish
        self._torques_inside = inside
        if outside:
            status = "unverified"  # the backend's point leaves a limit by more than its tolerance
        active: tuple[str, ...] = ()
        if anything or self._any_cone_gimbal:  # else no limit binds: no labels to build
            active = active_labels(
                self._labels,
                self._rotor_names,
                joint,
                rotor_code,
                tight if lay.polytope_any else None,
                lay.cone_gimbal,
                magnitude,
                along,
                lay.cos_range,
                ACTIVE_TOL,
            )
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
