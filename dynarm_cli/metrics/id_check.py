"""Typed result of the ID consistency check (see :func:`dynarm_cli.runs.id_check.id_consistency`)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

from dynarm_cli.metrics.result import JsonResult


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
class DiffStats(JsonResult):
    """``max`` of ``|x|``, ``rms``, time of the max [s] and finite ``samples`` of a difference."""

    max: float | None
    rms: float | None
    t_max: float | None
    samples: int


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
    tau_diff: dict[str, DiffStats] = field(default_factory=dict)
    thrust_diff: dict[str, DiffStats] = field(default_factory=dict)
    rnea_diff_max: float | None = None
    tau_by_thrust_diff_max: float | None = None
    logged_residual_max: float | None = None
    flagged_steps: int | None = None
    consistent: bool = False
