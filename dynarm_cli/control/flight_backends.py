"""Backends of the flight ID (control/flight_qp.py): Clarabel built once, daqp's own API, qpsolvers;
and the labels of a solved step's binding limits.

The QP arrives as dense preallocated arrays with the equality rows first (``n_eq``), then the
inequality rows (``n_ineq``, A x ≤ b) and, for Clarabel, the second-order cones (4 rows each).
"""

from __future__ import annotations

from typing import Any

import clarabel
import daqp
import numpy as np
from numpy.typing import NDArray
from scipy import sparse

from dynarm_cli.control.qp_import import qpsolvers

FloatArray = NDArray[np.float64]


def build_clarabel(
    P: sparse.csc_matrix,
    q: FloatArray,
    A: sparse.csc_matrix,
    b: FloatArray,
    n_eq: int,
    n_ineq: int,
    n_soc: int,
    options: dict[str, Any],
) -> Any:
    """Clarabel's solver object for the structure of (P, A); later steps call its ``update``
    with the values only (the CSC pattern is fixed, so no zero may be dropped)."""
    cones: list[Any] = [clarabel.ZeroConeT(n_eq), clarabel.NonnegativeConeT(n_ineq)]
    cones += [clarabel.SecondOrderConeT(4) for _ in range(n_soc)]
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.presolve_enable = False
    settings.input_sparse_dropzeros = False
    for key, value in options.items():
        setattr(settings, key, value)
    return clarabel.DefaultSolver(P, q, A, b, cones, settings)


def solve_daqp(
    P: FloatArray,
    q: FloatArray,
    A: FloatArray,
    b: FloatArray,
    n_eq: int,
    lower: FloatArray,
    sense: NDArray[np.intc],
    options: dict[str, Any],
) -> FloatArray | None:
    """The QP through daqp's own API (dense): rows ``:n_eq`` equalities (sense 5), the rest
    ``A x ≤ b``; ``lower`` is −1e30 on the inequality rows and is overwritten on the equality
    rows. None when daqp finds no solution."""
    if n_eq:
        lower[:n_eq] = b[:n_eq]
    x, _, exitflag, _ = daqp.solve(P, q, A, b, lower, sense, **options)
    return None if exitflag <= 0 else np.asarray(x, dtype=float)


def solve_qpsolvers(
    P: FloatArray,
    q: FloatArray,
    A: FloatArray,
    b: FloatArray,
    n_eq: int,
    n_ineq: int,
    solver: str,
    options: dict[str, Any],
) -> tuple[FloatArray | None, bool]:
    """The QP through qpsolvers: (x or None, whether the backend reports an optimum)."""
    ne, ni = n_eq, n_ineq
    problem = qpsolvers.Problem(
        P, q, G=A[ne : ne + ni], h=b[ne : ne + ni], A=A[:ne], b=b[:ne]
    )  # fmt: skip
    sol = qpsolvers.solve_problem(problem, solver=solver, **options)
    if sol.x is None or not sol.x.size or not np.all(np.isfinite(sol.x)):
        return None, False
    return np.asarray(sol.x, dtype=float), bool(sol.found)


_CODE = ("", "max", "min")  # the codes of flight_kernels.limit_codes


def active_labels(
    joint_labels: tuple[str, ...],
    rotor_names: list[str],
    joint_code: NDArray[np.int64],
    rotor_code: NDArray[np.int64],
    tight: NDArray[np.bool_] | None,
    cone_gimbal: list[bool],
    magnitude: FloatArray,
    along: FloatArray,
    cos_range: FloatArray,
    tol: float,
) -> tuple[str, ...]:
    """``tau.<joint>:max|min``, ``thrust.<rotor>:max|min``, ``gimbal.<rotor>:range`` in order.

    ``joint_code``/``rotor_code``: :func:`limit_codes`' codes (1 max, 2 min); ``tight``: the
    polyhedral form's binding facets per rotor (columns: magnitude, direction), None in the cone
    form (rotors without a polytope: all False); ``cone_gimbal[i]``: rotor i's direction is a
    cone (cone form, vector model, gimbal range < π/2),
    binding when f·n ≤ ‖f‖ cos α + tol.
    """
    codes = joint_code.tolist()
    out = [f"{joint_labels[k]}:{_CODE[c]}" for k, c in enumerate(codes) if c]
    rotor = rotor_code.tolist()
    if tight is None and not any(rotor) and not any(cone_gimbal):
        return tuple(out)  # nothing binds on the rotors (the common step): no per-rotor loop
    tight_rows = None if tight is None else tight.tolist()
    mags, alongs, cosines = magnitude.tolist(), along.tolist(), cos_range.tolist()
    for i, name in enumerate(rotor_names):
        label = f"thrust.{name}"
        if rotor[i]:
            out.append(f"{label}:{_CODE[rotor[i]]}")
        if tight_rows is not None:
            if tight_rows[i][0] and rotor[i] != 1:
                out.append(f"{label}:max")
            if tight_rows[i][1] and mags[i] > tol:
                out.append(f"gimbal.{name}:range")
        elif cone_gimbal[i] and mags[i] > tol and alongs[i] <= mags[i] * cosines[i] + tol:
            out.append(f"gimbal.{name}:range")
    return tuple(out)
