"""Compiled (numba) per-step assembly of the flight ID's thrust rows (control/flight_qp.py).

One loop over the rotors writes every thrust-dependent row of the constraint matrix — the gimbal
equalities, f·n ≥ λ_min, the polyhedral facets turned into the world frame and the direction
cones — instead of a dozen small numpy calls per rotor (each ~1 µs: ``np.cross``, ``norm``,
slicing). The arithmetic is that of :func:`~dynarm_cli.control.flight_polytope.perpendicular_basis`
and ``FlightID``'s numpy reference fill (``tests/test_flight_fast.py`` checks both to 1e-12).
``cache=True``: compiled once per machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.control.flight_condense import flight_objective
from dynarm_cli.numerics import cholesky_solve_inplace

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@njit(cache=True, nogil=True)
def basis_into(axis: FloatArray, hint: FloatArray, use_hint: bool, out: FloatArray) -> None:
    """``out`` (3, 3) = perpendicular_basis(axis, hint if use_hint else None): columns [e1 e2 n]."""
    norm = np.sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2])
    n0, n1, n2 = axis[0] / norm, axis[1] / norm, axis[2] / norm
    e0 = e1 = e2 = 0.0
    if use_hint:
        d = hint[0] * n0 + hint[1] * n1 + hint[2] * n2
        e0, e1, e2 = hint[0] - d * n0, hint[1] - d * n1, hint[2] - d * n2
    if np.sqrt(e0 * e0 + e1 * e1 + e2 * e2) < 1e-9:
        a0, a1, a2 = abs(n0), abs(n1), abs(n2)
        k = 0
        if a1 < a0:
            k = 1
        if a2 < min(a0, a1):
            k = 2
        e0, e1, e2 = 0.0, 0.0, 0.0
        if k == 0:
            e0 = 1.0
        elif k == 1:
            e1 = 1.0
        else:
            e2 = 1.0
        d = e0 * n0 + e1 * n1 + e2 * n2
        e0, e1, e2 = e0 - d * n0, e1 - d * n1, e2 - d * n2
    en = np.sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    e0, e1, e2 = e0 / en, e1 / en, e2 / en
    out[0, 0], out[1, 0], out[2, 0] = e0, e1, e2
    out[0, 1] = n1 * e2 - n2 * e1
    out[1, 1] = n2 * e0 - n0 * e2
    out[2, 1] = n0 * e1 - n1 * e0
    out[0, 2], out[1, 2], out[2, 2] = n0, n1, n2


@njit(cache=True, nogil=True)
def fill_thrust_rows(
    A: FloatArray,
    rotor_axis_world: FloatArray,
    nominal_axis_world: FloatArray,
    roll_axis_world: FloatArray,
    col_u: int,
    dir_row: IntArray,
    dir_count: IntArray,
    thrust_row: IntArray,
    facet_start: IntArray,
    facet_count: IntArray,
    facets: FloatArray,
    polyhedral: bool,
    soc_row: IntArray,
    cos_range: FloatArray,
    bases: FloatArray,
) -> None:
    """Write the thrust rows of the vector model into ``A`` for one state.

    Per rotor i (columns ``col_u + 3i`` …): ``dir_count[i]`` gimbal equalities at ``dir_row[i]``
    (1: the roll axis; 2: the two axes ⟂ the rotor axis); at ``thrust_row[i]`` the row −n_i
    (f·n ≥ λ_min), then in the polyhedral form either n_i (``facet_start[i]`` < 0: f·n ≤ λ_max)
    or the facets G_i (rows ``facet_start[i]`` … of ``facets``) in the world frame, G_i Eᵀ with
    E = ``bases[i]`` = perpendicular_basis(n_i, roll_i); at ``soc_row[i]`` ≥ 0 the direction
    cone's first row −n_i / cos α_i.
    """
    tmp = np.empty((3, 3))
    for i in range(nominal_axis_world.shape[0]):
        c = col_u + 3 * i
        r = dir_row[i]
        if dir_count[i] == 1:
            for j in range(3):
                A[r, c + j] = roll_axis_world[i, j]
        elif dir_count[i] == 2:
            basis_into(rotor_axis_world[i], rotor_axis_world[i], False, tmp)
            for j in range(3):
                A[r, c + j] = tmp[j, 0]
                A[r + 1, c + j] = tmp[j, 1]
        r = thrust_row[i]
        for j in range(3):
            A[r, c + j] = -nominal_axis_world[i, j]
        if polyhedral:
            if facet_start[i] < 0:
                for j in range(3):
                    A[r + 1, c + j] = nominal_axis_world[i, j]
            else:
                E = bases[i]
                basis_into(nominal_axis_world[i], roll_axis_world[i], True, E)
                for k in range(facet_count[i]):
                    g = facets[facet_start[i] + k]
                    for j in range(3):
                        A[r + 1 + k, c + j] = g[0] * E[j, 0] + g[1] * E[j, 1] + g[2] * E[j, 2]
        if soc_row[i] >= 0:
            for j in range(3):
                A[soc_row[i], c + j] = -nominal_axis_world[i, j] / cos_range[i]


@njit(cache=True, nogil=True)
def _dynamics_rows(
    M: FloatArray, h: FloatArray, gen: FloatArray, qdd: FloatArray, rows: FloatArray
) -> None:
    """rows = M q̈ + h − gen (loops: no BLAS call or allocation at this size)."""
    for r in range(M.shape[0]):
        s = h[r] - gen[r]
        for k in range(M.shape[1]):
            s += M[r, k] * qdd[k]
        rows[r] = s


@njit(cache=True, nogil=True)
def consistent_result(
    M: FloatArray,
    h: FloatArray,
    B: FloatArray,
    x: FloatArray,
    n_base: int,
    col_tau: int,
    col_u: int,
    vector: bool,
    rotor_axis_world: FloatArray,
    nominal_axis_world: FloatArray,
    qdd: FloatArray,
    tau: FloatArray,
    thrust: FloatArray,
    magnitude: FloatArray,
    along: FloatArray,
) -> tuple[float, float, float]:
    """The flight ID's consistency step on the backend's x = (q̈, τ, u), in place.

    Writes q̈ with its base block corrected so the base rows hold (M_bb δ = −r_base), τ from the
    joint rows, the thrust vectors (Nr, 3) (vector model: u; axis model: λ_i z_i) and their
    magnitudes, and ``along``: f_i·n_i (vector model) or λ_i (axis model). Returns (max |δ|, residual of the returned point, residual of the backend's
    point) [N, N·m].
    """
    nv, nu = M.shape[0], B.shape[1]
    gen = np.zeros(nv)
    for r in range(nv):
        s = 0.0
        for k in range(nu):
            s += B[r, k] * x[col_u + k]
        gen[r] = s
    for k in range(nv):
        qdd[k] = x[k]
    rows = np.empty(nv)
    _dynamics_rows(M, h, gen, qdd, rows)
    solver_residual = 0.0
    for r in range(nv):
        raw = rows[r] - (x[col_tau + r - n_base] if r >= n_base else 0.0)
        solver_residual = max(solver_residual, abs(raw))
    correction = 0.0
    if n_base:
        delta = np.empty((n_base, 1))
        for k in range(n_base):
            delta[k, 0] = -rows[k]
        if not cholesky_solve_inplace(M[:n_base, :n_base].copy(), delta):
            raise ValueError("the base block of the mass matrix is not positive definite")
        for k in range(n_base):
            qdd[k] += delta[k, 0]
            correction = max(correction, abs(delta[k, 0]))
        _dynamics_rows(M, h, gen, qdd, rows)
    residual = 0.0
    for r in range(nv):
        if r < n_base:
            residual = max(residual, abs(rows[r]))
        else:
            tau[r - n_base] = rows[r]
    for i in range(thrust.shape[0]):
        for j in range(3):
            if vector:
                thrust[i, j] = x[col_u + 3 * i + j]
            else:
                thrust[i, j] = x[col_u + i] * rotor_axis_world[i, j]
        magnitude[i] = np.sqrt(thrust[i, 0] ** 2 + thrust[i, 1] ** 2 + thrust[i, 2] ** 2)
        if vector:
            n = nominal_axis_world[i]
            along[i] = thrust[i, 0] * n[0] + thrust[i, 1] * n[1] + thrust[i, 2] * n[2]
        else:
            along[i] = x[col_u + i]
    return correction, residual, solver_residual


@njit(cache=True, nogil=True)
def tight_facets(
    thrust: FloatArray,
    bases: FloatArray,
    facet_start: IntArray,
    facet_count: IntArray,
    facets: FloatArray,
    offsets: FloatArray,
    through_apex: NDArray[np.bool_],
    tol: float,
    out: NDArray[np.bool_],
) -> None:
    """``out`` (Nr, 2): whether a magnitude facet (column 0) or a direction facet (column 1) of
    rotor i's polytope binds within ``tol`` at its thrust: h − G (Eᵀ f) ≤ tol (E = ``bases[i]``)."""
    out[:, :] = False
    for i in range(thrust.shape[0]):
        if facet_start[i] < 0:
            continue
        E, f = bases[i], thrust[i]
        local = np.zeros(3)
        for c in range(3):
            local[c] = E[0, c] * f[0] + E[1, c] * f[1] + E[2, c] * f[2]
        for k in range(facet_count[i]):
            row = facet_start[i] + k
            g = facets[row]
            slack = offsets[row] - (g[0] * local[0] + g[1] * local[1] + g[2] * local[2])
            if slack <= tol:
                out[i, 1 if through_apex[row] else 0] = True


@njit(cache=True, nogil=True)
def limit_codes(
    tau: FloatArray,
    tau_min: FloatArray,
    tau_max: FloatArray,
    magnitude: FloatArray,
    along: FloatArray,
    thrust_min: FloatArray,
    thrust_max: FloatArray,
    slack: float,
    tol: float,
    joint: IntArray,
    rotor: IntArray,
) -> bool:
    """Whether the step is outside, and its joint codes (n,) and rotor codes (Nr,) into ``joint``
    and ``rotor``.

    ``outside``: a torque or a thrust magnitude leaves its limit by more than ``slack``. Codes:
    0 free, 1 at the upper limit (within ``tol``), 2 at the lower one (τ ≤ τ_min + tol; rotors:
    the component ``along`` the nominal axis ≤ λ_min + tol).
    """
    outside = False
    joint[:] = 0
    rotor[:] = 0
    for k in range(tau.shape[0]):
        if tau[k] > tau_max[k] + slack or tau[k] < tau_min[k] - slack:
            outside = True
        if tau[k] >= tau_max[k] - tol:
            joint[k] = 1
        elif tau[k] <= tau_min[k] + tol:
            joint[k] = 2
    for i in range(magnitude.shape[0]):
        if magnitude[i] > thrust_max[i] + slack:
            outside = True
        if magnitude[i] >= thrust_max[i] - tol:
            rotor[i] = 1
        elif along[i] <= thrust_min[i] + tol:
            rotor[i] = 2
    return outside


@njit(cache=True, nogil=True)
def finish_step(
    M: FloatArray,
    h: FloatArray,
    B: FloatArray,
    x: FloatArray,
    layout: tuple[int, int, int, bool, float, float],
    rotor_axis_world: FloatArray,
    nominal_axis_world: FloatArray,
    out: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray],
    codes: tuple[IntArray, IntArray, NDArray[np.bool_]],
    limits: tuple[FloatArray, FloatArray, FloatArray, FloatArray],
    tight_args: tuple[FloatArray, IntArray, IntArray, FloatArray, FloatArray, NDArray[np.bool_]],
    cost_weights: tuple[FloatArray, FloatArray, float],
    J_ee: FloatArray,
    targets: tuple[FloatArray, FloatArray, FloatArray],
    task_weights: tuple[FloatArray, FloatArray, FloatArray],
) -> tuple[float, float, float, bool, float, bool, bool]:
    """The whole result of a solved step in one call: :func:`consistent_result`,
    :func:`limit_codes`, :func:`tight_facets` and the cost
    (:func:`~dynarm_cli.control.flight_condense.flight_objective`).

    ``layout`` = (n_base, col_tau, col_u, vector, slack, tol); ``out`` = (q̈, τ, thrust,
    magnitude, along) and ``codes`` = (joint codes, rotor codes, tight facets (Nr, 2)), written;
    ``limits`` = (τ_min, τ_max, λ_min, λ_max); ``cost_weights`` = (W1, W2, ε). Returns
    (correction, residual, solver residual, outside, cost, whether any code or facet is set,
    whether every torque is off its limits (no joint code)).
    """
    n_base, col_tau, col_u, vector, slack, tol = layout
    qdd, tau, thrust, magnitude, along = out
    correction, residual, solver_residual = consistent_result(
        M, h, B, x, n_base, col_tau, col_u, vector, rotor_axis_world, nominal_axis_world,
        qdd, tau, thrust, magnitude, along,
    )  # fmt: skip
    tau_min, tau_max, thrust_min, thrust_max = limits
    joint, rotor, tight = codes
    outside = limit_codes(
        tau, tau_min, tau_max, magnitude, along, thrust_min, thrust_max, slack, tol, joint, rotor
    )
    bases, start, count, facets, offsets, apex = tight_args
    tight_facets(thrust, bases, start, count, facets, offsets, apex, tol, tight)
    w_torque, w_thrust, eps = cost_weights
    objective = flight_objective(
        qdd, tau, magnitude, w_torque, w_thrust, eps, n_base, J_ee, targets, task_weights
    )
    torques_inside = not joint.any()
    anything = not torques_inside or bool(rotor.any()) or bool(tight.any())
    return correction, residual, solver_residual, outside, objective, anything, torques_inside
