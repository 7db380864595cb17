"""Compiled (numba) condensation of the flight ID (control/flight_qp.py, ``condensed=True``).

The dynamics M q̈ + h = Sᵀτ + B u fix the base accelerations and the joint torques once the
free joint accelerations and u are chosen:

    q̈_b = M_bb⁻¹ (B_b u − h_b − M_bj q̈_j)          (the six base rows; Cholesky of M_bb)
    τ   = M_j q̈ + h_j − B_j u                        (the joint rows)

and a hard joint task fixes q̈_j = a_j. So q̈ = q0 + Q z and τ = t0 + T z are affine in the QP's
unknowns z = (q̈_j (n; none when the joint task is hard), u), and the QP over z alone is the same
problem as the full one over (q̈, τ, u): every cost term ‖A_k q̈ − a_k‖²_W, τᵀW1τ, ‖u‖²_W2 and
ε‖q̈‖² becomes a quadratic in z, the torque limits linear rows in z, and a hard base or
end-effector task equality rows in z.

The QP is then written about its unconstrained minimiser ẑ = −P⁻¹p (z = ẑ + d, so the linear
term vanishes and every row's right-hand side shifts by A ẑ): the interior-point backend's
tolerances on the duality gap then measure the cost the constraints add, not a cost of ~1e6
dominated by constants (docs/performance.md, "Flight ID step").
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.numerics import cholesky_solve_inplace

FloatArray = NDArray[np.float64]


@njit(cache=True, nogil=True)
def condense_dynamics(
    M: FloatArray,
    h: FloatArray,
    B: FloatArray,
    n_base: int,
    col_u: int,
    joints_hard: bool,
    a_joints: FloatArray,
    Q: FloatArray,
    q0: FloatArray,
    T: FloatArray,
    t0: FloatArray,
) -> None:
    """q̈ = q0 + Q z and τ = t0 + T z from the dynamics, into the preallocated arrays.

    ``col_u``: first column of u in z (n with free joint accelerations, 0 when ``joints_hard``:
    q̈_j = ``a_joints``). Q (nv, nz), q0 (nv,), T (n, nz), t0 (n,).
    """
    nv, nu = M.shape[0], B.shape[1]
    n, nz = nv - n_base, Q.shape[1]
    Q[:, :] = 0.0
    q0[:] = 0.0
    for k in range(n):
        if joints_hard:
            q0[n_base + k] = a_joints[k]
        else:
            Q[n_base + k, k] = 1.0
    if n_base:
        X = np.zeros((n_base, nz + 1))  # [Q_b | q0_b] before M_bb⁻¹
        for i in range(n_base):
            s = -h[i]
            for k in range(n):
                s -= M[i, n_base + k] * q0[n_base + k]
                if not joints_hard:
                    X[i, k] = -M[i, n_base + k]
            X[i, nz] = s
            for k in range(nu):
                X[i, col_u + k] = B[i, k]
        if not cholesky_solve_inplace(M[:n_base, :n_base].copy(), X):
            raise ValueError("the base block of the mass matrix is not positive definite")
        for i in range(n_base):
            for c in range(nz):
                Q[i, c] = X[i, c]
            q0[i] = X[i, nz]
    q_rows = n_base if joints_hard else nv  # Q's rows below are zero (q̈_j fixed)
    for r in range(n):
        row = n_base + r
        s = h[row]
        for k in range(nv):
            s += M[row, k] * q0[k]
        t0[r] = s
        for c in range(nz):
            s = 0.0
            for k in range(q_rows):
                s += M[row, k] * Q[k, c]
            T[r, c] = s
        for k in range(nu):
            T[r, col_u + k] -= B[row, k]


@njit(cache=True, nogil=True)
def add_quadratic(
    P: FloatArray, p: FloatArray, AQ: FloatArray, r0: FloatArray, w: FloatArray
) -> None:
    """P += 2 AQᵀ diag(w) AQ (upper triangle only) and p += 2 AQᵀ (w r0): the term
    ‖AQ z + r0‖²_w; rows of zero weight and zero entries are skipped."""
    rows, nz = AQ.shape
    for r in range(rows):
        if w[r] == 0.0:
            continue
        for i in range(nz):
            a = 2.0 * w[r] * AQ[r, i]
            if a == 0.0:
                continue
            p[i] += a * r0[r]
            for j in range(i, nz):
                P[i, j] += a * AQ[r, j]


@njit(cache=True, nogil=True)
def times_q(
    J: FloatArray, Q: FloatArray, q0: FloatArray, a: FloatArray, q_rows: int
) -> tuple[FloatArray, FloatArray]:
    """(J Q, J q0 − a): a task A q̈ − a in z; rows of Q from ``q_rows`` on are zero."""
    rows, nv = J.shape
    nz = Q.shape[1]
    JQ = np.zeros((rows, nz))
    r0 = np.empty(rows)
    for r in range(rows):
        s = -a[r]
        for k in range(nv):
            s += J[r, k] * q0[k]
            if k < q_rows:
                for c in range(nz):
                    JQ[r, c] += J[r, k] * Q[k, c]
        r0[r] = s
    return JQ, r0


@njit(cache=True, nogil=True)
def shift_to_unconstrained(
    P: FloatArray, p: FloatArray, A: FloatArray, b: FloatArray, z_hat: FloatArray
) -> bool:
    """z_hat = −P⁻¹ p; then b −= A z_hat and p = 0 (the QP in d = z − z_hat). When P is only
    semidefinite (a zero weight), z_hat = 0 and nothing changes; returns whether it shifted."""
    nz = P.shape[0]
    X = np.empty((nz, 1))
    for i in range(nz):
        X[i, 0] = -p[i]
    if not cholesky_solve_inplace(P.copy(), X):
        z_hat[:] = 0.0
        return False
    for i in range(nz):
        z_hat[i] = X[i, 0]
        p[i] = 0.0
    for r in range(A.shape[0]):
        s = 0.0
        for c in range(nz):
            s += A[r, c] * z_hat[c]
        b[r] -= s
    return True


@njit(cache=True, nogil=True)
def unconstrained_point(
    P: FloatArray,
    A: FloatArray,
    b: FloatArray,
    n_eq: int,
    n_ineq: int,
    n_soc: int,
    margin: float,
    d: FloatArray,
) -> bool:
    """The shifted QP's optimum when no inequality binds: into ``d``, and whether it is that.

    The QP after :func:`shift_to_unconstrained`: minimise ½ dᵀPd subject to the equality rows
    A[:n_eq] d = b[:n_eq], the inequality rows A d ≤ b and the second-order cones (4 rows each,
    s = b − A d, s₀ ≥ ‖s₁…₃‖) that follow. ``d`` becomes the minimiser under the equality rows
    alone: 0 without any, else P⁻¹Eᵀ(E P⁻¹ Eᵀ)⁻¹ e. Returns True when it is inside every
    inequality row and every cone by more than ``margin`` (then, the QP being convex, it is the
    QP's optimum and no limit is active); False otherwise, or when P or E P⁻¹ Eᵀ is not
    positive definite (``d`` is then unspecified).
    """
    nz = P.shape[0]
    d[:] = 0.0
    if n_eq:
        X = np.ascontiguousarray(A[:n_eq].T)  # (nz, n_eq) → P⁻¹ Eᵀ
        if not cholesky_solve_inplace(P.copy(), X):
            return False
        S = np.empty((n_eq, n_eq))
        for i in range(n_eq):
            for j in range(n_eq):
                s = 0.0
                for c in range(nz):
                    s += A[i, c] * X[c, j]
                S[i, j] = s
        y = np.empty((n_eq, 1))
        for i in range(n_eq):
            y[i, 0] = b[i]
        if not cholesky_solve_inplace(S, y):
            return False  # dependent equality rows: left to the backend
        for c in range(nz):
            s = 0.0
            for i in range(n_eq):
                s += X[c, i] * y[i, 0]
            d[c] = s
    moved = n_eq > 0  # else d = 0: the slacks are b itself
    for r in range(n_eq, n_eq + n_ineq):
        s = b[r]
        if moved:
            for c in range(nz):
                s -= A[r, c] * d[c]
        if not s > margin:
            return False
    r0 = n_eq + n_ineq
    slack = np.empty(4)
    for k in range(n_soc):
        for j in range(4):
            s = b[r0 + 4 * k + j]
            if moved:
                for c in range(nz):
                    s -= A[r0 + 4 * k + j, c] * d[c]
            slack[j] = s
        if not slack[0] - np.sqrt(slack[1] ** 2 + slack[2] ** 2 + slack[3] ** 2) > margin:
            return False
    return True


@njit(cache=True, nogil=True)
def expand(
    d: FloatArray,
    z_hat: FloatArray,
    Q: FloatArray,
    q0: FloatArray,
    T: FloatArray,
    t0: FloatArray,
    col_u: int,
    x: FloatArray,
) -> None:
    """The full x = (q̈, τ, u) of the condensed solution z = z_hat + d, into ``x``."""
    nv, nz = Q.shape
    n = T.shape[0]
    z = np.empty(nz)
    for c in range(nz):
        z[c] = z_hat[c] + d[c]
    for k in range(nv):
        s = q0[k]
        for c in range(nz):
            s += Q[k, c] * z[c]
        x[k] = s
    for k in range(n):
        s = t0[k]
        for c in range(nz):
            s += T[k, c] * z[c]
        x[nv + k] = s
    for c in range(col_u, nz):
        x[nv + n + c - col_u] = z[c]


@njit(cache=True, nogil=True)
def fill_condensed(
    M: FloatArray,
    h: FloatArray,
    B: FloatArray,
    J_ee: FloatArray,
    targets: tuple[FloatArray, FloatArray, FloatArray],
    task_weights: tuple[FloatArray, FloatArray, FloatArray],
    w_torque: FloatArray,
    eps: float,
    layout: tuple[int, int, bool, int, int, int],
    tau_min: FloatArray,
    tau_max: FloatArray,
    P_static: FloatArray,
    b_static: FloatArray,
    P: FloatArray,
    p: FloatArray,
    A: FloatArray,
    b: FloatArray,
    work: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
) -> bool:
    """One step of the condensed QP into the preallocated P, p, A, b (thrust rows already in A).

    ``targets`` = (a_base (6 or 0), a_ee (3; J̇q̇ already subtracted), a_joints (n)) and
    ``task_weights`` their weights in the cost (zeros: a task that is hard or off this step);
    ``layout`` = (n_base, col_u, joints_hard, row_base, row_ee, row_tau) with −1 for a hard-task
    row block that does not exist; ``work`` = (Q, q0, T, t0, z_hat) (written). The cost is
    Σ ‖A_k q̈ − a_k‖²_W + τᵀW1τ + ε‖q̈‖² + the constant W2 diagonal of ``P_static``; then the
    shift to the unconstrained minimiser (:func:`shift_to_unconstrained`, whose flag it returns).
    """
    n_base, col_u, joints_hard, row_base, row_ee, row_tau = layout
    a_base, a_ee, a_joints = targets
    w_base, w_ee, w_joints = task_weights
    Q, q0, T, t0, z_hat = work
    nv, nz = M.shape[0], P.shape[0]
    n = nv - n_base
    condense_dynamics(M, h, B, n_base, col_u, joints_hard, a_joints, Q, q0, T, t0)
    q_rows = n_base if joints_hard else nv  # Q's rows below are zero (q̈_j fixed)
    P[:, :] = P_static
    p[:] = 0.0
    add_quadratic(P, p, T, t0, w_torque)
    add_quadratic(P, p, Q[:q_rows], q0[:q_rows], np.full(q_rows, eps))
    if n_base:
        add_quadratic(P, p, Q[:n_base], q0[:n_base] - a_base, w_base)
    if not joints_hard:  # hard: zero rows and zero weights
        add_quadratic(P, p, Q[n_base:], q0[n_base:] - a_joints, w_joints)
    JQ, r_ee = times_q(J_ee, Q, q0, a_ee, q_rows)
    add_quadratic(P, p, JQ, r_ee, w_ee)
    for i in range(nz):  # the lower triangle from the upper one
        for j in range(i + 1, nz):
            P[j, i] = P[i, j]
    b[:] = b_static
    if row_base >= 0:
        for r in range(n_base):
            for c in range(nz):
                A[row_base + r, c] = Q[r, c]
            b[row_base + r] = a_base[r] - q0[r]
    if row_ee >= 0:
        for r in range(3):
            for c in range(nz):
                A[row_ee + r, c] = JQ[r, c]
            b[row_ee + r] = -r_ee[r]
    for r in range(n):
        for c in range(nz):
            A[row_tau + r, c] = T[r, c]
            A[row_tau + n + r, c] = -T[r, c]
        b[row_tau + r] = tau_max[r] - t0[r]
        b[row_tau + n + r] = t0[r] - tau_min[r]
    return shift_to_unconstrained(P, p, A, b, z_hat)


@njit(cache=True, nogil=True)
def flight_objective(
    qdd: FloatArray,
    tau: FloatArray,
    magnitude: FloatArray,
    w_torque: FloatArray,
    w_thrust: FloatArray,
    eps: float,
    n_base: int,
    J_ee: FloatArray,
    targets: tuple[FloatArray, FloatArray, FloatArray],
    task_weights: tuple[FloatArray, FloatArray, FloatArray],
) -> float:
    """The flight ID's cost at a returned point: τᵀW1τ + Σ W2_i ‖f_i‖² + ε‖q̈‖² + the soft
    tasks' Σ ‖A_k q̈ − a_k‖²_W (``task_weights`` zero for hard or absent tasks)."""
    a_base, a_ee, a_joints = targets
    w_base, w_ee, w_joints = task_weights
    out = 0.0
    for k in range(tau.shape[0]):
        out += w_torque[k] * tau[k] * tau[k]
    for i in range(magnitude.shape[0]):
        out += w_thrust[i] * magnitude[i] * magnitude[i]
    for k in range(qdd.shape[0]):
        out += eps * qdd[k] * qdd[k]
    for r in range(n_base):
        e = qdd[r] - a_base[r]
        out += w_base[r] * e * e
    for r in range(a_joints.shape[0]):
        e = qdd[n_base + r] - a_joints[r]
        out += w_joints[r] * e * e
    for r in range(3):
        s = -a_ee[r]
        for k in range(qdd.shape[0]):
            s += J_ee[r, k] * qdd[k]
        out += w_ee[r] * s * s
    return out
