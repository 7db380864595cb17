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
