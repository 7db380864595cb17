"""Active-set polishing of an approximate QP solution (solver-agnostic).

Interior-point and ADMM backends stop at a tolerance; where the cost is flat (case D of the paper,
W2 = 0.01) their λ can differ from the exact optimum by ~1e-3 N even at tight tolerances. Given an
approximate x, polishing guesses the active inequalities, solves the equality-constrained KKT system

    [P  Eᵀ] [x]   [−q]
    [E  0 ] [ν] = [ f]      E = [A; C_S],  f = [b; d_S],

with C x ≤ d all inequalities (G, upper and lower bounds) and S the rows active at x, and accepts the
result only if it is primal feasible and the inequality multipliers are non-negative, i.e. it is a
KKT point and therefore the exact optimum of the convex QP. Otherwise x is kept unchanged.
"""

from __future__ import annotations

import numpy as np
import qpsolvers
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


def _inequalities(problem: qpsolvers.Problem, n: int) -> tuple[FloatArray, FloatArray]:
    rows, rhs = [], []
    if problem.G is not None and problem.h is not None:
        rows.append(np.asarray(problem.G, dtype=float))
        rhs.append(np.asarray(problem.h, dtype=float))
    if problem.ub is not None:
        rows.append(np.eye(n))
        rhs.append(np.asarray(problem.ub, dtype=float))
    if problem.lb is not None:
        rows.append(-np.eye(n))
        rhs.append(-np.asarray(problem.lb, dtype=float))
    if not rows:
        return np.zeros((0, n)), np.zeros(0)
    return np.vstack(rows), np.concatenate(rhs)


def polish(
    problem: qpsolvers.Problem, x: FloatArray, active_tol: float = 1e-6, feas_tol: float = 1e-9
) -> tuple[FloatArray, bool]:
    """Return (x_polished, True) when the active-set KKT solve certifies optimality, else (x, False)."""
    P = np.asarray(problem.P, dtype=float)
    q = np.asarray(problem.q, dtype=float)
    n = q.size
    C, d = _inequalities(problem, n)
    active = C @ x >= d - active_tol * (1.0 + np.abs(d))
    A = np.zeros((0, n)) if problem.A is None else np.asarray(problem.A, dtype=float)
    b = np.zeros(0) if problem.b is None else np.asarray(problem.b, dtype=float)
    E = np.vstack([A, C[active]])
    f = np.concatenate([b, d[active]])
    m = E.shape[0]
    kkt = np.block([[P, E.T], [E, np.zeros((m, m))]])
    rhs = np.concatenate([-q, f])
    try:
        sol = np.linalg.solve(kkt, rhs)
    except np.linalg.LinAlgError:
        return x, False
    xp, mult = sol[:n], sol[n + A.shape[0] :]
    feasible = bool(np.all(C @ xp <= d + feas_tol * (1.0 + np.abs(d))))
    if A.shape[0]:
        feasible &= bool(np.all(np.abs(A @ xp - b) <= feas_tol * (1.0 + np.abs(b))))
    if not feasible or np.any(mult < -1e-9):
        return x, False
    return xp, True
