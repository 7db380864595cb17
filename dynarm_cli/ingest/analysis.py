"""Metrics of an ingested run: tracking, actuator usage, thrust clamping, solve times, ID check.

Units: m, m/s, rad, rad/s, N·m, N, s; solve times in µs (as in dynarm's own summary). Values that
are undefined (no data, an infinite limit) are ``None``. Every metric that cannot be computed is
left out and listed under ``skipped`` with the reason.

* End-effector actual position: the ground-truth topic when present (``ee_pos_gt``), else forward
  kinematics of the measured joints (``q_meas``) on the robot model; the velocity likewise
  (``ee_vel_gt`` or ``J(q) q̇_meas``). With both, ``ee.fk_vs_ground_truth`` compares them.
* Tracking errors: actual − target per axis and as a norm (max of the absolute value, RMS, time
  of the max) for the end effector; measured − commanded joint angle and velocity per joint.
* Torque usage per joint, of the ID torque ``tau``, the feed-forward command ``tau_ff`` and the
  measured effort ``tau_meas``: peak ``|τ|``, RMS, ratios of the peak to the rated and peak
  limits, time over rated, time over peak and time saturated (``|τ|`` within
  :data:`SATURATION_REL` of the peak limit).
* Thrust per rotor: range of the command after clamping (``thrust``) and before
  (``thrust_requested``), time at the limits, and clamping computed on the raw requested samples
  (share and time clamped, largest excess over a limit, command vs clamped request).
* Solve times from the raw samples (not the resampled grid): count, mean, median, p95, p99, max.
* ID consistency: dynarm's own QP (:class:`~dynarm_cli.control.id_qp.TorqueThrustID`) is solved
  again on the logged q, q̇, q̈ targets and its τ, λ compared with the logged ones; the logged RNEA
  torque and Bλ are checked against the model.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from dynarm_cli.ingest.dataset import Dataset, Skipped
from dynarm_cli.metrics.result import json_ready

if TYPE_CHECKING:
    from dynarm_cli.log.records import LogData
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.scenario import IDConfig, WeightSpec

#: Version of the analysis layout.
ANALYSIS_VERSION = 1
#: A torque counts as saturated within this fraction of the peak limit.
SATURATION_REL = 1e-3
#: Absolute tolerance of the thrust limit checks [N].
THRUST_TOL = 1e-3
#: Default tolerances of the ID consistency check [N·m], [N].
ID_TOL_TAU = 1e-2
ID_TOL_THRUST = 1e-2
#: At most this many steps are re-solved by the ID consistency check (evenly spread).
ID_MAX_STEPS = 2000


def _num(value: Any) -> float | None:
    """A finite Python float or ``None``."""
    if value is None:
        return None
    x = float(value)
    return x if math.isfinite(x) else None


def _stats(x: np.ndarray, t: np.ndarray | None = None) -> dict[str, Any]:
    """``max`` of ``|x|``, ``rms``, ``t_max`` and the number of finite samples."""
    x = np.asarray(x, dtype=np.float64).reshape(-1)
    ok = np.isfinite(x)
    if not np.any(ok):
        return {"max": None, "rms": None, "t_max": None, "samples": 0}
    a = np.abs(np.where(ok, x, 0.0))
    i = int(np.argmax(a))
    return {
        "max": _num(a[i]),
        "rms": _num(np.sqrt(np.mean(x[ok] ** 2))),
        "t_max": _num(t[i]) if t is not None else None,
        "samples": int(np.count_nonzero(ok)),
    }


def _ratio(num: float | None, den: float) -> float | None:
    if num is None or not math.isfinite(den) or den == 0.0:
        return None
    return num / den


# -- end effector -------------------------------------------------------------------------------


def forward_kinematics(
    robot: RobotModel, dataset: Dataset
) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """End-effector position [m] and linear velocity [m/s] from the measured joints.

    Joints missing from ``q_meas`` take the commanded (``q_des``), then the ID's (``q_id``)
    value, then 0; missing velocities are 0.

    Returns:
        ``(N, 3)`` positions, ``(N, 3)`` velocities (NaN rows where a measured joint is NaN)
        and notes on substituted joints.
    """
    import pinocchio as pin

    names = list(robot.joint_names)
    q = dataset.get("q_meas", names)
    qd = dataset.get("qd_meas", names)
    notes: list[str] = []
    measured = np.any(np.isfinite(q), axis=0)
    for fallback in ("q_des", "q_id"):
        if np.all(measured):
            break
        sub = dataset.get(fallback, names)
        use = ~measured & np.any(np.isfinite(sub), axis=0)
        if np.any(use):
            q[:, use] = sub[:, use]
            notes.append(
                f"joints {', '.join(n for n, u in zip(names, use, strict=True) if u)} are not "
                f"measured: {fallback} used for forward kinematics"
            )
            measured = measured | use
    if not np.all(measured):
        missing = [n for n, m in zip(names, measured, strict=True) if not m]
        notes.append(f"joints {', '.join(missing)} have no angle: 0 used for forward kinematics")
        q[:, ~measured] = 0.0
    qd_missing = ~np.any(np.isfinite(qd), axis=0)
    qd[:, qd_missing] = 0.0
    model = robot.model
    data = model.createData()
    pos = np.full((dataset.n_steps, 3), np.nan)
    vel = np.full((dataset.n_steps, 3), np.nan)
    frame = robot.ee_frame_id
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(dataset.n_steps):
        if not np.all(np.isfinite(q[k])):
            continue
        v = qd[k] if np.all(np.isfinite(qd[k])) else np.zeros(robot.nq)
        pin.forwardKinematics(model, data, q[k], v)
        pos[k] = pin.updateFramePlacement(model, data, frame).translation
        if np.all(np.isfinite(qd[k])):
            vel[k] = pin.getFrameVelocity(model, data, frame, world).linear
    return pos, vel, notes


def ee_actual(
    dataset: Dataset, robot: RobotModel | None, skipped: list[Skipped] | None = None
) -> tuple[np.ndarray | None, np.ndarray | None, str, dict[str, Any]]:
    """Actual end-effector position and velocity: ground truth, else forward kinematics.

    Returns:
        ``(pos, vel, source, extra)``: ``(N, 3)`` arrays or ``None``, the source
        (``ground_truth``, ``fk`` or ``""``) and extra metrics (``fk_vs_ground_truth``).
    """
    skipped = skipped if skipped is not None else []
    fk_pos = fk_vel = None
    if robot is not None and dataset.has("q_meas"):
        fk_pos, fk_vel, notes = forward_kinematics(robot, dataset)
        for note in notes:
            skipped.append(Skipped("forward kinematics", note))
    elif robot is None:
        skipped.append(Skipped("forward kinematics", "no robot model given (--robot / --urdf)"))
    else:
        skipped.append(Skipped("forward kinematics", "no measured joint angles (q_meas)"))
    extra: dict[str, Any] = {}
    if dataset.has("ee_pos_gt"):
        pos = dataset.get("ee_pos_gt", ("x", "y", "z"))
        vel = dataset.get("ee_vel_gt", ("x", "y", "z")) if dataset.has("ee_vel_gt") else fk_vel
        if fk_pos is not None:
            extra["fk_vs_ground_truth"] = _stats(np.linalg.norm(fk_pos - pos, axis=1), dataset.t)
        return pos, vel, "ground_truth", extra
    if fk_pos is not None:
        return fk_pos, fk_vel, "fk", extra
    return None, None, "", extra


def _ee_section(
    dataset: Dataset, robot: RobotModel | None, skipped: list[Skipped]
) -> dict[str, Any]:
    pos, vel, source, extra = ee_actual(dataset, robot, skipped)
    out: dict[str, Any] = {"source": source or None, **extra}
    t = dataset.t
    axes = ("x", "y", "z")
    for name, actual, target_q in (
        ("pos_error", pos, "ee_pos_target"),
        ("vel_error", vel, "ee_vel_target"),
    ):
        if actual is None:
            skipped.append(
                Skipped(f"ee.{name}", "no actual end-effector data (ground truth or FK)")
            )
            continue
        if not dataset.has(target_q):
            skipped.append(Skipped(f"ee.{name}", f"no {target_q} in the log"))
            continue
        err = actual - dataset.get(target_q, axes)
        out[name] = {
            **{a: _stats(err[:, i], t) for i, a in enumerate(axes)},
            "norm": _stats(np.linalg.norm(err, axis=1), t),
        }
    return out


# -- joints -------------------------------------------------------------------------------------


def _usage(
    tau: np.ndarray, rated: float, peak: float, dt: np.ndarray, t: np.ndarray
) -> dict[str, Any]:
    """Peak / RMS / ratios / times over the limits of one joint's torque series."""
    ok = np.isfinite(tau)
    if not np.any(ok):
        return {"peak_abs": None}
    a = np.abs(np.where(ok, tau, 0.0))
    peak_abs = _num(np.max(a))
    sat = np.isfinite(peak) and peak > 0
    return {
        "peak_abs": peak_abs,
        "rms": _num(np.sqrt(np.mean(tau[ok] ** 2))),
        "t_peak": _num(t[int(np.argmax(a))]),
        "ratio_to_rated": _ratio(peak_abs, rated),
        "ratio_to_peak": _ratio(peak_abs, peak),
        "time_over_rated": float(np.sum(dt[ok & (a > rated)])) if math.isfinite(rated) else None,
        "time_over_peak": float(np.sum(dt[ok & (a > peak)])) if math.isfinite(peak) else None,
        "time_saturated": float(np.sum(dt[ok & (a >= peak * (1.0 - SATURATION_REL))]))
        if sat
        else None,
    }


def _joint_section(
    dataset: Dataset, robot: RobotModel | None, skipped: list[Skipped]
) -> tuple[dict[str, Any], dict[str, Any]]:
    names = list(robot.joint_names) if robot is not None else list(dataset.joint_names)
    t, dt = dataset.t, dataset.dt()
    target_name = "q_des" if dataset.has("q_des") else "q_id" if dataset.has("q_id") else ""
    vel_target = "qd_des" if dataset.has("qd_des") else "qd_id" if dataset.has("qd_id") else ""
    q_err = qd_err = None
    if dataset.has("q_meas") and target_name:
        q_err = dataset.get("q_meas", names) - dataset.get(target_name, names)
    else:
        skipped.append(Skipped("joint angle errors", "needs q_meas and q_des (or q_id)"))
    if dataset.has("qd_meas") and vel_target:
        qd_err = dataset.get("qd_meas", names) - dataset.get(vel_target, names)
    else:
        skipped.append(Skipped("joint velocity errors", "needs qd_meas and qd_des (or qd_id)"))
    if robot is None:
        skipped.append(
            Skipped("torque limits", "no robot model given: ratios and times over limits are null")
        )
    torques = [q for q in ("tau", "tau_ff", "tau_meas") if dataset.has(q)]
    out: dict[str, Any] = {}
    for j, name in enumerate(names):
        rated = float(robot.torque_rated[j]) if robot is not None else math.inf
        peak = float(robot.torque_peak[j]) if robot is not None else math.inf
        group = "other"
        if robot is not None:
            group = "skeleton" if name in robot.skeleton_joints else "vectoring"
        entry: dict[str, Any] = {
            "group": group,
            "limit": {"tau_rated": _num(rated), "tau_peak": _num(peak)},
        }
        if q_err is not None:
            entry["q_error"] = _stats(q_err[:, j], t)
        if qd_err is not None:
            entry["qd_error"] = _stats(qd_err[:, j], t)
        for qname in torques:
            entry[qname] = _usage(dataset.get(qname, [name])[:, 0], rated, peak, dt, t)
        out[name] = entry
    totals: dict[str, Any] = {
        "q_error_target": target_name or None,
        "qd_error_target": vel_target or None,
    }
    if robot is not None:
        for group, idx in (("skeleton", robot.skeleton_idx), ("vectoring", robot.vectoring_idx)):
            if q_err is not None and idx.size:
                totals[f"{group}_q_error_max"] = _stats(q_err[:, idx])["max"]
            if qd_err is not None and idx.size:
                totals[f"{group}_qd_error_max"] = _stats(qd_err[:, idx])["max"]
    for qname in torques:
        ratios = [out[n][qname].get("ratio_to_rated") for n in names]
        finite = [r for r in ratios if r is not None]
        totals[f"{qname}_max_ratio_to_rated"] = max(finite) if finite else None
        sat = dataset.get(qname, names)
        if robot is not None:
            over = np.abs(sat) >= robot.torque_peak * (1.0 - SATURATION_REL)
            totals[f"{qname}_time_saturated"] = float(np.sum(dt[np.any(over, axis=1)]))
            over_rated = np.abs(sat) > robot.torque_rated
            totals[f"{qname}_time_over_rated"] = float(np.sum(dt[np.any(over_rated, axis=1)]))
    return out, totals


# -- rotors -------------------------------------------------------------------------------------


def _rotor_section(
    dataset: Dataset, robot: RobotModel | None, skipped: list[Skipped]
) -> tuple[dict[str, Any], dict[str, Any]]:
    names = list(robot.rotor_names) if robot is not None else list(dataset.rotor_names)
    dt, t = dataset.dt(), dataset.t
    has_cmd, has_req = dataset.has("thrust"), dataset.has("thrust_requested")
    if not has_cmd:
        skipped.append(Skipped("thrust command", "no thrust (after clamping) in the log"))
    if not has_req:
        skipped.append(
            Skipped("requested thrust", "no thrust_requested (before clamping) in the log")
        )
    if robot is None:
        skipped.append(
            Skipped("thrust limits", "no robot model given: saturation and clamping not checked")
        )
    out: dict[str, Any] = {}
    clamped_time = 0.0
    saturated_any = np.zeros(dataset.n_steps, dtype=bool)
    for r, name in enumerate(names):
        lo = float(robot.thrust_min[r]) if robot is not None else -math.inf
        hi = float(robot.thrust_max[r]) if robot is not None else math.inf
        entry: dict[str, Any] = {"limit": {"thrust_min": _num(lo), "thrust_max": _num(hi)}}
        if has_cmd:
            lam = dataset.get("thrust", [name])[:, 0]
            ok = np.isfinite(lam)
            if np.any(ok):
                at_max = ok & (lam >= hi - THRUST_TOL)
                at_min = ok & (lam <= lo + THRUST_TOL)
                saturated_any |= at_max | at_min
                entry["thrust"] = {
                    "max": _num(np.max(lam[ok])),
                    "min": _num(np.min(lam[ok])),
                    "mean": _num(np.mean(lam[ok])),
                    "t_max": _num(t[int(np.argmax(np.where(ok, lam, -np.inf)))]),
                    "ratio_to_max": _ratio(_num(np.max(lam[ok])), hi),
                    "time_at_max": float(np.sum(dt[at_max])) if robot is not None else None,
                    "time_at_min": float(np.sum(dt[at_min])) if robot is not None else None,
                }
        req = dataset.raw.get(f"thrust_requested.{name}")
        if has_req and req is not None and req.size:
            v = req.values
            clip = np.clip(v, lo, hi)
            excess = np.abs(v - clip)
            clamped = excess > THRUST_TOL
            share = float(np.mean(clamped))
            entry["requested"] = {
                "max": _num(np.max(v)),
                "min": _num(np.min(v)),
                "samples": int(v.size),
                "samples_clamped": int(np.count_nonzero(clamped)),
                "share_clamped": share,
                "time_clamped": share * dataset.duration,
                "max_excess": _num(np.max(excess)),
            }
            clamped_time = max(clamped_time, share * dataset.duration)
            cmd = dataset.raw.get(f"thrust.{name}")
            if cmd is not None and cmd.size:
                # Pair each request with the command of its own cycle (nearest in time).
                after = np.clip(np.searchsorted(cmd.t_ns, req.t_ns), 0, cmd.size - 1)
                before = np.clip(after - 1, 0, cmd.size - 1)
                closer = np.abs(cmd.t_ns[before] - req.t_ns) <= np.abs(cmd.t_ns[after] - req.t_ns)
                near = np.where(closer, before, after)
                entry["command_vs_clamped_request"] = _stats(cmd.values[near] - clip)
        out[name] = entry
    totals: dict[str, Any] = {}
    if has_cmd:
        lam = dataset.get("thrust", names)
        totals["max_thrust"] = _num(np.nanmax(lam)) if np.any(np.isfinite(lam)) else None
        if robot is not None:
            totals["time_saturated"] = float(np.sum(dt[saturated_any]))
    if has_req:
        totals["time_clamped_max_rotor"] = clamped_time
    return out, totals


def _solve_times(dataset: Dataset, skipped: list[Skipped]) -> dict[str, Any]:
    raw = dataset.raw.get("solve_time")
    if raw is None or raw.size == 0:
        skipped.append(Skipped("solve_time_us", "no ID solve time in the log"))
        return {}
    us = raw.values[np.isfinite(raw.values)] * 1e6
    if us.size == 0:
        return {"count": 0}
    span = (raw.t_ns[-1] - raw.t_ns[0]) / 1e9 if raw.size > 1 else 0.0
    return {
        "count": int(us.size),
        "mean": _num(np.mean(us)),
        "median": _num(np.median(us)),
        "p95": _num(np.percentile(us, 95.0)),
        "p99": _num(np.percentile(us, 99.0)),
        "max": _num(np.max(us)),
        "min": _num(np.min(us)),
        "rate_hz": _num((raw.size - 1) / span) if span > 0 else None,
    }


# -- ID consistency -----------------------------------------------------------------------------


def _logged_thrust(dataset: Dataset, names: list[str]) -> tuple[np.ndarray, str]:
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
) -> dict[str, Any]:
    """Re-solve dynarm's ID QP on the logged targets and compare with the logged τ and λ.

    Inputs per step: q = ``q_id`` (else ``q_des``, else ``q_meas``), q̇ = ``qd_id`` (else
    ``qd_des``, else ``qd_meas``), q̈ = ``qdd``. The ID is rebuilt from the ``id:`` section of
    the scenario embedded in a dynarm log (its weights — a Table III case or explicit
    ``id.weights`` —, torque limit set, solver and form); ``case`` replaces its weights by
    those of a Table III case; a run without an embedded scenario (a bag) uses case C, peak
    limits, daqp and the reduced form unless given. The rotor limits are the robot's.

    Returns:
        JSON-ready dict: ``steps_checked``, inputs used, per-joint ``tau_diff`` and per-rotor
        ``thrust_diff`` (max, RMS, time of the max), ``rnea_diff`` (logged RNEA torque vs the
        model's), ``tau_by_thrust_diff`` (logged Bλ vs B(q) λ_logged), ``logged_residual``
        (``|τ + Bλ − rnea|``, logged values), ``flagged_steps``, ``consistent`` (max diffs within
        the tolerances) — or ``{"skipped": reason}``.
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
        return {"skipped": f"needs the ID's targets for every joint: missing {', '.join(missing)}"}
    tau_log = dataset.get("tau", names) if dataset.has("tau") else None
    lam_log, lam_src = _logged_thrust(dataset, rotors)
    if tau_log is None and not lam_src:
        return {"skipped": "the log has neither the ID torque (tau) nor thrust"}
    setup = _logged_id_setup(dataset.scenario_yaml)
    if isinstance(setup, str):
        return {"skipped": setup}
    if case is not None and case not in TABLE_III_WEIGHTS:
        return {
            "skipped": f"unknown weight case {case!r} (allowed: {', '.join(TABLE_III_WEIGHTS)})"
        }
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
        return {"skipped": f"the log's scenario: {exc}"}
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
        return {"skipped": "no step has finite q, q̇ and q̈ for every joint"}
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
    tau_max = _stats(d_tau, None)["max"] if tau_log is not None else None
    lam_max = _stats(d_lam, None)["max"] if lam_src else None
    checks = [v <= tol for v, tol in ((tau_max, tol_tau), (lam_max, tol_thrust)) if v is not None]
    return {
        "steps_checked": int(n),
        "steps_total": dataset.n_steps,
        "inputs": {
            "q": q_src,
            "qd": qd_src,
            "qdd": qdd_src,
            "tau": "tau" if tau_log is not None else None,
            "thrust": lam_src or None,
        },
        "settings": {
            "case": case,
            "weights": [_weight_json(w1), _weight_json(w2)],
            "torque_limits": torque_limits,
            "solver": solver,
            "form": form,
        },
        "tolerance": {"tau": tol_tau, "thrust": tol_thrust},
        "tau_diff_max": tau_max,
        "thrust_diff_max": lam_max,
        "tau_diff": {name: _stats(d_tau[:, j], t) for j, name in enumerate(names)}
        if tau_log is not None
        else {},
        "thrust_diff": {name: _stats(d_lam[:, r], t) for r, name in enumerate(rotors)}
        if lam_src
        else {},
        "rnea_diff_max": _stats(d_rnea)["max"] if rnea_log is not None else None,
        "tau_by_thrust_diff_max": _stats(d_tbt)["max"] if tbt_log is not None else None,
        "logged_residual_max": _stats(resid)["max"],
        "flagged_steps": flagged,
        "consistent": bool(checks) and all(checks),
    }


# -- LogData ------------------------------------------------------------------------------------


def dataset_to_log(dataset: Dataset, robot: RobotModel | None) -> LogData:
    """A ``kind="sim"`` :class:`~dynarm_cli.log.records.LogData` of the dataset for
    :func:`~dynarm_cli.analysis.summary.summarize` and the report.

    Fields: ``q``/``qd`` the ID's (``q_id``/``qd_id``, else the commands), ``qdd``, ``q_des``/
    ``qd_des`` the commands (else the ID's), ``tau`` the ID torque (else ``tau_ff``),
    ``tau_by_thrust``, ``rnea``, ``thrust`` the requested thrust (fresh samples) over the clamped
    command, ``ee_pos``/``ee_vel`` ground truth or FK, the ee targets, ``solve_time`` [s],
    ``residual`` ``|τ + Bλ − rnea|∞`` of the logged values, ``q_meas``/``qd_meas`` (``None``
    without joint_states), ``tau_applied`` the measured effort, ``thrust_cmd`` the request,
    ``thrust_applied`` the clamped command. A field with no data is NaN; the names of such
    fields are in ``meta.settings["unfilled"]``. A dataset read from a dynarm log gives back
    that log unchanged.
    """
    from dynarm_cli import __version__
    from dynarm_cli.log.records import LogData, LogMeta

    if dataset.log is not None and (
        robot is None or tuple(robot.joint_names) == dataset.log.meta.joint_names
    ):
        return dataset.log
    joints = tuple(robot.joint_names) if robot is not None else dataset.joint_names
    rotors = tuple(robot.rotor_names) if robot is not None else dataset.rotor_names
    n, nq, nr = dataset.n_steps, len(joints), len(rotors)
    unfilled: list[str] = []

    def first(field: str, *options: str, labels: tuple[str, ...] = joints) -> np.ndarray:
        for name in options:
            if dataset.has(name):
                return dataset.get(name, labels)
        unfilled.append(field)
        return np.full((n, len(labels)), np.nan)

    def optional(*options: str, labels: tuple[str, ...] = joints) -> np.ndarray | None:
        for name in options:
            if dataset.has(name):
                return dataset.get(name, labels)
        return None

    xyz = ("x", "y", "z")
    pos, vel, _source, _extra = ee_actual(dataset, robot)
    if pos is None:
        unfilled.append("ee_pos")
        pos = np.full((n, 3), np.nan)
    if vel is None:
        unfilled.append("ee_vel")
        vel = np.full((n, 3), np.nan)
    tau = first("tau", "tau", "tau_ff")
    tbt = first("tau_by_thrust", "tau_by_thrust")
    rnea = first("rnea", "rnea")
    lam, lam_src = _logged_thrust(dataset, list(rotors))
    if not lam_src:
        unfilled.append("thrust")
    solve = dataset.get("solve_time", ("",))[:, 0] if dataset.has("solve_time") else None
    if solve is None:
        unfilled.append("solve_time")
        solve = np.full(n, np.nan)
    with np.errstate(invalid="ignore"):
        residual = np.max(np.abs(tau + tbt - rnea), axis=1) if nq else np.zeros(n)
    if robot is not None:
        rated, peak, vmax = robot.torque_rated, robot.torque_peak, robot.velocity_max
        tmin, tmax = robot.thrust_min, robot.thrust_max
        skeleton, vectoring = robot.skeleton_joints, robot.vectoring_joints
        robot_name = robot.name
    else:
        rated = peak = vmax = np.full(nq, np.inf)
        tmin, tmax = np.full(nr, -np.inf), np.full(nr, np.inf)
        skeleton, vectoring, robot_name = (), (), "unknown"
    q = first("q", "q_id", "q_des")
    qd = first("qd", "qd_id", "qd_des")
    qdd = first("qdd", "qdd")
    q_des = first("q_des", "q_des", "q_id")
    qd_des = first("qd_des", "qd_des", "qd_id")
    pos_target = first("ee_pos_target", "ee_pos_target", labels=xyz)
    vel_target = first("ee_vel_target", "ee_vel_target", labels=xyz)
    acc_target = first("ee_acc_target", "ee_acc_target", labels=xyz)
    dt = np.median(np.diff(dataset.t)) if n > 1 else 0.0
    meta = LogMeta(
        kind="sim",
        robot_name=robot_name,
        joint_names=joints,
        skeleton_joints=skeleton,
        vectoring_joints=vectoring,
        rotor_names=rotors,
        torque_min=-peak,
        torque_max=peak,
        torque_rated=rated,
        torque_peak=peak,
        velocity_max=vmax,
        thrust_min=tmin,
        thrust_max=tmax,
        rate_hz=1.0 / dt if dt > 0 else 1.0,
        scenario_name=dataset.name,
        scenario_yaml="",
        scenario_hash="",
        versions={"dynarm": __version__},
        settings={
            "source": dataset.source_format,
            "files": ", ".join(dataset.files),
            "topic_map": dataset.topic_map,
            "grid": dataset.grid,
            "actuator_limits": "peak",
            "torque_limits": "peak",
            "unfilled": ",".join(unfilled),
        },
    )
    thrust_cmd = optional("thrust_requested", labels=rotors)
    return LogData(
        meta=meta,
        t=dataset.t.copy(),
        q=q,
        qd=qd,
        qdd=qdd,
        q_des=q_des,
        qd_des=qd_des,
        tau=tau,
        tau_by_thrust=tbt,
        rnea=rnea,
        thrust=lam,
        ee_pos=pos,
        ee_vel=vel,
        ee_pos_target=pos_target,
        ee_vel_target=vel_target,
        ee_acc_target=acc_target,
        status=["logged"] * n,
        solve_time=solve,
        residual=residual,
        active_limits=[()] * n,
        flagged=np.zeros(n, dtype=bool),
        q_meas=optional("q_meas"),
        qd_meas=optional("qd_meas"),
        tau_applied=optional("tau_meas"),
        thrust_cmd=thrust_cmd,
        thrust_applied=optional("thrust", labels=rotors),
        complete=True,
        error="",
        path=dataset.files[0] if dataset.files else None,
    )


# -- public API ---------------------------------------------------------------------------------


def analyze(
    dataset: Dataset,
    robot: RobotModel | None,
    *,
    id_check: bool = True,
    id_case: str | None = None,
    torque_limits: str | None = None,
    solver: str | None = None,
    form: str | None = None,
    id_max_steps: int = ID_MAX_STEPS,
    tol_tau: float = ID_TOL_TAU,
    tol_thrust: float = ID_TOL_THRUST,
) -> dict[str, Any]:
    """All metrics of one run as a JSON-ready dict (see the module docstring).

    Keys: ``analysis_version``, ``name``, ``source`` (provenance: files, format, topic map, grid,
    alignment, topics used, quantities), ``steps``, ``duration`` [s], ``ee`` (source,
    ``pos_error`` / ``vel_error`` per axis and norm: max, rms, t_max [m], [m/s], [s]),
    ``joints`` (per joint: ``q_error``, ``qd_error``, ``tau`` / ``tau_ff`` / ``tau_meas`` usage),
    ``joint_totals``, ``rotors`` (per rotor: ``thrust``, ``requested``,
    ``command_vs_clamped_request``), ``rotor_totals``, ``solve_time_us``, ``is_transforming``,
    ``id_check`` (:func:`id_consistency`), ``dynarm_summary``
    (:func:`~dynarm_cli.analysis.summary.summarize` of :func:`dataset_to_log`) and ``skipped``
    (``[{what, reason}]``: everything the ingest and the analysis left out).

    Args:
        dataset: the run.
        robot: the robot model (``None``: no FK, limits or ID check; listed in ``skipped``).
        id_check: run the ID consistency check (needs ``robot``).
        id_case, torque_limits, solver, form: ID settings of the check (see
            :func:`id_consistency`).
        id_max_steps: at most this many steps are re-solved.
        tol_tau, tol_thrust: consistency tolerances [N·m], [N].
    """
    from dynarm_cli.metrics.summary import summarize

    skipped: list[Skipped] = list(dataset.skipped)
    if robot is not None:
        absent = [n for n in robot.joint_names if n not in dataset.joint_names]
        unknown = [n for n in dataset.joint_names if n not in robot.joint_names]
        if absent:
            skipped.append(
                Skipped(
                    f"joints {', '.join(absent)}",
                    f"robot {robot.name} has them but the log does not"
                    + (f" (it has {', '.join(unknown)}: map names with rename)" if unknown else ""),
                )
            )
        absent_rotors = [n for n in robot.rotor_names if n not in dataset.rotor_names]
        if absent_rotors and dataset.rotor_names:
            skipped.append(
                Skipped(
                    f"rotors {', '.join(absent_rotors)}",
                    f"robot {robot.name} has them but the log names {', '.join(dataset.rotor_names)}",
                )
            )
    joints, joint_totals = _joint_section(dataset, robot, skipped)
    rotors, rotor_totals = _rotor_section(dataset, robot, skipped)
    out: dict[str, Any] = {
        "analysis_version": ANALYSIS_VERSION,
        "name": dataset.name,
        "robot": robot.name if robot is not None else None,
        "source": dataset.provenance(),
        "steps": dataset.n_steps,
        "duration": dataset.duration,
        "ee": _ee_section(dataset, robot, skipped),
        "joints": joints,
        "joint_totals": joint_totals,
        "rotors": rotors,
        "rotor_totals": rotor_totals,
        "solve_time_us": _solve_times(dataset, skipped),
    }
    if dataset.has("is_transforming"):
        flag = dataset.get("is_transforming")[:, 0]
        ok = np.isfinite(flag)
        on = ok & (flag > 0.5)
        out["is_transforming"] = {
            "time": float(np.sum(dataset.dt()[on])),
            "share": float(np.count_nonzero(on)) / float(max(1, int(np.count_nonzero(ok)))),
        }
    if not id_check:
        out["id_check"] = {"skipped": "not requested"}
    elif robot is None:
        out["id_check"] = {"skipped": "no robot model given"}
    else:
        out["id_check"] = id_consistency(
            dataset,
            robot,
            case=id_case,
            torque_limits=torque_limits,
            solver=solver,
            form=form,
            max_steps=id_max_steps,
            tol_tau=tol_tau,
            tol_thrust=tol_thrust,
        )
    if "skipped" in out["id_check"]:
        skipped.append(Skipped("id_check", out["id_check"]["skipped"]))
    log = dataset_to_log(dataset, robot)
    unfilled = [f for f in log.meta.settings.get("unfilled", "").split(",") if f]
    for f in unfilled:
        skipped.append(Skipped(f"log field {f}", "no data in the bag: NaN in the report"))
    out["dynarm_summary"] = summarize(log).to_json()
    seen: set[tuple[str, str]] = set()
    out["skipped"] = []
    for s in skipped:
        if (s.what, s.reason) not in seen:
            seen.add((s.what, s.reason))
            out["skipped"].append(s.as_dict())
    return json_ready(out)


def _get(result: dict[str, Any], *path: str) -> Any:
    node: Any = result
    for key in path:
        if not isinstance(node, dict) or key not in node:
            return None
        node = node[key]
    return node


#: Columns of :func:`compare_runs`: column → path into an :func:`analyze` result.
COMPARE_COLUMNS: dict[str, tuple[str, ...]] = {
    "duration": ("duration",),
    "steps": ("steps",),
    "ee_source": ("ee", "source"),
    "ee_pos_error_max": ("ee", "pos_error", "norm", "max"),
    "ee_pos_error_rms": ("ee", "pos_error", "norm", "rms"),
    "ee_vel_error_max": ("ee", "vel_error", "norm", "max"),
    "skeleton_q_error_max": ("joint_totals", "skeleton_q_error_max"),
    "vectoring_q_error_max": ("joint_totals", "vectoring_q_error_max"),
    "tau_max_ratio_to_rated": ("joint_totals", "tau_max_ratio_to_rated"),
    "tau_time_over_rated": ("joint_totals", "tau_time_over_rated"),
    "tau_meas_time_saturated": ("joint_totals", "tau_meas_time_saturated"),
    "max_thrust": ("rotor_totals", "max_thrust"),
    "thrust_time_saturated": ("rotor_totals", "time_saturated"),
    "thrust_time_clamped": ("rotor_totals", "time_clamped_max_rotor"),
    "solve_time_median_us": ("solve_time_us", "median"),
    "solve_time_p95_us": ("solve_time_us", "p95"),
    "solve_time_max_us": ("solve_time_us", "max"),
    "id_tau_diff_max": ("id_check", "tau_diff_max"),
    "id_thrust_diff_max": ("id_check", "thrust_diff_max"),
    "id_consistent": ("id_check", "consistent"),
}


def compare_runs(results: Sequence[dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per :func:`analyze` result, for a table comparing runs.

    Each row has ``run`` (the run name; ``#i`` suffixes make duplicates unique), ``files``,
    every column of :data:`COMPARE_COLUMNS` (``None`` when the run lacks it) and ``skipped``
    (the number of skipped items).
    """
    rows: list[dict[str, Any]] = []
    seen: dict[str, int] = {}
    for i, result in enumerate(results):
        name = str(result.get("name") or f"run{i + 1}")
        seen[name] = seen.get(name, 0) + 1
        if seen[name] > 1:
            name = f"{name}#{seen[name]}"
        row: dict[str, Any] = {
            "run": name,
            "files": ", ".join(_get(result, "source", "files") or []),
        }
        for column, path in COMPARE_COLUMNS.items():
            row[column] = _get(result, *path)
        row["skipped"] = len(result.get("skipped") or [])
        rows.append(row)
    return rows
