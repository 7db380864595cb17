"""Small dense linear algebra shared by the compiled (numba) kernels of the control cycle.

The systems solved every cycle are tiny (the Nr×Nr ID Hessian, the 3×3 damped J Jᵀ), where a
LAPACK call's set-up and copies cost more than the arithmetic; one allocation-free Cholesky
solve serves them all.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@njit(cache=True, nogil=True)
def cholesky_solve_inplace(A: FloatArray, X: FloatArray) -> bool:
    """X ← A⁻¹ X for a symmetric positive definite A (n, n); X is (n, m). False if A is not
    positive definite (A and X are then unspecified).

    Only the lower triangle of A is read; it is overwritten with the Cholesky factor L (A = L Lᵀ).
    """
    n = A.shape[0]
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 0.0:
            return False
        d = math.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for c in range(X.shape[1]):
        for i in range(n):  # L y = x
            s = X[i, c]
            for k in range(i):
                s -= A[i, k] * X[k, c]
            X[i, c] = s / A[i, i]
        for i in range(n - 1, -1, -1):  # Lᵀ z = y
            s = X[i, c]
            for k in range(i + 1, n):
                s -= A[k, i] * X[k, c]
            X[i, c] = s / A[i, i]
    return True
