"""The search of ``dynarm tune``: per-joint W1 and per-rotor W2 by a scipy optimiser.

Each evaluation runs the scenario with one weight set (plan or simulation, through the public
pipeline entry points) and scores it (:func:`evaluate_weights`). :func:`tune` first evaluates
Table III's cases A–D and the scenario's own weights, starts the optimiser from the best feasible
of them, and searches ``log10`` of the weights inside the bounds. Infeasible points count as
:data:`INFEASIBLE_PENALTY`. The chosen weights are the best feasible point evaluated, so the
tuned objective is never worse than any Table III case or the start.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli.errors import DynarmError
from dynarm_cli.scenario import TABLE_III_WEIGHTS, Scenario, parse_scenario
from dynarm_cli.sweep.errors import TuneError
from dynarm_cli.sweep.tune.model import (
    INFEASIBLE_PENALTY,
    ObjectiveTerm,
    TuneEvaluation,
    TuneResult,
    TuneSettings,
)
from dynarm_cli.sweep.tune.power import PowerModel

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


def with_weights(s: Scenario, torque: dict[str, float], thrust: dict[str, float]) -> Scenario:
    """``s`` with ``id.weights = {torque: …, thrust: …}`` (per name) and ``id.case`` cleared."""
    data = s.spec_dict()
    data["id"] = {
        **data["id"],
        "case": None,
        "weights": {"torque": dict(torque), "thrust": dict(thrust)},
    }
    return parse_scenario(data, s.source, s.base_dir)


def energy_of_run(run: Dataset, power: PowerModel, mode: str) -> tuple[float | None, float | None]:
    """Electrical energy [J] and mean power [W] of a run (:class:`PowerModel`).

    Plans use the ID's thrust (``thrust_id``), torque (``tau``) and velocity (``qd_id``);
    simulations the applied ones (``thrust_applied``, ``tau_meas``, ``qd_meas``) where logged.
    Each row stands for its :meth:`~dynarm_cli.runs.dataset.Dataset.dt`. ``None`` for an empty run.
    """
    if run.n_steps == 0:
        return None, None
    sim = mode == "simulate"

    def pick(sim_name: str, plan_name: str) -> str:
        return sim_name if sim and run.has(sim_name) else plan_name

    thrust = run.get(pick("thrust_applied", "thrust_id"), list(power.rotor_names))
    tau = run.get(pick("tau_meas", "tau"), list(power.joint_names))
    qd = run.get(pick("qd_meas", "qd_id"), list(power.joint_names)) if power.mechanical else None
    p = power.rotor_power(thrust).sum(axis=1) + power.joint_power(tau, qd).sum(axis=1)
    dt = run.dt()
    energy = float(np.sum(p * dt))
    return energy, energy / float(np.sum(dt))


def _violations(summary: RunSummary, mode: str, bound: float, error: float | None) -> list[str]:
    """The constraints a run violates (docs/design.md, "dynarm tune")."""
    out: list[str] = []
    if not summary.complete:
        out.append("incomplete run")
    if summary.totals.flagged_steps:
        out.append(f"{summary.totals.flagged_steps} flagged ID step(s)")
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
    if error is not None and error > bound:
        out.append(f"tracking error {1e3 * error:.3g} mm > {1e3 * bound:.3g} mm")
    return out


def _refuse_flight(s: Scenario) -> None:
    """``dynarm tune`` chooses the fixed-base ID's weights: a floating base is refused (one line
    naming the key, the supported base and what to use instead)."""
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.pipeline.build import robot_base

    robot = RobotModel.from_file(s.robot_file)
    if robot_base(s, robot) == "floating":
        where = f"{s.source}: base" if s.base is not None else f"{robot.spec_path}: base"
        raise TuneError(
            f"{where}: 'floating': dynarm tune supports fixed-base scenarios only (allowed: "
            "base: fixed; for a flight scenario sweep id.weights.torque / id.weights.thrust "
            'with dynarm sweep, docs/flight.md "Sweeps")'
        )


def weighted_objective(
    terms: dict[str, float | None], weights: Mapping[ObjectiveTerm, float]
) -> float | None:
    """``Σ w_k term_k`` (``thrust_margin`` with a minus sign); ``None`` if a term is missing."""
    total = 0.0
    for name, w in weights.items():
        value = terms.get(name)
        if value is None:
            return None
        total += -w * value if name == "thrust_margin" else w * value
    return total


def evaluate_weights(
    s: Scenario,
    torque: dict[str, float],
    thrust: dict[str, float],
    settings: TuneSettings,
    power: PowerModel | None,
    *,
    index: int = 0,
    stage: str = "search",
    runner: Runner = run_in_memory,
) -> TuneEvaluation:
    """Run ``s`` with the weights and score it. A run that raises a
    :class:`~dynarm_cli.errors.DynarmError` is an infeasible evaluation with ``error`` set."""
    from dynarm_cli.metrics.summary import summarize

    mode = settings.mode
    common = {"index": index, "stage": stage, "torque": dict(torque), "thrust": dict(thrust)}
    try:
        run = runner(with_weights(s, torque, thrust), mode)
    except DynarmError as exc:
        return TuneEvaluation(
            **common,  # type: ignore[arg-type]
            feasible=False,
            objective=None,
            terms=dict.fromkeys(("energy", "peak_torque", "thrust_margin", "tracking_error")),
            violations=(f"run failed: {type(exc).__name__}",),
            error=" ".join(str(exc).split()),
        )
    summary = summarize(run)
    energy, mean_power = energy_of_run(run, power, mode) if power is not None else (None, None)
    ratio = summary.peak_thrust_ratio()
    if mode == "simulate":
        error = summary.tracking.ee_pos_error_max if summary.tracking is not None else None
    else:
        error = summary.totals.max_ee_pos_error
    terms: dict[str, float | None] = {
        "energy": energy,
        "peak_torque": summary.peak_skeleton_tau_ratio_rated(),
        "thrust_margin": None if ratio is None else 1.0 - ratio,
        "tracking_error": error,
    }
    violations = _violations(summary, mode, settings.tracking_bound, error)
    objective = weighted_objective(terms, settings.objective)
    return TuneEvaluation(
        **common,  # type: ignore[arg-type]
        feasible=not violations and objective is not None,
        objective=objective,
        terms=terms,
        mean_power=mean_power,
        peak_abs_tau=summary.peak_skeleton_abs_tau(),
        max_thrust=summary.max_thrust_used(),
        violations=tuple(violations),
    )


class _BudgetSpentError(Exception):
    """Raised inside the objective when ``max_evaluations`` is reached (ends the optimiser)."""


def tune(
    s: Scenario,
    settings: TuneSettings | None = None,
    *,
    runner: Runner = run_in_memory,
    progress: Callable[[TuneEvaluation], None] | None = None,
) -> TuneResult:
    """Choose per-joint W1 (skeleton joints) and per-rotor W2 minimising the objective.

    Args:
        s: the scenario (robot, task, ID settings); its own weights are the fallback start.
        settings: the request (:class:`TuneSettings`; default: energy, Powell, 200 runs).
        runner: runs one scenario (default :func:`run_in_memory`).
        progress: called after every evaluation.

    Returns:
        A :class:`TuneResult` with the whole search history; ``best`` is ``None`` when no
        evaluated weight set is feasible.

    Raises:
        TuneError: the objective needs power constants the robot file lacks; the base is
            floating (tuning supports a fixed base only).
    """
    from scipy.optimize import differential_evolution, minimize

    from dynarm_cli.pipeline.build import id_weights, load_robot

    settings = settings or TuneSettings()
    _refuse_flight(s)
    if settings.method == "tpe":
        _require_optuna()
    robot = load_robot(s)
    power: PowerModel | None
    try:
        power = PowerModel.from_spec(
            robot.spec, str(robot.spec_path), mechanical=settings.mechanical_power
        )
    except TuneError:
        if "energy" in settings.objective:
            raise
        power = None
    base = id_weights(s, robot)
    torque0 = dict(zip(robot.joint_names, map(float, base.torque), strict=True))
    thrust0 = dict(zip(robot.rotor_names, map(float, base.thrust), strict=True))
    names: list[tuple[str, str]] = []
    if settings.tune_torque:
        names += [("torque", n) for n in robot.skeleton_joints]
    if settings.tune_thrust:
        names += [("thrust", n) for n in robot.rotor_names]
    lo, hi = (math.log10(b) for b in settings.bounds)
    evaluations: list[TuneEvaluation] = []
    cache: dict[tuple[float, ...], TuneEvaluation] = {}

    def weights_of(x: np.ndarray) -> tuple[dict[str, float], dict[str, float]]:
        torque, thrust = dict(torque0), dict(thrust0)
        for (kind, name), value in zip(names, x, strict=True):
            (torque if kind == "torque" else thrust)[name] = float(f"{10.0**value:.10g}")
        return torque, thrust

    def x_of(torque: dict[str, float], thrust: dict[str, float]) -> np.ndarray:
        return np.array(
            [math.log10((torque if k == "torque" else thrust)[n]) for k, n in names], dtype=float
        )

    def evaluate(torque: dict[str, float], thrust: dict[str, float], stage: str) -> TuneEvaluation:
        key = tuple(round(v, 9) for v in (*torque.values(), *thrust.values()))
        if key in cache:
            return cache[key]
        if len(evaluations) >= settings.max_evaluations:
            raise _BudgetSpentError
        ev = evaluate_weights(
            s,
            torque,
            thrust,
            settings,
            power,
            index=len(evaluations),
            stage=stage,
            runner=runner,
        )
        cache[key] = ev
        evaluations.append(ev)
        if progress is not None:
            progress(ev)
        return ev

    def score(ev: TuneEvaluation) -> float:
        return (
            float(ev.objective) if ev.feasible and ev.objective is not None else INFEASIBLE_PENALTY
        )

    message = "budget spent before the search"
    try:
        for case, (w1, w2) in TABLE_III_WEIGHTS.items():
            evaluate(dict.fromkeys(torque0, w1), dict.fromkeys(thrust0, w2), f"table_iii:{case}")
        start = evaluate(torque0, thrust0, "start")
        seeds = [e for e in evaluations if e.feasible and e.objective is not None]
        first = min(seeds, key=lambda e: (e.objective, e.index)) if seeds else start
        x0 = np.clip(x_of(first.torque, first.thrust), lo, hi)

        def f(x: np.ndarray) -> float:
            return score(evaluate(*weights_of(np.clip(x, lo, hi)), "search"))

        bounds = [(lo, hi)] * len(names)
        remaining = settings.max_evaluations - len(evaluations)
        if remaining <= 0:
            raise _BudgetSpentError
        # scipy counts cached points too: its own cap is loose, the budget is ours (new runs).
        cap = 10 * remaining
        if settings.method == "tpe":
            # the first trial is the (already evaluated, cached) start
            message = _run_tpe(f, x0, bounds, settings.seed, remaining + 1)
        elif settings.method == "differential_evolution":
            out = differential_evolution(
                f,
                bounds,
                rng=np.random.default_rng(settings.seed),
                x0=x0,
                maxiter=max(1, cap // (15 * len(names))),
                polish=False,
                tol=1e-3,
            )
        else:
            method = "Powell" if settings.method == "powell" else "Nelder-Mead"
            options: dict[str, float | int] = {"maxfev": cap, "xtol": 1e-2, "ftol": 1e-6}
            if method == "Nelder-Mead":
                options = {"maxfev": cap, "xatol": 1e-2, "fatol": 1e-6}
            out = minimize(f, x0, method=method, bounds=bounds, options=options)
        if settings.method != "tpe":
            message = str(out.message)
    except _BudgetSpentError:
        message = f"stopped: max_evaluations ({settings.max_evaluations}) reached"
    feasible = [e for e in evaluations if e.feasible and e.objective is not None]
    best = min(feasible, key=lambda e: (e.objective, e.index)) if feasible else None
    return TuneResult(
        scenario_name=s.name,
        settings=settings,
        best=best,
        evaluations=tuple(evaluations),
        power_model=power.to_dict() if power is not None else {},
        optimizer_message=message,
        tuned_joints=robot.skeleton_joints if settings.tune_torque else (),
    )


def _require_optuna() -> None:
    """One line when the optional optimiser is asked for and missing."""
    try:
        import optuna  # noqa: F401
    except ImportError:
        raise TuneError(
            "--method tpe: optuna not installed (allowed: pip install 'dynarm[tune]', "
            "or --method powell, nelder-mead, differential_evolution)"
        ) from None


def _run_tpe(
    f: Callable[[np.ndarray], float],
    x0: np.ndarray,
    bounds: list[tuple[float, float]],
    seed: int,
    trials: int,
) -> str:
    """optuna's TPE sampler (seeded, one worker: deterministic) over the box, the start first."""
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    names = [f"x{i}" for i in range(len(bounds))]
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial(dict(zip(names, map(float, x0), strict=True)))

    def objective(trial: optuna.Trial) -> float:
        x = [trial.suggest_float(n, lo, hi) for n, (lo, hi) in zip(names, bounds, strict=True)]
        return f(np.array(x))

    study.optimize(objective, n_trials=trials, catch=())
    return f"TPE: {len(study.trials)} trials"


def tuned_scenario(s: Scenario, result: TuneResult) -> Scenario:
    """``s`` with the chosen weights (``id.weights``), or ``TuneError`` when none was feasible."""
    if result.best is None:
        lo, hi = result.settings.bounds
        raise TuneError(
            f"{s.source}: no feasible weights in [{lo:g}, {hi:g}] after "
            f"{len(result.evaluations)} runs (allowed: widen --bounds, raise --max-evaluations, "
            "relax --max-tracking-error, or change the task)"
        )
    return with_weights(s, result.best.torque, result.best.thrust)
