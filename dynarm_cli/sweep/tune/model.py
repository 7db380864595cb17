"""What ``dynarm tune`` searches and returns: settings, objective terms, evaluations, result."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from dynarm_cli.config import validate_model
from dynarm_cli.sweep.errors import TuneError

#: Objective term -> description (units); every term is smaller-is-better except
#: ``thrust_margin``, which enters the weighted sum with a minus sign (it is maximised).
OBJECTIVES: dict[str, str] = {
    "energy": "electrical energy of rotors (momentum theory) and joints (motor constants) [J]",
    "peak_torque": "max over skeleton joints of peak |τ| / rated torque [-]",
    "thrust_margin": "min over rotors and steps of (λ_max − λ) / λ_max [-] (maximised)",
    "tracking_error": "max end-effector position error [m]",
}
#: An objective term's name.
ObjectiveTerm = Literal["energy", "peak_torque", "thrust_margin", "tracking_error"]


def _default_objective() -> dict[ObjectiveTerm, float]:
    return {"energy": 1.0}


#: Optimisers: scipy's bounded Powell and Nelder–Mead, seeded differential evolution, and
#: optuna's seeded TPE (optional extra ``dynarm[tune]``; for noisy simulation objectives).
METHODS: tuple[str, ...] = ("powell", "nelder-mead", "differential_evolution", "tpe")
#: Default tracking-error bound [m] per mode (the IK accuracy of a plan; a closed loop's).
DEFAULT_TRACKING_BOUND: dict[str, float] = {"plan": 1e-3, "simulate": 1e-2}
#: Objective value given to infeasible points inside the search.
INFEASIBLE_PENALTY = 1e12


class TuneSettings(BaseModel):
    """The request of ``dynarm tune`` (CLI options; docs/design.md, "dynarm tune").

    Attributes:
        objective: term -> weight > 0 (a single term or a weighted mix).
        mode: score each weight set by a plan or a simulation.
        method: the optimiser (:data:`METHODS`).
        seed: seed of the stochastic optimiser (same seed, same history).
        max_evaluations: budget of runs, Table III's included.
        bounds: ``(low, high)`` of every weight, ``0 < low < high``.
        max_tracking_error: end-effector error bound [m]; ``None``: per mode default.
        mechanical_power: add the positive joint mechanical power to the energy.
        tune_torque: search W1 of the skeleton joints (else held).
        tune_thrust: search W2 of the rotors (else held).
    """

    model_config = ConfigDict(extra="forbid", frozen=True)

    objective: dict[ObjectiveTerm, float] = Field(default_factory=_default_objective, min_length=1)
    mode: Literal["plan", "simulate"] = "plan"
    method: Literal["powell", "nelder-mead", "differential_evolution", "tpe"] = "powell"
    seed: int = Field(default=0, ge=0)
    max_evaluations: int = Field(default=200, ge=1)
    bounds: tuple[float, float] = (1e-4, 1e3)
    max_tracking_error: float | None = Field(default=None, gt=0)
    mechanical_power: bool = False
    tune_torque: bool = True
    tune_thrust: bool = True

    @field_validator("objective")
    @classmethod
    def _weights_positive(cls, v: dict[str, float]) -> dict[str, float]:
        for key, weight in v.items():
            if not (math.isfinite(weight) and weight > 0):
                raise ValueError(f"weight of {key} must be a finite number > 0, got {weight}")
        return v

    @field_validator("bounds")
    @classmethod
    def _bounds_ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        low, high = v
        if not (math.isfinite(low) and math.isfinite(high) and 0 < low < high):
            raise ValueError(f"must satisfy 0 < low < high, got {low}, {high}")
        return v

    @model_validator(mode="after")
    def _check(self) -> TuneSettings:
        if not (self.tune_torque or self.tune_thrust):
            raise ValueError("nothing to tune: tune_torque and tune_thrust are both off")
        return self

    @property
    def tracking_bound(self) -> float:
        """The tracking-error bound [m] in force."""
        if self.max_tracking_error is not None:
            return self.max_tracking_error
        return DEFAULT_TRACKING_BOUND[self.mode]


def tune_settings(data: dict[object, object], source: str = "dynarm tune") -> TuneSettings:
    """Validate a tune request; a bad value is one :class:`TuneError` line naming the key."""
    return validate_model(TuneSettings, data, source, error=TuneError)


def parse_objective(text: str) -> dict[str, float]:
    """``energy`` or ``energy=1,peak_torque=0.5`` -> term -> weight (unknown names are left to
    :func:`tune_settings`, which lists the allowed ones)."""
    out: dict[str, float] = {}
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        name, sep, value = part.partition("=")
        try:
            weight = float(value) if sep else 1.0
        except ValueError:
            raise TuneError(
                f"--objective: {part!r}: weight is not a number "
                f"(allowed: TERM or TERM=WEIGHT, TERM one of {', '.join(OBJECTIVES)})"
            ) from None
        out[name.strip()] = weight
    if not out:
        raise TuneError(f"--objective: empty (allowed: {', '.join(OBJECTIVES)}, or TERM=WEIGHT,…)")
    return out


@dataclass(frozen=True)
class TuneEvaluation:
    """One evaluated weight set.

    Attributes:
        index: evaluation number (0-based, order made).
        stage: ``"table_iii:<case>"``, ``"start"`` or ``"search"``.
        torque: W1 diagonal, joint -> weight.
        thrust: W2 diagonal, rotor -> weight.
        feasible: every constraint holds.
        objective: weighted objective (``None`` when the run failed).
        terms: every objective term (:data:`OBJECTIVES`) of the run.
        mean_power: mean electrical power [W].
        peak_abs_tau: max skeleton peak |τ| [N·m].
        max_thrust: max λ [N].
        violations: the constraints violated (text), empty when feasible.
        error: the error of a run that failed, else ``None``.
    """

    index: int
    stage: str
    torque: dict[str, float]
    thrust: dict[str, float]
    feasible: bool
    objective: float | None
    terms: dict[str, float | None]
    mean_power: float | None = None
    peak_abs_tau: float | None = None
    max_thrust: float | None = None
    violations: tuple[str, ...] = ()
    error: str | None = None


@dataclass(frozen=True)
class TuneResult:
    """Outcome of :func:`~dynarm_cli.sweep.tune.search.tune`.

    Attributes:
        scenario_name: the tuned scenario.
        settings: the request.
        best: the best feasible evaluation, ``None`` when none is feasible.
        evaluations: every evaluation, in the order made (the search history).
        power_model: the power constants used (JSON form).
        optimizer_message: scipy's termination message.
        tuned_joints: the joints whose W1 was searched (the skeleton joints, or none).
    """

    scenario_name: str
    settings: TuneSettings
    best: TuneEvaluation | None
    evaluations: tuple[TuneEvaluation, ...]
    power_model: dict[str, Any]
    optimizer_message: str
    tuned_joints: tuple[str, ...] = ()

    @property
    def value(self) -> float | None:
        """Objective at the chosen weights."""
        return self.best.objective if self.best is not None else None

    def table_iii(self) -> dict[str, TuneEvaluation]:
        """Table III case -> its evaluation (when the search evaluated them)."""
        return {
            e.stage.split(":", 1)[1]: e for e in self.evaluations if e.stage.startswith("table_iii")
        }

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready description of the result."""
        return {
            "scenario": self.scenario_name,
            "settings": self.settings.model_dump(mode="json"),
            "objective_terms": {k: OBJECTIVES[k] for k in self.settings.objective},
            "tracking_bound": self.settings.tracking_bound,
            "power_model": self.power_model,
            "optimizer_message": self.optimizer_message,
            "feasible": self.best is not None,
            "value": self.value,
            "best": asdict(self.best) if self.best is not None else None,
            "table_iii": {case: e.objective for case, e in self.table_iii().items()},
            "evaluations": len(self.evaluations),
        }
