"""``dynarm analyze``: every metric of one recorded run, whatever its source.

A dynarm log and a robot bag go through the same code after their adapter
(:mod:`dynarm_cli.runs.sources`): :func:`analyze` takes the :class:`~dynarm_cli.runs.dataset.Dataset`
and returns a :class:`~dynarm_cli.metrics.summary.RunSummary` — the summary of the run's log view
(:func:`~dynarm_cli.metrics.log_view.log_view`) plus the ``analysis`` section
(:class:`~dynarm_cli.metrics.analysis_types.RunAnalysis`): end effector
(:mod:`~dynarm_cli.metrics.ee`), joints, rotors and solve times (:mod:`~dynarm_cli.metrics.usage`)
and the ID consistency check (:mod:`~dynarm_cli.metrics.id_check`). Every metric that cannot be
computed is ``None`` and listed under ``skipped`` with the reason.

A dynarm flight log (``base: floating``) is analysed as it was made
(:mod:`~dynarm_cli.metrics.flight_analysis`): the end effector's forward kinematics from the
measured base pose, the summary's ``flight_metrics`` computed from the log, and the ID check
skipped with the reason.
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli.metrics.analysis_types import (
    ANALYSIS_VERSION,
    RunAnalysis,
    RunSource,
    SkippedItem,
    Transforming,
)
from dynarm_cli.metrics.ee import end_effector
from dynarm_cli.metrics.flight_analysis import flight_analysis
from dynarm_cli.metrics.id_check import (
    ID_MAX_STEPS,
    ID_TOL_TAU,
    ID_TOL_THRUST,
    IDCheck,
    id_consistency,
)
from dynarm_cli.metrics.log_view import log_view
from dynarm_cli.metrics.summary import RunSummary, summarize
from dynarm_cli.metrics.usage import joint_analysis, rotor_analysis, solve_time_stats
from dynarm_cli.runs.dataset import Dataset, Skipped

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel


def _model_mismatch(dataset: Dataset, robot: RobotModel) -> list[Skipped]:
    """Joints and rotors the robot has but the run does not."""
    out: list[Skipped] = []
    absent = [n for n in robot.joint_names if n not in dataset.joint_names]
    unknown = [n for n in dataset.joint_names if n not in robot.joint_names]
    if absent:
        out.append(
            Skipped(
                f"joints {', '.join(absent)}",
                f"robot {robot.name} has them but the log does not"
                + (f" (it has {', '.join(unknown)}: map names with rename)" if unknown else ""),
            )
        )
    absent_rotors = [n for n in robot.rotor_names if n not in dataset.rotor_names]
    if absent_rotors and dataset.rotor_names:
        out.append(
            Skipped(
                f"rotors {', '.join(absent_rotors)}",
                f"robot {robot.name} has them but the log names {', '.join(dataset.rotor_names)}",
            )
        )
    return out


def _transforming(dataset: Dataset) -> Transforming | None:
    if not dataset.has("is_transforming"):
        return None
    flag = dataset.get("is_transforming")[:, 0]
    ok = np.isfinite(flag)
    on = ok & (flag > 0.5)
    return Transforming(
        time=float(np.sum(dataset.dt()[on])),
        share=float(np.count_nonzero(on)) / float(max(1, int(np.count_nonzero(ok)))),
    )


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
) -> RunSummary:
    """The summary of a run with its ``analysis`` section (see the module docstring).

    Args:
        dataset: the run.
        robot: the robot model (``None``: no FK, limits or ID check; listed in ``skipped``).
        id_check: run the ID consistency check (needs ``robot``).
        id_case, torque_limits, solver, form: ID settings of the check replacing those of the
            log's scenario (see :func:`~dynarm_cli.metrics.id_check.id_consistency`).
        id_max_steps: at most this many steps are re-solved.
        tol_tau, tol_thrust: consistency tolerances [N·m], [N].
    """
    skipped: list[Skipped] = list(dataset.skipped)
    flight = flight_analysis(dataset)
    if robot is not None:
        skipped.extend(_model_mismatch(dataset, robot))
    if flight is not None:
        skipped.extend(flight.skipped)
    joints, joint_totals = joint_analysis(dataset, robot, skipped)
    rotors, rotor_totals = rotor_analysis(dataset, robot, skipped)
    ee = end_effector(dataset, robot, skipped, flight.fk_base if flight is not None else None)
    solve = solve_time_stats(dataset, skipped)
    if not id_check:
        check = IDCheck(skipped="not requested")
    elif flight is not None:
        check = IDCheck(skipped=flight.id_check_skipped)
    elif robot is None:
        check = IDCheck(skipped="no robot model given")
    else:
        check = id_consistency(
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
    if check.skipped is not None:
        skipped.append(Skipped("id_check", check.skipped))
    log = log_view(dataset, robot)
    unfilled = [f for f in log.meta.settings.get("unfilled", "").split(",") if f]
    for f in unfilled:
        skipped.append(Skipped(f"log field {f}", "no data in the bag: NaN in the report"))
    seen: dict[tuple[str, str], SkippedItem] = {}
    for s in skipped:
        seen.setdefault((s.what, s.reason), SkippedItem(s.what, s.reason))
    analysis = RunAnalysis(
        analysis_version=ANALYSIS_VERSION,
        name=dataset.name,
        robot=robot.name if robot is not None else None,
        base="floating" if flight is not None else "fixed",
        source=RunSource.from_json(dataset.provenance(), f"{dataset.name} provenance"),
        steps=dataset.n_steps,
        duration=dataset.duration,
        ee=ee,
        joints=joints,
        joint_totals=joint_totals,
        rotors=rotors,
        rotor_totals=rotor_totals,
        solve_time_us=solve,
        id_check=check,
        skipped=tuple(seen.values()),
        is_transforming=_transforming(dataset),
    )
    return replace(
        summarize(log),
        analysis=analysis,
        flight_metrics=flight.metrics if flight is not None else None,
    )
