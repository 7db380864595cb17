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
