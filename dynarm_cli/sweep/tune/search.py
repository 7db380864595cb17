"""The search of ``dynarm tune``: run a scenario per thrust weight, score it, refine the best.

Each run is a :class:`~dynarm_cli.runs.dataset.Dataset` (the log through the dynarm adapter,
:func:`~dynarm_cli.runs.sources.dynarm.dataset_from_log`). Scores come from its typed summary
(:func:`~dynarm_cli.metrics.summary.summarize`: peaks, ratios, saturation, tracking) and its
electrical power (:func:`_power`); see the package docstring for the objectives, constraints and
search.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli.errors import DynarmError
from dynarm_cli.scenario import Scenario, parse_scenario
from dynarm_cli.sweep.errors import TuneError
from dynarm_cli.sweep.tune.model import (
    DEFAULT_BOUNDS,
    DEFAULT_TRACKING_BOUND,
    INFEASIBLE_PENALTY,
    OBJECTIVES,
    PowerModel,
    TuneEvaluation,
    TuneResult,
)

if TYPE_CHECKING:
    from dynarm_cli.metrics.summary import RunSummary
    from dynarm_cli.runs.dataset import Dataset


def run_in_memory(s: Scenario, mode: str) -> Dataset:
    """Plan or simulate ``s`` and return the run in memory (no file), through the dynarm
    adapter."""
    from dynarm_cli.log.records import LogData, StepRecord
    from dynarm_cli.runs.sources.dynarm import dataset_from_log

    records: list[StepRecord] = []
    if mode == "simulate":
        from dynarm_cli.pipeline.simulate import prepare_simulation, run_simulation

        meta = prepare_simulation(s)
        run_simulation(s, records.append)
    else:
        from dynarm_cli.pipeline.plan import prepare_plan, run_plan

        meta = prepare_plan(s)
        run_plan(s, records.append)
    return dataset_from_log(LogData.from_records(meta, records))


Runner = Callable[[Scenario, str], "Dataset"]
"""Runs a scenario in a mode and returns the run (default :func:`run_in_memory`)."""


def _with_w2(s: Scenario, w2: float) -> Scenario:
    """``s`` with ``id.weights = {torque: W1 of s, thrust: w2}`` (and ``id.case`` cleared)."""
    data = s.spec_dict()
    w1, _ = s.weights_resolved()
    torque = list(w1) if isinstance(w1, tuple) else w1
    data["id"] = {**data["id"], "case": None, "weights": {"torque": torque, "thrust": float(w2)}}
    return parse_scenario(data, s.source, s.base_dir)


def _power(
    run: Dataset, summary: RunSummary, mode: str, power: PowerModel
) -> tuple[float | None, float | None]:
    """Mean electrical power [W] and energy [J] of one run (:class:`PowerModel`).

    Thrust is the ID's (``thrust_id``) and torque the ID's (``tau``) over the skeleton joints (as
    the summary groups them); simulations use the applied thrust (``thrust_applied``) and torque
    (``tau_meas``). The energy is the mean power times the time the run's rows stand for
    (:meth:`~dynarm_cli.runs.dataset.Dataset.dt`). ``None`` for an empty run; the energy is
    ``None`` for a single row, whose duration is unknown.
    """
    if run.n_steps == 0:
        return None, None
    skeleton = [name for name, j in summary.joints.items() if j.group == "skeleton"]
    sim = mode == "simulate"
    tau_name = "tau_meas" if sim and run.has("tau_meas") else "tau"
    lam_name = "thrust_applied" if sim and run.has("thrust_applied") else "thrust_id"
    p = power.power(run.get(lam_name, run.rotor_names), run.get(tau_name, skeleton))
    mean = float(np.mean(p))
    return mean, mean * float(np.sum(run.dt())) if run.n_steps > 1 else None


def _violations(summary: RunSummary, mode: str, bound: float) -> list[str]:
    """The constraints a run violates (see the module docstring)."""
    out: list[str] = []
    totals = summary.totals
    if totals.flagged_steps:
        out.append(f"{totals.flagged_steps} flagged ID step(s)")
    at_limit = [n for n, j in summary.joints.items() if j.steps_at_limit]
    if at_limit:
        out.append("joint torque at its limit: " + ", ".join(at_limit))
    at_max = [n for n, r in summary.rotors.items() if r.steps_at_max]
    if at_max:
        out.append("rotor thrust at its maximum: " + ", ".join(at_max))
    if mode == "simulate":
        sat = summary.saturation
        for what, count in (("torque", sat.torque.command), ("thrust", sat.thrust.command)):
            if count:
                out.append(f"{count} step(s) with a saturated {what} command")
    error = _tracking_error(summary, mode)
    if error is not None and error > bound:
        out.append(f"tracking error {1e3 * error:.3g} mm > {1e3 * bound:.3g} mm")
    return out


def _tracking_error(summary: RunSummary, mode: str) -> float | None:
    """Max end-effector error [m]: closed loop (simulations) or of the plan."""
    if mode == "simulate":
        return summary.tracking.ee_pos_error_max if summary.tracking is not None else None
    return summary.totals.max_ee_pos_error


def evaluate_weights(
    s: Scenario,
    w2: float,
    *,
    objective: str = "peak_torque_ratio",
    mode: str = "plan",
    max_tracking_error: float | None = None,
    power: PowerModel | None = None,
    stage: str = "grid",
    runner: Runner = run_in_memory,
) -> TuneEvaluation:
    """Run ``s`` with ``W2 = w2 · E`` (W1 as in ``s``) and score it.

    A run that raises a :class:`~dynarm_cli.errors.DynarmError` (infeasible ID, divergence) is an
    infeasible evaluation with ``error`` set.
    """
    from dynarm_cli.metrics.summary import summarize

    _check_objective(objective)
    power = power or PowerModel()
    bound = DEFAULT_TRACKING_BOUND[mode] if max_tracking_error is None else max_tracking_error
    try:
        run = runner(_with_w2(s, w2), mode)
    except DynarmError as exc:
        message = " ".join(str(exc).split())
        return TuneEvaluation(
            w2=w2,
            stage=stage,
            feasible=False,
            objective=None,
            violations=(f"run failed: {type(exc).__name__}",),
            error=message,
        )
    summary = summarize(run)
    mean_power, energy = _power(run, summary, mode, power)
    candidates = {
        "peak_torque_ratio": summary.peak_skeleton_tau_ratio_rated(),
        "peak_thrust_ratio": summary.peak_thrust_ratio(),
        "electric_power": mean_power,
    }
    violations = _violations(summary, mode, bound)
    if not summary.complete:
        violations.append("incomplete run")
    error = _tracking_error(summary, mode)
    return TuneEvaluation(
        w2=w2,
        stage=stage,
        feasible=not violations,
        objective=candidates[objective],
        violations=tuple(violations),
        peak_torque_ratio=candidates["peak_torque_ratio"],
        peak_skeleton_abs_tau=summary.peak_skeleton_abs_tau(),
        max_thrust=summary.max_thrust_used(),
        peak_thrust_ratio=candidates["peak_thrust_ratio"],
        mean_power=mean_power,
        energy=energy,
        tracking_error=error,
    )


def _check_objective(objective: str) -> None:
    """Reject an unknown objective."""
    if objective not in OBJECTIVES:
        raise TuneError(
            f"--objective: unknown objective {objective!r} (allowed: {', '.join(OBJECTIVES)})"
        )


def tune(
    s: Scenario,
    objective: str = "peak_torque_ratio",
    *,
    mode: str = "plan",
    bounds: tuple[float, float] = DEFAULT_BOUNDS,
    grid_points: int = 11,
    refine: bool = True,
    refine_evaluations: int = 8,
    xatol: float = 0.02,
    max_tracking_error: float | None = None,
    power: PowerModel | None = None,
    runner: Runner = run_in_memory,
    progress: Callable[[TuneEvaluation], None] | None = None,
) -> TuneResult:
    """Choose W2 (W1 held) minimising ``objective`` subject to the constraints.

    Args:
        s: the scenario (robot, task, ID settings).
        objective: one of :data:`OBJECTIVES`.
        mode: ``"plan"`` (open-loop ID) or ``"simulate"`` (closed loop in DART).
        bounds: ``(low, high)`` of W2, ``0 < low < high``.
        grid_points: log-spaced W2 values of the coarse search (>= 2).
        refine: refine around the best feasible grid point with a bounded Brent search on
            ``log10 W2``.
        refine_evaluations: most evaluations of the refinement.
        xatol: refinement tolerance on ``log10 W2`` (0.02: 5 %).
        max_tracking_error: end-effector error bound [m]; ``None``: :data:`DEFAULT_TRACKING_BOUND`.
        power: constants of the ``electric_power`` objective (default :class:`PowerModel`).
        runner: runs one scenario (default :func:`run_in_memory`; tests may pass a stub).
        progress: called after every evaluation.

    Returns:
        A :class:`TuneResult`; ``w2`` is ``None`` when no evaluated weight is feasible.

    Raises:
        TuneError: unknown objective or mode, bad bounds or grid size.
    """
    _check_objective(objective)
    if mode not in ("plan", "simulate"):
        raise TuneError(f"--mode: invalid value {mode!r} (allowed: plan, simulate)")
    low, high = (float(b) for b in bounds)
    if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
        raise TuneError(f"--bounds: must satisfy 0 < low < high, got {low!r}, {high!r}")
    if grid_points < 2:
        raise TuneError(f"--grid-points: must be >= 2, got {grid_points}")
    power = power or PowerModel()
    bound = DEFAULT_TRACKING_BOUND[mode] if max_tracking_error is None else max_tracking_error
    evaluations: list[TuneEvaluation] = []
    cache: dict[float, TuneEvaluation] = {}

    def evaluate(w2: float, stage: str) -> TuneEvaluation:
        w2 = float(f"{w2:.12g}")
        if w2 in cache:
            return cache[w2]
        ev = evaluate_weights(
            s,
            w2,
            objective=objective,
            mode=mode,
            max_tracking_error=bound,
            power=power,
            stage=stage,
            runner=runner,
        )
        cache[w2] = ev
        evaluations.append(ev)
        if progress is not None:
            progress(ev)
        return ev

    exponents = np.linspace(math.log10(low), math.log10(high), grid_points)
    grid = [evaluate(10.0**x, "grid") for x in exponents]
    feasible = [i for i, e in enumerate(grid) if e.feasible and e.objective is not None]
    if feasible and refine and refine_evaluations > 0:
        from scipy.optimize import minimize_scalar

        best_i = min(feasible, key=lambda i: (grid[i].objective, grid[i].w2))
        lo = exponents[max(best_i - 1, 0)]
        hi = exponents[min(best_i + 1, len(exponents) - 1)]

        def f(x: float) -> float:
            ev = evaluate(10.0**x, "refine")
            if ev.feasible and ev.objective is not None:
                return float(ev.objective)
            return INFEASIBLE_PENALTY

        if hi > lo:
            minimize_scalar(
                f,
                bounds=(float(lo), float(hi)),
                method="bounded",
                options={"xatol": xatol, "maxiter": refine_evaluations},
            )
    candidates = [e for e in evaluations if e.feasible and e.objective is not None]
    best = min(candidates, key=lambda e: (e.objective, e.w2)) if candidates else None
    w1, _ = s.weights_resolved()
    return TuneResult(
        scenario_name=s.name,
        objective=objective,
        mode=mode,
        w1=list(w1) if isinstance(w1, tuple) else w1,
        w2=best.w2 if best is not None else None,
        best=best,
        evaluations=tuple(evaluations),
        bounds=(low, high),
        max_tracking_error=bound,
        power_model=power,
    )


def tuned_scenario(s: Scenario, result: TuneResult) -> Scenario:
    """``s`` with the chosen weights (``id.weights``), or ``TuneError`` when none was feasible."""
    if result.w2 is None:
        raise TuneError(
            f"{s.source}: no feasible W2 in [{result.bounds[0]:g}, {result.bounds[1]:g}] "
            f"(allowed: widen --bounds, relax --max-tracking-error, or change the task)"
        )
    return _with_w2(s, result.w2)
