"""``dynarm tune``: choose the ID weights W1, W2 (paper eq. (3)) for a robot and task automatically.

The paper leaves the choice of W1 and W2 open (Sec. V-B, VI): a large W2 makes the joints carry the
motion, a small W2 the rotors, and too small a W2 saturates a rotor. :func:`tune` searches the
thrust weight ``W2 = w · E`` over a log-spaced range and minimises a stated objective subject to
constraints, with W1 held at the scenario's value (Table III: ``1 · E``). Scaling W1 and W2 by the
same factor leaves the minimiser of eq. (3) unchanged, so for a scalar W1 only the ratio W2/W1
matters and fixing W1 loses nothing.

Objectives (:data:`OBJECTIVES`; smaller is better):

- ``peak_torque_ratio``: ``max_j max_t |τ_j(t)| / τ_rated,j`` over the skeleton joints
  (simulations: the applied torque).
- ``electric_power``: mean total electrical power [W] over the run,
  ``P(t) = Σ_i k_λ λ_i(t)^{3/2} + Σ_j R τ_j(t)² / K_t²`` — rotors by ideal momentum theory
  (``k_λ = 1 / (FM · η · sqrt(2 ρ A))``) and joint copper losses of the skeleton joints; the
  constants are :class:`PowerModel` (defaults below). The result also reports the energy [J].
- ``peak_thrust_ratio``: ``max_i max_t λ_i(t) / λ_max,i``.

Constraints (a point violating one is *infeasible*, whatever its objective):

- the run completes (no infeasible ID under ``on_infeasible: stop``, no divergence);
- no flagged (least-violation) step;
- no joint torque at a limit of the ID (``steps_at_limit == 0`` for every joint) and no rotor at
  its maximum thrust (``steps_at_max == 0``; an idle rotor at ``λ_min`` is not saturation);
- simulations: no torque or thrust command at its limit (``saturation.torque.command``,
  ``saturation.thrust.command`` are 0);
- end-effector tracking error ``max_t ‖p − p_target‖ <= max_tracking_error`` (default 1 mm for
  plans — the IK accuracy — and 10 mm for simulations).

Search: the objective at ``grid_points`` log-spaced W2 over ``bounds``, then (``refine``) a
bounded Brent search (``scipy.optimize.minimize_scalar``) on ``log10 W2`` between the neighbours
of the best feasible grid point, infeasible points counting as :data:`INFEASIBLE_PENALTY`. The
chosen W2 is the best feasible point evaluated. Every evaluation is kept (the searched curve).

:func:`tune` writes nothing; :func:`write_tune_outputs` writes the JSON, the curve as CSV, a figure
(SVG + PDF) and the tuned scenario.
"""

from __future__ import annotations

from dynarm_cli.sweep.tune.model import (
    DEFAULT_BOUNDS,
    DEFAULT_TRACKING_BOUND,
    INFEASIBLE_PENALTY,
    OBJECTIVES,
    PowerModel,
    TuneEvaluation,
    TuneResult,
)
from dynarm_cli.sweep.tune.outputs import curve_table, tune_figure, write_tune_outputs
from dynarm_cli.sweep.tune.search import evaluate_weights, run_in_memory, tune, tuned_scenario

__all__ = [
    "DEFAULT_BOUNDS",
    "DEFAULT_TRACKING_BOUND",
    "INFEASIBLE_PENALTY",
    "OBJECTIVES",
    "PowerModel",
    "TuneEvaluation",
    "TuneResult",
    "curve_table",
    "evaluate_weights",
    "run_in_memory",
    "tune",
    "tune_figure",
    "tuned_scenario",
    "write_tune_outputs",
]
