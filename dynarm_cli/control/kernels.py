"""Compiled (numba) kernel of the ID hot path: the unconstrained optimum and its limit check.

One call replaces about fifteen small numpy/LAPACK calls whose per-call overhead (~1 µs each)
dominated the online ID step for Nq ≈ 12-16, Nr ≈ 3-8. The arithmetic is the textbook one:

    H = Bᵀ W1 B + W2,   g = Bᵀ W1 rnea,   H = L Lᵀ (Cholesky),   λ* = H⁻¹ g,   τ* = rnea − B λ*

and the optimum of (3)-(4) without (5)-(6) is the QP's optimum exactly when every entry of
x* = [τ*; λ*] lies inside its limits. ``cache=True`` keeps the compiled code in ``__pycache__``
(or numba's user cache directory) so it is compiled once per machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.numerics import cholesky_solve_inplace

FloatArray = NDArray[np.float64]

#: Return codes of :func:`unconstrained_optimum`.
INSIDE, OUTSIDE, NOT_POSITIVE_DEFINITE = 0, 1, 2


def pack_parameters(w1: FloatArray, w2: FloatArray, lo: FloatArray, hi: FloatArray) -> FloatArray:
    """The constant inputs of :func:`unconstrained_optimum` as one (3, Nq + Nr) array.

    Rows: diagonal of diag(W1, W2), lower limits, upper limits of x = [τ; λ]. One array instead of
    four keeps the compiled call's argument-unboxing overhead down.
    """
    return np.ascontiguousarray(np.vstack([np.concatenate([w1, w2]), lo, hi]), dtype=np.float64)


@njit(cache=True, nogil=True)
def unconstrained_optimum(
    B: FloatArray, rnea: FloatArray, params: FloatArray, out: FloatArray
) -> tuple[int, float, float]:
    """(code, residual ‖rnea − τ − Bλ‖∞ [N·m], objective τᵀW1τ + λᵀW2λ); writes ``out``.

    ``B`` (Nq, Nr), ``rnea`` (Nq,) [N·m], ``params`` from :func:`pack_parameters`; ``out``
    (2 Nq + Nr,) receives [τ* [N·m]; λ* [N]; B λ* [N·m]]. ``code`` is INSIDE when x* = [τ*; λ*]
    meets every limit, OUTSIDE when it does not, NOT_POSITIVE_DEFINITE when the Cholesky
    factorisation of H fails (``out`` is then unspecified).
    """
    nq, nr = B.shape
    w = params[0]
    lo = params[1]
    hi = params[2]
    H = np.empty((nr, nr))
    thrust = out[nq : nq + nr]
    _normal_equations(B, rnea, w, H, thrust)
    if not cholesky_solve_inplace(H, thrust.reshape(nr, 1)):
        return NOT_POSITIVE_DEFINITE, np.inf, np.inf
    residual, objective = _torque_of_thrust(B, rnea, thrust, w, out[:nq], out[nq + nr :])
    code = INSIDE
    for j in range(nq + nr):
        v = out[j]
        if not lo[j] <= v <= hi[j]:
            code = OUTSIDE
    return code, residual, objective


@njit(cache=True, nogil=True)
def _normal_equations(
    B: FloatArray, rnea: FloatArray, w: FloatArray, H_out: FloatArray, g_out: FloatArray
) -> None:
    """H = Bᵀ W1 B + W2 (full, symmetric) and g = Bᵀ W1 rnea; ``w`` = [diag W1; diag W2]."""
    nq, nr = B.shape
    for i in range(nr):
        s = 0.0
        for k in range(nq):
            s += B[k, i] * w[k] * rnea[k]
        g_out[i] = s
        for j in range(i + 1):
            s = 0.0
            for k in range(nq):
                s += B[k, i] * w[k] * B[k, j]
            H_out[i, j] = s
            H_out[j, i] = s
        H_out[i, i] += w[nq + i]


@njit(cache=True, nogil=True)
def _torque_of_thrust(
    B: FloatArray,
    rnea: FloatArray,
    thrust: FloatArray,
    w: FloatArray,
    tau_out: FloatArray,
    tau_by_thrust_out: FloatArray,
) -> tuple[float, float]:
    """τ = rnea − Bλ and Bλ [N·m] into the outputs; (‖rnea − τ − Bλ‖∞ [N·m], τᵀW1τ + λᵀW2λ)."""
    nq, nr = B.shape
    residual = 0.0
    objective = 0.0
    for k in range(nq):
        s = 0.0
        for i in range(nr):
            s += B[k, i] * thrust[i]
        t = rnea[k] - s
        tau_by_thrust_out[k] = s
        tau_out[k] = t
        residual = max(residual, abs(rnea[k] - t - s))
        objective += w[k] * t * t
    for i in range(nr):
        objective += w[nq + i] * thrust[i] * thrust[i]
    return residual, objective


@njit(cache=True, nogil=True)
def joint_pd_torque(
    tau_ff: FloatArray,
    ff_mask: FloatArray,
    kp: FloatArray,
    kd: FloatArray,
    q_des: FloatArray,
    qd_des: FloatArray,
    q: FloatArray,
    qd: FloatArray,
    tau_limit: FloatArray,
    out: FloatArray,
) -> None:
    """Joint torque PD of Sec. IV-B with saturation, in one pass; writes ``out`` (2, Nq).

    ``out[0]`` = m ∘ τ_ff + Kp (q_des − q) + Kd (q̇_des − q̇) [N·m] (m: 1 where the feed-forward
    applies), ``out[1]`` the same clipped to ±``tau_limit`` [N·m].
    """
    for k in range(q.shape[0]):
        c = ff_mask[k] * tau_ff[k] + kp[k] * (q_des[k] - q[k]) + kd[k] * (qd_des[k] - qd[k])
        out[0, k] = c
        lim = tau_limit[k]
        out[1, k] = min(max(c, -lim), lim)


@njit(cache=True, nogil=True)
def reduced_qp_data(
    B: FloatArray,
    rnea: FloatArray,
    params: FloatArray,
    H_out: FloatArray,
    f_out: FloatArray,
    upper_out: FloatArray,
    lower_out: FloatArray,
) -> None:
    """The reduced-form QP in daqp's layout, written in place.

    H = 2 (Bᵀ W1 B + W2) (Nr, Nr), f = −2 Bᵀ W1 rnea (Nr,); the general-constraint rows of
    ``upper_out``/``lower_out`` (entries Nr …) become rnea − τ_min and rnea − τ_max [N·m] (the
    first Nr entries, the thrust bounds, are left as they are). ``params`` from
    :func:`pack_parameters`.
    """
    nq, nr = B.shape
    lo = params[1]
    hi = params[2]
    _normal_equations(B, rnea, params[0], H_out, f_out)
    for i in range(nr):
        f_out[i] *= -2.0
        for j in range(nr):
            H_out[i, j] *= 2.0
    for k in range(nq):
        upper_out[nr + k] = rnea[k] - lo[k]
        lower_out[nr + k] = rnea[k] - hi[k]


@njit(cache=True, nogil=True)
def reduced_qp_result(
    B: FloatArray,
    rnea: FloatArray,
    thrust: FloatArray,
    lam: FloatArray,
    params: FloatArray,
    active_tol: float,
    out: FloatArray,
) -> tuple[float, float, int]:
    """Everything :class:`IDResult` needs from daqp's reduced-form solution, in one pass.

    ``thrust`` λ [N] and ``lam`` (daqp's multipliers: Nr bounds, then the Nq rows B λ; > 0 at an
    upper, < 0 at a lower bound). Writes ``out`` (5 Nq + Nr,): τ = rnea − Bλ [N·m], Bλ [N·m],
    the multipliers of qpsolvers' G = [B; −B] rows (max(lam, 0), then max(−lam, 0)), and one code
    per entry of x = [τ; λ]: +1 within ``active_tol`` of its upper limit, −1 of its lower, else 0.
    Returns (residual ‖rnea − τ − Bλ‖∞ [N·m], objective τᵀW1τ + λᵀW2λ, number of active limits).
    """
    nq, nr = B.shape
    lo = params[1]
    hi = params[2]
    residual, objective = _torque_of_thrust(B, rnea, thrust, params[0], out[:nq], out[nq : 2 * nq])
    for k in range(nq):
        m = lam[nr + k]
        out[2 * nq + k] = max(m, 0.0)
        out[3 * nq + k] = max(-m, 0.0)
    n_active = 0
    for j in range(nq + nr):
        v = out[j] if j < nq else thrust[j - nq]
        code = 0.0
        if v >= hi[j] - active_tol:
            code = 1.0
        elif v <= lo[j] + active_tol:
            code = -1.0
        if code != 0.0:
            n_active += 1
        out[4 * nq + j] = code
    return residual, objective, n_active
