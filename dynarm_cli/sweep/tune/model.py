"""What ``dynarm tune`` searches and returns: objectives, the power model, evaluations, result."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from dynarm_cli.sweep.errors import TuneError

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
