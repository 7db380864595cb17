"""Inputs and results of the torque-thrust ID (:mod:`dynarm_cli.control.id_qp`).

Weights and limits of eqs. (3), (5)-(6); the result of one step (:class:`IDResult`) or of a batch
of steps (:class:`BatchIDResult`), and the two ways a result is assembled outside the compiled
reduced-form pass: an unconstrained optimum, and a (τ, λ) evaluated against the motion.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.model.dynamics import DynamicsTerms

FloatArray = NDArray[np.float64]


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


@dataclass(slots=True)
class IDResult:
    """Solution of one ID QP with diagnostics; treat as read-only.

    Not ``frozen``: a frozen dataclass's ``__init__`` sets each of these 15 fields through
    ``object.__setattr__`` and costs ~3 µs more per control step (measured).
    """

    tau: FloatArray  # joint torque [N·m] (Nq,)
    thrust: FloatArray  # λ [N] (Nr,)
    tau_by_thrust: FloatArray  # B λ, moment on each joint by thrust [N·m] (Nq,)
    rnea: FloatArray  # M q̈ + C q̇ + g [N·m] (Nq,)
    status: str  # "unconstrained": the unconstrained optimum meets every limit (QP skipped);
    # "optimal"; "unverified": the backend reported failure but its point passes the limit
    # checks; "least_violation": the limits could not all be met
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


@dataclass(slots=True)
class BatchIDResult:
    """Solutions of N steps solved together (:meth:`~dynarm_cli.control.id_qp.TorqueThrustID.solve_batch`), as arrays.

    Rows are steps; the fields mean what they mean in :class:`IDResult`. ``qp_steps`` holds the
    full :class:`IDResult` (multipliers included) of the steps where the QP ran.
    """

    tau: FloatArray  # [N·m] (N, Nq)
    thrust: FloatArray  # [N] (N, Nr)
    tau_by_thrust: FloatArray  # [N·m] (N, Nq)
    rnea: FloatArray  # [N·m] (N, Nq)
    status: list[str]
    flagged: NDArray[np.bool_]  # (N,)
    active_limits: list[tuple[str, ...]]
    residual: FloatArray  # [N·m] (N,)
    solve_time: FloatArray  # [s] (N,)
    objective: FloatArray  # (N,)
    qp_steps: dict[int, IDResult]
    form: str
    solver: str
    torque_weights: FloatArray  # diagonal of W1 (Nq,), for the multipliers of :meth:`step`

    def __len__(self) -> int:
        return len(self.status)

    def set_step(self, k: int, res: IDResult) -> None:
        """Overwrite row ``k`` with a single-step result."""
        self.tau[k], self.thrust[k], self.tau_by_thrust[k] = res.tau, res.thrust, res.tau_by_thrust
        self.status[k], self.flagged[k], self.active_limits[k] = (
            res.status,
            res.flagged,
            res.active_limits,
        )
        self.residual[k], self.solve_time[k], self.objective[k] = (
            res.residual,
            res.solve_time,
            res.objective,
        )
        self.qp_steps[k] = res

    def step(self, k: int) -> IDResult:
        """Row ``k`` as an :class:`IDResult` (the QP's own result where it ran; every other row
        is an unconstrained optimum)."""
        if k in self.qp_steps:
            return self.qp_steps[k]
        return unconstrained_result(
            self.form,
            self.solver,
            self.torque_weights,
            self.tau[k],
            self.thrust[k],
            self.tau_by_thrust[k],
            self.rnea[k],
            float(self.residual[k]),
            float(self.objective[k]),
            float(self.solve_time[k]),
        )


def unconstrained_result(
    form: str,
    solver: str,
    torque_weights: FloatArray,
    tau: FloatArray,
    thrust: FloatArray,
    tau_by_thrust: FloatArray,
    rnea: FloatArray,
    residual: float,
    objective: float,
    solve_time: float,
) -> IDResult:
    """The :class:`IDResult` of an unconstrained optimum that meets every limit (QP skipped).

    No limit is active, so only the equality (4) of the full form has a multiplier, −2 W1 τ
    (``torque_weights`` = diagonal of W1). Positional arguments: this is the online hot path.
    """
    nq, nr = tau.shape[0], thrust.shape[0]
    if form == "full":
        dual_eq, dual_ineq, dual_box = -2.0 * torque_weights * tau, None, np.zeros(nq + nr)
    else:
        dual_eq, dual_ineq, dual_box = None, np.zeros(2 * nq), np.zeros(nr)
    # In field order: tau, thrust, tau_by_thrust, rnea, status, flagged, active_limits,
    # residual, solve_time, objective, dual_eq, dual_ineq, dual_box, form, solver.
    return IDResult(
        tau, thrust, tau_by_thrust, rnea, "unconstrained", False, (), residual, solve_time,
        objective, dual_eq, dual_ineq, dual_box, form, solver,
    )  # fmt: skip


def evaluated_result(
    terms: DynamicsTerms,
    tau: FloatArray,
    thrust: FloatArray,
    status: str,
    *,
    active_limits: tuple[str, ...] = (),
    objective: float,
    solve_time: float,
    dual_eq: FloatArray | None = None,
    dual_ineq: FloatArray | None = None,
    dual_box: FloatArray | None = None,
    form: str = "",
    solver: str = "",
) -> IDResult:
    """The :class:`IDResult` of joint torque ``tau`` [N·m] and thrust ``thrust`` [N] for the
    motion ``terms``: Bλ and the residual ‖rnea − τ − Bλ‖∞ are evaluated here; ``flagged`` for a
    ``"least_violation"`` status."""
    tau_by_thrust = terms.thrust_map @ thrust
    return IDResult(
        tau=tau,
        thrust=thrust,
        tau_by_thrust=tau_by_thrust,
        rnea=terms.rnea,
        status=status,
        flagged=status == "least_violation",
        active_limits=active_limits,
        residual=float(np.abs(terms.rnea - tau - tau_by_thrust).max()),
        solve_time=solve_time,
        objective=objective,
        dual_eq=dual_eq,
        dual_ineq=dual_ineq,
        dual_box=dual_box,
        form=form,
        solver=solver,
    )
