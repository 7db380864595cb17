"""Per-cycle checks of the simulated state (compiled: one call instead of six numpy calls)."""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]

#: :func:`check_state` result when every value is finite and inside its limits.
STATE_OK = -1
#: :func:`check_state` result when a position or velocity is not finite.
STATE_NOT_FINITE = -2


@njit(cache=True, nogil=True)
def check_state(q: FloatArray, qd: FloatArray, q_lower: FloatArray, q_upper: FloatArray) -> int:
    """STATE_OK, STATE_NOT_FINITE, or the index of the first joint outside [q_lower, q_upper].

    ``q`` [rad], ``qd`` [rad/s], limits [rad], all (Nq,).
    """
    for k in range(q.shape[0]):
        if not (math.isfinite(q[k]) and math.isfinite(qd[k])):
            return STATE_NOT_FINITE
    for k in range(q.shape[0]):
        if q[k] < q_lower[k] or q[k] > q_upper[k]:
            return k
    return STATE_OK
