"""The per-step linear programs of the design tools, all steps in one sparse LP (HiGHS).

At every control step k the motion needs the generalised force ``rnea_k`` = M q̈ + C q̇ + g and the
joints supply τ = rnea_k − B_k λ (eq. 4). Every question of :mod:`~dynarm_cli.design.sizing` is
one LP per step in (λ, z) of the form::

    minimise    z
    subject to  |rnea_k,j − B_k,j λ| ≤ a_j z + c_j        for every constrained joint j
                λ_lo,i ≤ λ_i ≤ b_i z + d_i               for every rotor i
                z ≥ z_min

``a_j ≥ 0`` scales a joint's bound with z (a joint being sized), ``c_j`` is a fixed bound
[N·m] (``inf``: the joint is not constrained); ``b_i ≥ 0`` scales a rotor's upper bound with z
(a rotor being sized), ``d_i`` is a fixed upper bound [N] (``inf``: unbounded). The steps share
no variable, so the N LPs are solved as one block-diagonal LP whose objective is the sum of the
z_k: its optimum is the optimum of every step at once (one HiGHS call instead of N).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray
from scipy.optimize import linprog

from dynarm_cli.errors import DynarmError

FloatArray = NDArray[np.float64]

__all__ = ["InfeasibleDesignError", "StepLP", "StepLPSolution", "solve_step_lps"]

#: A bound counts as active within this of it [N·m] or [N] (relative to the bound's size).
ACTIVE_TOL = 1e-6


class InfeasibleDesignError(DynarmError):
    """No λ within the given bounds realises the motion at some step, whatever z is.

    Attributes:
        step: index of the first infeasible step; ``time`` its instant [s].
    """

    def __init__(self, message: str, step: int, time: float) -> None:
        self.step = step
        self.time = time
        super().__init__(message)


@dataclass(frozen=True)
class StepLP:
    """The bounds of one family of per-step LPs (see the module docstring); joint vectors (Nq,),
    rotor vectors (Nr,)."""

    joint_scale: FloatArray  # a_j [N·m per unit of z]
    joint_fixed: FloatArray  # c_j [N·m], inf = unconstrained
    rotor_lower: FloatArray  # λ_lo [N]
    rotor_scale: FloatArray  # b_i [N per unit of z]
    rotor_fixed: FloatArray  # d_i [N], inf = unbounded
    z_min: float = 0.0

    def __post_init__(self) -> None:
        scaled_free = (self.joint_scale > 0) & ~np.isfinite(self.joint_fixed)
        if scaled_free.any() or ((self.rotor_scale > 0) & ~np.isfinite(self.rotor_fixed)).any():
            raise ValueError("a bound scaled with z needs a finite constant part (0 for none)")
        if (self.joint_scale < 0).any() or (self.rotor_scale < 0).any():
            raise ValueError("the scale coefficients must be >= 0")


@dataclass(frozen=True, eq=False)
class StepLPSolution:
    """Optimum of every step: ``z`` (N,), the thrust ``thrust`` [N] (N, Nr) of one optimal point
    (not unique in general) and the joint torque ``tau`` = rnea − Bλ [N·m] (N, Nq) there."""

    z: FloatArray
    thrust: FloatArray
    tau: FloatArray

    @property
    def worst_step(self) -> int:
        """Index of the step with the largest z (the first one on a tie)."""
        return int(np.argmax(self.z))


def _block_lp(
    rnea: FloatArray, B: FloatArray, lp: StepLP
) -> tuple[FloatArray, sp.csr_matrix, FloatArray, list[tuple[float | None, float | None]]]:
    """Objective, inequality matrix and right-hand side, and bounds of the block LP."""
    n, _, nr = B.shape
    nv = nr + 1  # λ (Nr), z
    rows_j = np.flatnonzero(np.isfinite(lp.joint_fixed) | (lp.joint_scale > 0))
    scaled_rotors = np.flatnonzero(lp.rotor_scale > 0)
    m_j, m_r = rows_j.size, scaled_rotors.size
    per_block = 2 * m_j + m_r
    blocks = np.arange(n)
    # Joint rows: ±(B_j λ) − a_j z ≤ c_j ∓ rnea_j  (the +B row is |.| from above, −B from below).
    coef = np.concatenate([B[:, rows_j, :], -B[:, rows_j, :]], axis=1)  # (n, 2 m_j, nr)
    zcol = -np.concatenate([lp.joint_scale[rows_j], lp.joint_scale[rows_j]])  # (2 m_j,)
    fixed = np.where(np.isfinite(lp.joint_fixed[rows_j]), lp.joint_fixed[rows_j], 1e30)
    rhs_j = np.concatenate(
        [fixed[None, :] + rnea[:, rows_j], fixed[None, :] - rnea[:, rows_j]], axis=1
    )
    row0 = (blocks * per_block)[:, None, None]
    col0 = (blocks * nv)[:, None, None]
    r_idx = row0 + np.arange(2 * m_j)[None, :, None]
    c_idx = col0 + np.arange(nr)[None, None, :]
    rows = [np.broadcast_to(r_idx, coef.shape).ravel()]
    cols = [np.broadcast_to(c_idx, coef.shape).ravel()]
    vals = [coef.ravel()]
    rows.append((row0[:, :, 0] + np.arange(2 * m_j)[None, :]).ravel())
    cols.append(np.broadcast_to(col0[:, :, 0] + nr, (n, 2 * m_j)).ravel())
    vals.append(np.broadcast_to(zcol, (n, 2 * m_j)).ravel())
    # Scaled rotor rows: λ_i − b_i z ≤ d_i.
    if m_r:
        rr = row0[:, :, 0] + 2 * m_j + np.arange(m_r)[None, :]
        rows += [rr.ravel(), rr.ravel()]
        cols += [
            (col0[:, :, 0] + scaled_rotors[None, :]).ravel(),
            np.broadcast_to(col0[:, :, 0] + nr, (n, m_r)).ravel(),
        ]
        vals += [
            np.ones(n * m_r),
            np.broadcast_to(-lp.rotor_scale[scaled_rotors], (n, m_r)).ravel(),
        ]
        d = np.where(np.isfinite(lp.rotor_fixed[scaled_rotors]), lp.rotor_fixed[scaled_rotors], 0.0)
        rhs_r = np.broadcast_to(d, (n, m_r))
        rhs = np.concatenate([rhs_j, rhs_r], axis=1).ravel()
    else:
        rhs = rhs_j.ravel()
    A = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
        shape=(n * per_block, n * nv),
    )
    c = np.zeros(n * nv)
    c[nr::nv] = 1.0
    lam_bounds: list[tuple[float | None, float | None]] = []
    for i in range(nr):
        hi = (
            None
            if lp.rotor_scale[i] > 0 or not np.isfinite(lp.rotor_fixed[i])
            else float(lp.rotor_fixed[i])
        )
        lam_bounds.append((float(lp.rotor_lower[i]), hi))
    bounds = [*lam_bounds, (float(lp.z_min), None)] * n
    return c, A, rhs, bounds


def _solve(rnea: FloatArray, B: FloatArray, lp: StepLP) -> tuple[int, FloatArray]:
    """HiGHS status (0 optimal, 2 infeasible, 3 unbounded) and the solution of the block LP."""
    c, A, rhs, bounds = _block_lp(rnea, B, lp)
    res = linprog(c, A_ub=A, b_ub=rhs, bounds=bounds, method="highs")
    x = res.x if res.x is not None else np.empty(0)
    return int(res.status), np.asarray(x, dtype=float)


def solve_step_lps(
    rnea: FloatArray, B: FloatArray, lp: StepLP, times: FloatArray
) -> StepLPSolution:
    """The optimum of the LP of every step (module docstring).

    Args:
        rnea: the generalised force of every step [N·m], (N, Nq).
        B: B(q) of every step [N·m/N], (N, Nq, Nr).
        lp: the bounds.
        times: the steps' instants [s] (N,), for the error message.

    Raises:
        InfeasibleDesignError: at some step no λ within the fixed bounds meets the fixed joint
            bounds for any z; the message names the first such step and its time.
    """
    n, _, nr = B.shape
    status, x = _solve(rnea, B, lp)
    if status == 2:
        lo, hi = 0, n  # the prefix [0, hi) is infeasible; [0, lo) is feasible
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if _solve(rnea[:mid], B[:mid], lp)[0] == 2:
                hi = mid
            else:
                lo = mid
        k = hi - 1
        raise InfeasibleDesignError(
            f"no thrust within the bounds meets the fixed joint bounds at t = {times[k]:.4f} s "
            f"(step {k}), whatever the rating",
            k,
            float(times[k]),
        )
    if status != 0:  # pragma: no cover - the LP is bounded below by z_min and feasible
        raise RuntimeError(f"HiGHS returned status {status} for the design LP")
    sol = x.reshape(n, nr + 1)
    thrust = np.maximum(sol[:, :nr], lp.rotor_lower)  # HiGHS may return -0.0 or -1e-12
    tau = rnea - np.einsum("kjr,kr->kj", B, thrust)
    return StepLPSolution(z=np.maximum(sol[:, nr], lp.z_min), thrust=thrust.copy(), tau=tau)
