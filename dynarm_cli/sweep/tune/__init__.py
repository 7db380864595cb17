"""``dynarm tune``: choose the ID weights W1, W2 (paper eq. (3)) for a robot and task automatically.

The paper leaves the choice of W1 and W2 open (Sec. V-B, VI; its first future work is "a system
that automatically determines the optimization parameters"). :func:`tune` searches a per-joint W1
(skeleton joints; the vectoring joints keep the scenario's value) and a per-rotor W2, in
``log10`` space inside bounds, with a scipy optimiser (bounded Powell by default, Nelder–Mead, or
seeded differential evolution), and minimises a weighted objective (:data:`OBJECTIVES`):

- ``energy``: electrical energy [J] from the physical power model of the robot file
  (:class:`PowerModel`: rotors by momentum theory, joints by motor constants);
- ``peak_torque``: ``max_j max_t |τ_j| / τ_rated,j`` over the skeleton joints;
- ``thrust_margin``: ``min_i min_t (λ_max,i − λ_i) / λ_max,i`` (maximised: it enters with a minus);
- ``tracking_error``: max end-effector error [m] (the closed loop's in ``simulate`` mode).

Constraints (a point violating one is infeasible): the run completes, no flagged ID step, no
joint torque at its ID limit, no rotor at its maximum thrust, simulations: no saturated command,
and the tracking error within its bound. Table III's cases A–D and the scenario's own weights
are evaluated first (the search starts from the best feasible of them), so the tuned objective is
never worse than theirs. Every evaluation is kept (the search history); the same settings and
seed give the same history.

:func:`tune` writes nothing; :func:`write_tune_outputs` writes the JSON, the history (CSV, JSON),
a figure (SVG + PDF) and the tuned scenario.
"""

from __future__ import annotations

from dynarm_cli.sweep.tune.model import (
    DEFAULT_TRACKING_BOUND,
    INFEASIBLE_PENALTY,
    METHODS,
    OBJECTIVES,
    TuneEvaluation,
    TuneResult,
    TuneSettings,
    parse_objective,
    tune_settings,
)
from dynarm_cli.sweep.tune.outputs import (
    comparison_rows,
    history_rows,
    tune_figure,
    write_tune_outputs,
)
from dynarm_cli.sweep.tune.power import PowerModel
from dynarm_cli.sweep.tune.search import (
    energy_of_run,
    evaluate_weights,
    run_in_memory,
    tune,
    tuned_scenario,
    weighted_objective,
    with_weights,
)

__all__ = [
    "DEFAULT_TRACKING_BOUND",
    "INFEASIBLE_PENALTY",
    "METHODS",
    "OBJECTIVES",
    "PowerModel",
    "TuneEvaluation",
    "TuneResult",
    "TuneSettings",
    "comparison_rows",
    "energy_of_run",
    "evaluate_weights",
    "history_rows",
    "parse_objective",
    "run_in_memory",
    "tune",
    "tune_figure",
    "tune_settings",
    "tuned_scenario",
    "weighted_objective",
    "with_weights",
    "write_tune_outputs",
]
