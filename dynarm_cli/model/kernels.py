"""Compiled (numba) assembly of B(q) from the rotor-frame Jacobians Pinocchio returns.

Replaces stacking, slicing, scaling and adding per rotor (five numpy calls and a copy of all
Jacobians, ~1 µs each) by one compiled loop. ``cache=True``: compiled once per machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@njit(cache=True, nogil=True)
def thrust_map_from_jacobians(
    jacobians_rotor_local: tuple[FloatArray, ...], sigma: FloatArray
) -> FloatArray:
    """B(q) (Nq, Nr), column i = ``J_i[2] + σ_i J_i[5]``.

    ``jacobians_rotor_local``: one 6×Nq Jacobian per rotor, of the rotor frame in that frame
    (rows [v; ω]); ``sigma``: counter-torque coefficients [m].
    """
    nr = len(jacobians_rotor_local)
    nq = jacobians_rotor_local[0].shape[1]
    B = np.empty((nq, nr))
    for i in range(nr):
        J = jacobians_rotor_local[i]
        s = sigma[i]
        for k in range(nq):
            B[k, i] = J[2, k] + s * J[5, k]
    return B


@njit(cache=True, nogil=True)
def symmetric_from_upper(M: FloatArray) -> FloatArray:
    """A copy of ``M`` with its strict lower triangle mirrored from the upper one (``crba`` fills
    only the upper triangle)."""
    n = M.shape[0]
    out = np.empty((n, n))
    for r in range(n):
        for c in range(n):
            out[r, c] = M[r, c] if c >= r else M[c, r]
    return out


@njit(cache=True, nogil=True)
def vector_thrust_terms(
    jacobians_rotor_local: tuple[FloatArray, ...],
    sigma: FloatArray,
    rot_world_rotor: FloatArray,
    rot_world_parent: FloatArray,
    nominal_axis_parent: FloatArray,
    roll_axis_parent: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray]:
    """(B_vector (nv, 3 Nr), rotor axes, nominal axes, roll axes (Nr, 3), world frame).

    ``B_i = (J_i[:3] + σ_i J_i[3:])ᵀ R_WRᵀ`` (model/floating.py); ``rot_world_rotor`` /
    ``rot_world_parent``: R_WR and R_WP per rotor (Nr, 3, 3); the axes are R_WR ẑ,
    R_WP n_parent and R_WP roll_parent.
    """
    nr = len(jacobians_rotor_local)
    nv = jacobians_rotor_local[0].shape[1]
    B = np.empty((nv, 3 * nr))
    axis, nominal, roll = np.empty((nr, 3)), np.empty((nr, 3)), np.empty((nr, 3))
    for i in range(nr):
        J, s, R = jacobians_rotor_local[i], sigma[i], rot_world_rotor[i]
        for k in range(nv):
            a0 = J[0, k] + s * J[3, k]
            a1 = J[1, k] + s * J[4, k]
            a2 = J[2, k] + s * J[5, k]
            for c in range(3):  # (Aᵀ R_WRᵀ)[k, c] = Σ_j A[j, k] R_WR[c, j]
                B[k, 3 * i + c] = a0 * R[c, 0] + a1 * R[c, 1] + a2 * R[c, 2]
        P = rot_world_parent[i]
        for c in range(3):
            axis[i, c] = R[c, 2]
            nominal[i, c] = (
                P[c, 0] * nominal_axis_parent[i, 0]
                + P[c, 1] * nominal_axis_parent[i, 1]
                + P[c, 2] * nominal_axis_parent[i, 2]
            )
            roll[i, c] = (
                P[c, 0] * roll_axis_parent[i, 0]
                + P[c, 1] * roll_axis_parent[i, 1]
                + P[c, 2] * roll_axis_parent[i, 2]
            )
    return B, axis, nominal, roll
