"""QP backend selection and per-backend tolerances.

Any backend qpsolvers has installed can solve the ID QP. Their defaults differ by orders of
magnitude in accuracy (OSQP's defaults are off by up to ~0.35 N on the paper's task), so dynarm sets
tolerances per backend such that all of them agree on λ to 1e-4 N (tested in
``tests/test_id_qp.py``). Scenario ``id.solver_options`` override these. Tighter clarabel gaps
(1e-11) end in "AlmostSolved"; HiGHS' QP solver ends the full form (with equality rows) in
``kSolveError`` while returning the correct primal point, which the ID then accepts only after
checking it (status ``unverified``; see :mod:`dynarm_cli.control.id_qp`).
"""

from __future__ import annotations

from typing import Any

import qpsolvers

from dynarm_cli.errors import SolverNotAvailableError

#: Backend options used unless the scenario overrides them.
SOLVER_DEFAULTS: dict[str, dict[str, float | int | bool]] = {
    "daqp": {},
    "quadprog": {},
    "osqp": {"eps_abs": 1e-10, "eps_rel": 1e-10, "max_iter": 400000, "polishing": False},
    "proxqp": {"eps_abs": 1e-11, "eps_rel": 0.0, "max_iter": 100000},
    "clarabel": {"tol_gap_abs": 1e-10, "tol_gap_rel": 1e-10, "tol_feas": 1e-10},
    "highs": {
        "primal_feasibility_tolerance": 1e-9,
        "dual_feasibility_tolerance": 1e-9,
    },
}


#: Active-set backends whose solution is exact (no polishing needed).
EXACT_SOLVERS = frozenset({"daqp", "quadprog", "qpoases"})


def installed_solvers() -> list[str]:
    """Names of the QP backends qpsolvers can use here, sorted."""
    return sorted(qpsolvers.available_solvers)


def check_solver(name: str) -> None:
    """Raise :class:`SolverNotAvailableError` unless ``name`` is an installed backend."""
    if name in qpsolvers.available_solvers:
        return
    installed = ", ".join(installed_solvers()) or "none"
    raise SolverNotAvailableError(
        f"id.solver: QP backend '{name}' is not installed (installed: {installed}); "
        f"install it with: pip install 'qpsolvers[{name}]'"
    )


def solver_options(name: str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Backend options: dynarm's defaults for ``name`` updated by ``overrides``."""
    opts: dict[str, Any] = dict(SOLVER_DEFAULTS.get(name, {}))
    if overrides:
        opts.update(overrides)
    return opts
