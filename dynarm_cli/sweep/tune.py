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

import csv
import json
import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dynarm_cli.errors import DynarmError
from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.scenario import Scenario, parse_scenario, scenario_to_yaml
from dynarm_cli.sweep.errors import TuneError

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from dynarm_cli.log.records import LogData
    from dynarm_cli.metrics.summary import RunSummary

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

#: Objective name -> description (units).
OBJECTIVES: dict[str, str] = {
    "peak_torque_ratio": "max over skeleton joints of peak |τ| / rated torque [-]",
    "electric_power": "mean electrical power of rotors (k λ^1.5) and joint copper losses "
    "(R τ² / K_t²) [W]",
    "peak_thrust_ratio": "max over rotors of peak λ / λ_max [-]",
}
#: Default search range of W2 (with W1 = 1: a decade beyond Table III's 0.01 … 10 each way).
DEFAULT_BOUNDS: tuple[float, float] = (1e-3, 1e2)
#: Default tracking-error bound [m] per mode.
DEFAULT_TRACKING_BOUND: dict[str, float] = {"plan": 1e-3, "simulate": 1e-2}
#: Objective value given to infeasible points during the refinement.
INFEASIBLE_PENALTY = 1e12


@dataclass(frozen=True)
class PowerModel:
    """Electrical power model of the ``electric_power`` objective.

    Rotor ``i``: ``P_i = k_λ λ_i^{3/2}`` [W] with ``k_λ = 1 / (FM · η · sqrt(2 ρ π r²))``
    (ideal momentum theory for a hovering propeller of radius ``r``, figure of merit ``FM``,
    motor + ESC efficiency ``η``). Skeleton joint ``j``: copper loss ``P_j = R τ_j² / K_t²`` [W]
    with ``K_t`` the torque constant referred to the joint output (motor ``k_t`` × gear ratio).
    Thrust-vectoring servos and mechanical work are neglected.

    The defaults are generic values for the paper's class of robot (38 N rotors: a 15-inch
    propeller; 20 N·m rated geared joint motors), not measured data; pass your own.

    Attributes:
        air_density: ρ [kg/m³] (1.225: sea level, 15 °C).
        rotor_radius: propeller radius r [m] (0.19: 15-inch propeller).
        figure_of_merit: FM [-] (0.65).
        drive_efficiency: motor × ESC efficiency η [-] (0.85).
        joint_resistance: winding resistance R [Ω] (0.3).
        joint_torque_constant: K_t at the joint output [N·m/A] (2.0).
    """

    air_density: float = 1.225
    rotor_radius: float = 0.19
    figure_of_merit: float = 0.65
    drive_efficiency: float = 0.85
    joint_resistance: float = 0.3
    joint_torque_constant: float = 2.0

    def __post_init__(self) -> None:
        """All constants must be finite and > 0."""
        for name, value in asdict(self).items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise TuneError(f"power model: {name}: must be a finite number > 0, got {value!r}")

    @property
    def rotor_coefficient(self) -> float:
        """``k_λ`` [W/N^1.5] (about 3.43 with the defaults)."""
        area = math.pi * self.rotor_radius**2
        return 1.0 / (
            self.figure_of_merit * self.drive_efficiency * math.sqrt(2 * self.air_density * area)
        )

    @property
    def joint_coefficient(self) -> float:
        """``R / K_t²`` [W/(N·m)²] (0.075 with the defaults)."""
        return self.joint_resistance / self.joint_torque_constant**2

    def power(self, thrust: np.ndarray, tau_skeleton: np.ndarray) -> np.ndarray:
        """Total power per step [W] from thrust ``(N, Nr)`` [N] and skeleton torque ``(N, J)``."""
        lam = np.clip(thrust, 0.0, None)
        rotors = self.rotor_coefficient * np.sum(lam**1.5, axis=1)
        joints = self.joint_coefficient * np.sum(tau_skeleton**2, axis=1)
        return np.asarray(rotors + joints, dtype=np.float64)


@dataclass(frozen=True)
class TuneEvaluation:
    """One evaluated thrust weight.

    Attributes:
        w2: thrust weight (W2 = w2 · E).
        stage: ``"grid"`` or ``"refine"``.
        feasible: every constraint holds.
        objective: objective value (``None`` when the run failed).
        violations: the constraints violated (text), empty when feasible.
        peak_torque_ratio: max skeleton peak |τ| / rated [-].
        peak_skeleton_abs_tau: max skeleton peak |τ| [N·m].
        max_thrust: max λ [N].
        peak_thrust_ratio: max λ / λ_max [-].
        mean_power: mean electrical power [W] (:class:`PowerModel`).
        energy: electrical energy over the run [J].
        tracking_error: max end-effector position error [m].
        error: the error of a run that failed, else ``None``.
    """

    w2: float
    stage: str
    feasible: bool
    objective: float | None
    violations: tuple[str, ...] = ()
    peak_torque_ratio: float | None = None
    peak_skeleton_abs_tau: float | None = None
    max_thrust: float | None = None
    peak_thrust_ratio: float | None = None
    mean_power: float | None = None
    energy: float | None = None
    tracking_error: float | None = None
    error: str | None = None


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`tune`.

    Attributes:
        scenario_name: the tuned scenario.
        objective: objective name (:data:`OBJECTIVES`).
        mode: ``"plan"`` or ``"simulate"``.
        w1: the torque weight held fixed (as in the scenario: number, list or mapping).
        w2: the chosen thrust weight (W2 = w2 · E), ``None`` when no evaluated point is feasible.
        best: the evaluation of the chosen weight.
        evaluations: every evaluation, in the order made.
        bounds: the W2 search range.
        max_tracking_error: the tracking-error bound used [m].
        power_model: the power model constants.
    """

    scenario_name: str
    objective: str
    mode: str
    w1: Any
    w2: float | None
    best: TuneEvaluation | None
    evaluations: tuple[TuneEvaluation, ...]
    bounds: tuple[float, float]
    max_tracking_error: float
    power_model: PowerModel = field(default_factory=PowerModel)

    @property
    def value(self) -> float | None:
        """Objective at the chosen weight."""
        return self.best.objective if self.best is not None else None

    def curve(self) -> list[TuneEvaluation]:
        """The evaluations sorted by W2 (the searched curve)."""
        return sorted(self.evaluations, key=lambda e: e.w2)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description of the result."""
        pm = self.power_model
        return {
            "scenario": self.scenario_name,
            "objective": self.objective,
            "objective_description": OBJECTIVES[self.objective],
            "mode": self.mode,
            "w1": self.w1,
            "w2": self.w2,
            "value": self.value,
            "feasible": self.best is not None,
            "bounds": list(self.bounds),
            "max_tracking_error": self.max_tracking_error,
            "power_model": {
                **asdict(pm),
                "rotor_coefficient": pm.rotor_coefficient,
                "joint_coefficient": pm.joint_coefficient,
            },
            "best": asdict(self.best) if self.best is not None else None,
            "evaluations": [asdict(e) for e in self.curve()],
        }


def run_in_memory(s: Scenario, mode: str) -> LogData:
    """Plan or simulate ``s`` and return the log in memory (no file)."""
    from dynarm_cli.log.records import LogData, StepRecord

    records: list[StepRecord] = []
    if mode == "simulate":
        from dynarm_cli.pipeline.simulate import prepare_simulation, run_simulation

        meta = prepare_simulation(s)
        run_simulation(s, records.append)
    else:
        from dynarm_cli.pipeline.plan import prepare_plan, run_plan

        meta = prepare_plan(s)
        run_plan(s, records.append)
    return LogData.from_records(meta, records)


Runner = Callable[[Scenario, str], "LogData"]
"""Runs a scenario in a mode and returns its log (default :func:`run_in_memory`)."""


def _with_w2(s: Scenario, w2: float) -> Scenario:
    """``s`` with ``id.weights = {torque: W1 of s, thrust: w2}`` (and ``id.case`` cleared)."""
    data = s.spec_dict()
    w1, _ = s.weights_resolved()
    torque = list(w1) if isinstance(w1, tuple) else w1
    data["id"] = {**data["id"], "case": None, "weights": {"torque": torque, "thrust": float(w2)}}
    return parse_scenario(data, s.source, s.base_dir)


def _metrics(log: LogData, mode: str, power: PowerModel) -> dict[str, float | None]:
    """Objective candidates of one run."""
    meta = log.meta
    index = {n: i for i, n in enumerate(meta.joint_names)}
    sk = [index[n] for n in meta.skeleton_joints]
    tau = log.tau_applied if (mode == "simulate" and log.tau_applied is not None) else log.tau
    lam = (
        log.thrust_applied
        if (mode == "simulate" and log.thrust_applied is not None)
        else log.thrust
    )
    out: dict[str, float | None] = {}
    if log.n_steps == 0:
        return out
    peak_tau = np.max(np.abs(tau[:, sk]), axis=0) if sk else np.zeros(0)
    rated = meta.torque_rated[sk]
    out["peak_skeleton_abs_tau"] = float(np.max(peak_tau)) if sk else None
    out["peak_torque_ratio"] = float(np.max(peak_tau / rated)) if sk else None
    out["max_thrust"] = float(np.max(lam))
    out["peak_thrust_ratio"] = float(np.max(np.max(lam, axis=0) / meta.thrust_max))
    p = power.power(lam, tau[:, sk])
    out["mean_power"] = float(np.mean(p))
    duration = float(log.t[-1] - log.t[0]) + 1.0 / meta.rate_hz
    out["energy"] = float(np.mean(p) * duration)
    return out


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
        log = runner(_with_w2(s, w2), mode)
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
    summary = summarize(log)
    metrics = _metrics(log, mode, power)
    violations = _violations(summary, mode, bound)
    if not log.complete:
        violations.append("incomplete run")
    key = {"electric_power": "mean_power"}.get(objective, objective)
    error = _tracking_error(summary, mode)
    return TuneEvaluation(
        w2=w2,
        stage=stage,
        feasible=not violations,
        objective=metrics.get(key),
        violations=tuple(violations),
        peak_torque_ratio=metrics.get("peak_torque_ratio"),
        peak_skeleton_abs_tau=metrics.get("peak_skeleton_abs_tau"),
        max_thrust=metrics.get("max_thrust"),
        peak_thrust_ratio=metrics.get("peak_thrust_ratio"),
        mean_power=metrics.get("mean_power"),
        energy=metrics.get("energy"),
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


def tune_figure(result: TuneResult) -> Figure:
    """Objective, peak torque and max thrust against W2 (log x); chosen point starred."""
    from matplotlib.figure import Figure

    curve = result.curve()
    fig = Figure(figsize=(9.0, 3.8), layout="constrained")
    ax_obj, ax_tau, ax_lam = fig.subplots(1, 3, sharex=True)
    for ax, attr, label in (
        (ax_obj, "objective", f"{result.objective}"),
        (ax_tau, "peak_skeleton_abs_tau", "peak skeleton |τ| [N·m]"),
        (ax_lam, "max_thrust", "max thrust λ [N]"),
    ):
        xs = [e.w2 for e in curve if getattr(e, attr) is not None]
        ys = [getattr(e, attr) for e in curve if getattr(e, attr) is not None]
        ax.plot(xs, ys, "-", color="0.6", lw=1)
        ok = [e for e in curve if e.feasible and getattr(e, attr) is not None]
        bad = [e for e in curve if not e.feasible and getattr(e, attr) is not None]
        ax.plot([e.w2 for e in ok], [getattr(e, attr) for e in ok], "o", color="C0", ms=4)
        ax.plot(
            [e.w2 for e in bad],
            [getattr(e, attr) for e in bad],
            "x",
            color="C3",
            ms=5,
            label="infeasible",
        )
        if result.best is not None and getattr(result.best, attr) is not None:
            ax.plot(
                [result.best.w2],
                [getattr(result.best, attr)],
                "*",
                color="C2",
                ms=12,
                label=f"chosen W2 = {result.best.w2:.3g}",
            )
        ax.set(xscale="log", xlabel="thrust weight W2", ylabel=label)
        ax.grid(True, which="both", alpha=0.3)
    ax_obj.legend(fontsize=7)
    fig.suptitle(f"dynarm tune {result.scenario_name}: {result.objective} ({result.mode})")
    return fig


_CURVE_FIELDS: tuple[str, ...] = (
    "w2",
    "stage",
    "feasible",
    "objective",
    "peak_torque_ratio",
    "peak_skeleton_abs_tau",
    "max_thrust",
    "peak_thrust_ratio",
    "mean_power",
    "energy",
    "tracking_error",
    "violations",
    "error",
)


def _csv_cell(value: Any) -> str:
    """CSV text of a curve value."""
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (tuple, list)):
        return "; ".join(str(v) for v in value)
    return str(value)


def write_tune_outputs(result: TuneResult, s: Scenario, out_dir: Path) -> dict[str, Path]:
    """Write ``tune.json``, ``tune_curve.csv``, ``tune.svg``, ``tune.pdf`` and, when a feasible
    weight was found, ``tuned.yaml`` (the scenario with ``id.weights`` set), each atomically.

    Returns:
        File role (``json``, ``csv``, ``svg``, ``pdf``, ``scenario``) -> path.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {
        "json": out_dir / "tune.json",
        "csv": out_dir / "tune_curve.csv",
        "svg": out_dir / "tune.svg",
        "pdf": out_dir / "tune.pdf",
    }
    with atomic_write(paths["json"]) as tmp:
        text = json.dumps(result.to_dict(), indent=2, allow_nan=False, ensure_ascii=False)
        tmp.write_text(text + "\n", encoding="utf-8")
    with atomic_write(paths["csv"]) as tmp, open(tmp, "w", newline="", encoding="utf-8") as f:
        writer = csv.writer(f)
        writer.writerow(_CURVE_FIELDS)
        for e in result.curve():
            writer.writerow([_csv_cell(getattr(e, name)) for name in _CURVE_FIELDS])
    fig = tune_figure(result)
    for kind in ("svg", "pdf"):
        with atomic_write(paths[kind]) as tmp:
            fig.savefig(tmp, format=kind, metadata={"Date": None} if kind == "svg" else None)
    if result.w2 is not None:
        paths["scenario"] = out_dir / "tuned.yaml"
        tuned = tuned_scenario(s, result)
        header = (
            f"# dynarm tune: {result.objective} ({result.mode}) chose W2 = {result.w2:.6g} "
            f"(W1 = {result.w1}); objective {result.value:.6g}\n"
        )
        with atomic_write(paths["scenario"]) as tmp:
            tmp.write_text(header + scenario_to_yaml(tuned), encoding="utf-8")
    return paths


def curve_table(result: TuneResult) -> list[list[str]]:
    """The searched curve as text rows (header first), for the CLI to print."""
    rows = [["W2", "stage", "feasible", result.objective, "peak |τ| [N·m]", "max λ [N]", "why"]]
    for e in result.curve():
        rows.append(
            [
                f"{e.w2:.4g}",
                e.stage,
                "yes" if e.feasible else "no",
                "–" if e.objective is None else f"{e.objective:.4g}",
                "–" if e.peak_skeleton_abs_tau is None else f"{e.peak_skeleton_abs_tau:.2f}",
                "–" if e.max_thrust is None else f"{e.max_thrust:.2f}",
                "; ".join(e.violations) if e.violations else "",
            ]
        )
    return rows
