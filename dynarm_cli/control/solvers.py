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

import importlib.metadata
import re
from typing import Any

from dynarm_cli.control.qp_import import qpsolvers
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


#: qpsolvers extras that install a group of backends rather than the one they name.
_GROUP_EXTRAS = frozenset({"open-source-solvers", "wheels-only"})

#: What a backend name in a suggested command may look like (a pip extra name).
_EXTRA_NAME = re.compile(r"[a-z0-9][a-z0-9-]*")


def installable_backends() -> list[str]:
    """Backends qpsolvers installs as a pip extra (``pip install 'qpsolvers[name]'``), sorted.

    Read from qpsolvers' own package metadata, so the list follows the installed version.
    """
    try:
        extras = importlib.metadata.metadata("qpsolvers").get_all("Provides-Extra") or []
    except importlib.metadata.PackageNotFoundError:
        return []
    return sorted(e for e in extras if e not in _GROUP_EXTRAS and _EXTRA_NAME.fullmatch(e))


def check_solver(name: str) -> None:
    """Raise :class:`SolverNotAvailableError` unless ``name`` is an installed backend.

    The message suggests an install command only for a backend qpsolvers knows by that exact
    name; any other input is shown escaped (``repr``) and never placed in a command.
    """
    if name in qpsolvers.available_solvers:
        return
    installed = ", ".join(installed_solvers()) or "none"
    known = installable_backends()
    if name in known:
        hint = f"install it with: pip install 'qpsolvers[{name}]'"
    else:
        hint = (
            "not a qpsolvers backend; others are installed with pip install "
            f"'qpsolvers[<backend>]', <backend> one of: {', '.join(known) or 'none known'}"
        )
    raise SolverNotAvailableError(
        f"id.solver: QP backend {name!r} is not installed (installed: {installed}); {hint}"
    )


def solver_options(name: str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Backend options: dynarm's defaults for ``name`` updated by ``overrides``."""
    opts: dict[str, Any] = dict(SOLVER_DEFAULTS.get(name, {}))
    if overrides:
        opts.update(overrides)
    return opts
