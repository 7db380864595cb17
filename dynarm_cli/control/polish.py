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
from numpy.typing import NDArray

from dynarm_cli.control.qp_import import qpsolvers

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


#: Active-set guesses tried in turn: a row is active when its slack is below tol·(1 + |d|).
#: Tolerance-based solvers stop short of weakly active rows (slack ~1e-4), hence the larger ones.
ACTIVE_TOLERANCES = (1e-6, 1e-4, 1e-3, 1e-2)


def polish(
    problem: qpsolvers.Problem,
    x: FloatArray,
    active_tols: tuple[float, ...] = ACTIVE_TOLERANCES,
    feas_tol: float = 1e-9,
) -> tuple[FloatArray, bool]:
    """Return (x_polished, True) when an active-set KKT solve certifies optimality, else (x, False).

    Each tolerance of ``active_tols`` gives one active-set guess; the first certified one wins.
    """
    P = np.asarray(problem.P, dtype=float)
    q = np.asarray(problem.q, dtype=float)
    n = q.size
    C, d = _inequalities(problem, n)
    A = np.zeros((0, n)) if problem.A is None else np.asarray(problem.A, dtype=float)
    b = np.zeros(0) if problem.b is None else np.asarray(problem.b, dtype=float)
    slack = d - C @ x
    scale = 1.0 + np.abs(d)
    tried: set[bytes] = set()
    for tol in active_tols:
        active = slack <= tol * scale
        key = active.tobytes()
        if key in tried:
            continue
        tried.add(key)
        xp = _kkt_point(P, q, A, b, C[active], d[active], C, d, feas_tol)
        if xp is not None:
            return xp, True
    return x, False


def _kkt_point(
    P: FloatArray,
    q: FloatArray,
    A: FloatArray,
    b: FloatArray,
    C_act: FloatArray,
    d_act: FloatArray,
    C: FloatArray,
    d: FloatArray,
    feas_tol: float,
) -> FloatArray | None:
    """Solution of the equality-constrained QP on the guessed active set, if it is a KKT point."""
    n = q.size
    E = np.vstack([A, C_act])
    f = np.concatenate([b, d_act])
    m = E.shape[0]
    kkt = np.block([[P, E.T], [E, np.zeros((m, m))]])
    try:
        sol = np.linalg.solve(kkt, np.concatenate([-q, f]))
    except np.linalg.LinAlgError:
        return None
    xp, mult = sol[:n], sol[n + A.shape[0] :]
    if not np.all(np.isfinite(sol)) or np.any(mult < -1e-9):
        return None
    if np.any(C @ xp > d + feas_tol * (1.0 + np.abs(d))):
        return None
    if A.shape[0] and np.any(np.abs(A @ xp - b) > feas_tol * (1.0 + np.abs(b))):
        return None
    return xp
