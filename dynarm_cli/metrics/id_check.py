"""The ID consistency check: dynarm's ID QP re-solved on a run's logged targets.

:func:`id_consistency` re-solves :class:`~dynarm_cli.control.id_qp.TorqueThrustID` on the logged
q, q̇, q̈ and compares its τ, λ with the logged ones; the logged RNEA torque and Bλ are checked
against the model. The ID is the one of the scenario a dynarm log embeds (its ``id:`` section),
so explicit ``id.weights`` are honoured; a Table III case may replace its weights.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from dynarm_cli.metrics.result import JsonResult
from dynarm_cli.metrics.stats import Stats, series_stats
from dynarm_cli.runs.dataset import Dataset

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.scenario import IDConfig, WeightSpec

#: Default tolerances of the ID consistency check [N·m], [N].
ID_TOL_TAU = 1e-2
ID_TOL_THRUST = 1e-2
#: At most this many steps are re-solved (evenly spread).
ID_MAX_STEPS = 2000


@dataclass(frozen=True)
class IDCheckInputs(JsonResult):
    """Quantities the check used for q, q̇, q̈, τ and λ (``None``: absent)."""

    q: str | None
    qd: str | None
    qdd: str | None
    tau: str | None
    thrust: str | None


@dataclass(frozen=True)
class IDCheckSettings(JsonResult):
    """The ID re-solved: Table III case (``None``: explicit weights), weights ``[W1, W2]`` (each a
    number, a list or a name mapping), torque limit set, solver and QP form."""

    case: str | None
    weights: tuple[Any, Any]
    torque_limits: str
    solver: str
    form: str


@dataclass(frozen=True)
class IDToleranceSet(JsonResult):
    """Consistency tolerances: torque [N·m], thrust [N]."""

    tau: float
    thrust: float


@dataclass(frozen=True)
class IDCheck(JsonResult):
    """Dynarm's ID re-solved on the logged targets, against the logged τ and λ.

    ``skipped`` says why the check did not run (every other field is then ``None``/empty).

    Attributes:
        steps_checked, steps_total: steps re-solved, steps of the run.
        inputs, settings, tolerance: what was compared with what, and how.
        tau_diff_max, thrust_diff_max: largest ``|logged − re-solved|`` [N·m], [N].
        tau_diff, thrust_diff: per joint / rotor difference statistics.
        rnea_diff_max: logged RNEA torque vs the model's [N·m].
        tau_by_thrust_diff_max: logged Bλ vs ``B(q) λ_logged`` [N·m].
        logged_residual_max: ``|τ + Bλ − rnea|`` of the logged values [N·m].
        flagged_steps: least-violation steps of the re-solve.
        consistent: both max differences within the tolerances.
    """

    skipped: str | None = None
    steps_checked: int | None = None
    steps_total: int | None = None
    inputs: IDCheckInputs | None = None
    settings: IDCheckSettings | None = None
    tolerance: IDToleranceSet | None = None
    tau_diff_max: float | None = None
    thrust_diff_max: float | None = None
    tau_diff: dict[str, Stats] = field(default_factory=dict)
    thrust_diff: dict[str, Stats] = field(default_factory=dict)
    rnea_diff_max: float | None = None
    tau_by_thrust_diff_max: float | None = None
    logged_residual_max: float | None = None
    flagged_steps: int | None = None
    consistent: bool = False


def logged_thrust(dataset: Dataset, names: list[str]) -> tuple[np.ndarray, str]:
    """Per-step logged λ of the ID, for comparisons within one control cycle.

    Rotor ``r`` at step ``k``: the requested thrust when ``thrust_requested.<r>`` has a sample
    at that grid time (round-robin topics have one every ``Nr`` steps), else the clamped command
    ``thrust`` of the same cycle (nearest sample, see :meth:`Dataset.nearest`), else NaN.
    """
    lam = np.full((dataset.n_steps, len(names)), np.nan)
    sources: list[str] = []
    if dataset.has("thrust_requested"):
        req = dataset.get("thrust_requested", names)
        for r, name in enumerate(names):
            fresh = dataset.fresh(f"thrust_requested.{name}")
            lam[fresh, r] = req[fresh, r]
        sources.append("thrust_requested (own samples)")
    if dataset.has("thrust"):
        for r, name in enumerate(names):
            cmd = dataset.nearest(f"thrust.{name}")
            fill = np.isnan(lam[:, r])
            lam[fill, r] = cmd[fill]
        sources.append("thrust (same cycle)")
    return lam, ", then ".join(sources)


def _logged_id_setup(scenario_yaml: str) -> IDConfig | str | None:
    """The ``id:`` section of a log's embedded scenario; ``None`` without one; text on error."""
    import yaml
    from pydantic import ValidationError

    from dynarm_cli.scenario import IDConfig

    if not scenario_yaml:
        return None
    try:
        data = yaml.safe_load(scenario_yaml)
        section = data.get("id") if isinstance(data, dict) else None
        return IDConfig.model_validate(section or {})
    except (yaml.YAMLError, ValidationError) as exc:
        problem = " ".join(str(exc).split())[:200]
        return f"the scenario embedded in the log has an invalid id section ({problem})"


def _weight_vector(spec: WeightSpec, names: Sequence[str], key: str) -> np.ndarray:
    """A weight spec (one number, a list over ``names`` or a name mapping) as a vector."""
    if isinstance(spec, dict):
        unknown = [n for n in spec if n not in names]
        if unknown:
            raise ValueError(
                f"{key}: unknown names {', '.join(unknown)} (allowed: {', '.join(names)})"
            )
        return np.array([float(spec.get(n, 1.0)) for n in names])
    if isinstance(spec, (int, float)):
        return np.full(len(names), float(spec))
    values = np.asarray(spec, dtype=np.float64)
    if values.shape != (len(names),):
        raise ValueError(f"{key}: {values.size} entries for {len(names)} names")
    return values


def _weight_json(spec: WeightSpec) -> Any:
    """A weight spec as JSON data (number, list or mapping)."""
    if isinstance(spec, dict):
        return {str(k): float(v) for k, v in spec.items()}
    if isinstance(spec, (int, float)):
        return float(spec)
    return [float(v) for v in spec]


@dataclass(frozen=True)
class IDCheckSteps:
    """The per-step values behind an :class:`IDCheck` (for plotting; not in ``summary.json``).

    Attributes:
        t: ``(n,)`` times of the checked steps [s].
        tau_diff: ``(n, nq)`` logged minus recomputed joint torque [N·m] (NaN without a logged τ).
        thrust_diff: ``(n, nr)`` logged minus recomputed thrust [N].
    """

    t: np.ndarray
    tau_diff: np.ndarray
    thrust_diff: np.ndarray


def id_consistency(
    dataset: Dataset,
    robot: RobotModel,
    *,
    case: str | None = None,
    torque_limits: str | None = None,
    solver: str | None = None,
    form: str | None = None,
    max_steps: int = ID_MAX_STEPS,
    tol_tau: float = ID_TOL_TAU,
    tol_thrust: float = ID_TOL_THRUST,
) -> IDCheck:
    """:func:`id_consistency_steps` without the per-step values."""
    return id_consistency_steps(
        dataset,
        robot,
        case=case,
        torque_limits=torque_limits,
        solver=solver,
        form=form,
        max_steps=max_steps,
        tol_tau=tol_tau,
        tol_thrust=tol_thrust,
    )[0]


def id_consistency_steps(
    dataset: Dataset,
    robot: RobotModel,
    *,
    case: str | None = None,
    torque_limits: str | None = None,
    solver: str | None = None,
    form: str | None = None,
    max_steps: int = ID_MAX_STEPS,
    tol_tau: float = ID_TOL_TAU,
    tol_thrust: float = ID_TOL_THRUST,
) -> tuple[IDCheck, IDCheckSteps | None]:
    """Re-solve dynarm's ID QP on the logged targets and compare with the logged τ and λ; also
    give the per-step differences (``None`` when the check cannot run).

    Inputs per step: q = ``q_id`` (else ``q_des``, else ``q_meas``), q̇ = ``qd_id`` (else
    ``qd_des``, else ``qd_meas``), q̈ = ``qdd``. The ID is rebuilt from the ``id:`` section of
    the scenario embedded in a dynarm log (its weights — a Table III case or explicit
    ``id.weights`` —, torque limit set, solver and form); ``case`` replaces its weights by
    those of a Table III case; a run without an embedded scenario (a bag) uses case C, peak
    limits, daqp and the reduced form unless given. The rotor limits are the robot's.

    Returns:
        The :class:`IDCheck` (``skipped`` set when the check cannot run).
    """
    from dynarm_cli.control.id_qp import IDLimits, IDWeights, TorqueThrustID
    from dynarm_cli.model.dynamics import compute_dynamics_terms
    from dynarm_cli.scenario import DEFAULT_CASE, TABLE_III_WEIGHTS

    names = list(robot.joint_names)
    rotors = list(robot.rotor_names)

    def pick(*options: str) -> tuple[str, np.ndarray | None]:
        for name in options:
            arr = dataset.get(name, names)
            if np.all(np.any(np.isfinite(arr), axis=0)):
                return name, arr
        return "", None

    q_src, q = pick("q_id", "q_des", "q_meas")
    qd_src, qd = pick("qd_id", "qd_des", "qd_meas")
    qdd_src, qdd = pick("qdd")
    if q is None or qd is None or qdd is None:
        missing = [n for n, a in (("q", q), ("q̇", qd), ("q̈ (qdd)", qdd)) if a is None]
        return IDCheck(
            skipped=f"needs the ID's targets for every joint: missing {', '.join(missing)}"
        ), None
    tau_log = dataset.get("tau", names) if dataset.has("tau") else None
    lam_log, lam_src = logged_thrust(dataset, rotors)
    if tau_log is None and not lam_src:
        return IDCheck(skipped="the log has neither the ID torque (tau) nor thrust"), None
    setup = _logged_id_setup(dataset.scenario_yaml)
    if isinstance(setup, str):
        return IDCheck(skipped=setup), None
    if case is not None and case not in TABLE_III_WEIGHTS:
        return IDCheck(
            skipped=f"unknown weight case {case!r} (allowed: {', '.join(TABLE_III_WEIGHTS)})"
        ), None
    w1: WeightSpec
    w2: WeightSpec
    if case is not None or setup is None:
        case = case or DEFAULT_CASE
        w1, w2 = TABLE_III_WEIGHTS[case]
    else:
        case = setup.case
        w1, w2 = setup.weights_resolved()
    torque_limits = torque_limits or (setup.torque_limits if setup is not None else "peak")
    solver = solver or (setup.solver if setup is not None else "daqp")
    form = form or (setup.form if setup is not None else "reduced")
    try:
        weights = IDWeights(
            torque=_weight_vector(w1, names, "id.weights.torque"),
            thrust=_weight_vector(w2, rotors, "id.weights.thrust"),
        )
    except ValueError as exc:
        return IDCheck(skipped=f"the log's scenario: {exc}"), None
    lo, hi = robot.torque_limits("rated" if torque_limits == "rated" else "peak")
    ident = TorqueThrustID(
        robot,
        weights,
        IDLimits(lo, hi, robot.thrust_min.copy(), robot.thrust_max.copy()),
        form="full" if form == "full" else "reduced",
        solver=solver,
        on_infeasible="least_violation",
    )
    rows = np.flatnonzero(
        np.all(np.isfinite(q), 1) & np.all(np.isfinite(qd), 1) & np.all(np.isfinite(qdd), 1)
    )
    if rows.size == 0:
        return IDCheck(skipped="no step has finite q, q̇ and q̈ for every joint"), None
    if rows.size > max_steps:
        rows = rows[np.unique(np.linspace(0, rows.size - 1, max_steps).round().astype(int))]
    n = rows.size
    d_tau = np.full((n, robot.nq), np.nan)
    d_lam = np.full((n, robot.nr), np.nan)
    d_rnea = np.full((n, robot.nq), np.nan)
    d_tbt = np.full((n, robot.nq), np.nan)
    resid = np.full(n, np.nan)
    rnea_log = dataset.get("rnea", names) if dataset.has("rnea") else None
    tbt_log = dataset.get("tau_by_thrust", names) if dataset.has("tau_by_thrust") else None
    data = robot.model.createData()
    flagged = 0
    for i, k in enumerate(rows):
        terms = compute_dynamics_terms(robot, data, q[k], qd[k], qdd[k])
        res = ident.solve(terms, float(dataset.t[k]))
        flagged += int(res.flagged)
        if tau_log is not None:
            d_tau[i] = tau_log[k] - res.tau
        d_lam[i] = lam_log[k] - res.thrust
        if rnea_log is not None:
            d_rnea[i] = rnea_log[k] - terms.rnea
        if tbt_log is not None and np.all(np.isfinite(lam_log[k])):
            d_tbt[i] = tbt_log[k] - terms.thrust_map @ lam_log[k]
        if tau_log is not None and np.all(np.isfinite(lam_log[k])):
            resid[i] = float(
                np.max(np.abs(tau_log[k] + terms.thrust_map @ lam_log[k] - terms.rnea))
            )
    t = dataset.t[rows]
    tau_max = series_stats(d_tau, None).max if tau_log is not None else None
    lam_max = series_stats(d_lam, None).max if lam_src else None
    checks = [v <= tol for v, tol in ((tau_max, tol_tau), (lam_max, tol_thrust)) if v is not None]
    check = IDCheck(
        steps_checked=int(n),
        steps_total=dataset.n_steps,
        inputs=IDCheckInputs(
            q=q_src,
            qd=qd_src,
            qdd=qdd_src,
            tau="tau" if tau_log is not None else None,
            thrust=lam_src or None,
        ),
        settings=IDCheckSettings(
            case=case,
            weights=(_weight_json(w1), _weight_json(w2)),
            torque_limits=torque_limits,
            solver=solver,
            form=form,
        ),
        tolerance=IDToleranceSet(tau=tol_tau, thrust=tol_thrust),
        tau_diff_max=tau_max,
        thrust_diff_max=lam_max,
        tau_diff={name: series_stats(d_tau[:, j], t) for j, name in enumerate(names)}
        if tau_log is not None
        else {},
        thrust_diff={name: series_stats(d_lam[:, r], t) for r, name in enumerate(rotors)}
        if lam_src
        else {},
        rnea_diff_max=series_stats(d_rnea).max if rnea_log is not None else None,
        tau_by_thrust_diff_max=series_stats(d_tbt).max if tbt_log is not None else None,
        logged_residual_max=series_stats(resid).max,
        flagged_steps=flagged,
        consistent=bool(checks) and all(checks),
    )
    return check, IDCheckSteps(t=t, tau_diff=d_tau, thrust_diff=d_lam)
