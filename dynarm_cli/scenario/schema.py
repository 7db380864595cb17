"""The scenario schema: planner, inverse-dynamics and simulation settings, and the scenario.

A scenario names a robot, a control rate, an end-effector task (:mod:`~dynarm_cli.scenario.tasks`),
the joint-motion planner settings (paper Sec. IV-A), the torque-thrust inverse-dynamics settings
(paper Sec. III-C, eq. (3)-(6)) and the closed-loop simulation settings (Sec. IV-B).
Units: lengths in m, times in s, angles in rad, rates in Hz, speeds in m/s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, StrictBool, StrictInt, StrictStr, ValidationInfo, field_validator

from dynarm_cli.scenario.expect import Bound, check_expect_key
from dynarm_cli.scenario.tasks import Task
from dynarm_cli.scenario.values import (
    Frozen,
    GainField,
    JointName,
    NonNegativeReal,
    OptionKey,
    OptionValue,
    Point,
    PositiveReal,
    Real,
    WeightField,
    WeightSpec,
)

__all__ = [
    "DEFAULT_CASE",
    "DERIVED_KEYS",
    "MAX_DURATION_S",
    "MAX_RATE_HZ",
    "MIN_RATE_HZ",
    "TABLE_III_WEIGHTS",
    "FlightConfig",
    "IDConfig",
    "IKConfig",
    "JointPD",
    "Limits",
    "LogConfig",
    "ModelMismatch",
    "PlannerConfig",
    "Scenario",
    "ScenarioSpec",
    "SensorNoise",
    "SimConfig",
    "Weights",
    "spec_keys",
]

TABLE_III_WEIGHTS: dict[str, tuple[float, float]] = {
    "A": (1.0, 10.0),
    "B": (1.0, 1.0),
    "C": (1.0, 0.1),
    "D": (1.0, 0.01),
}
"""Paper Table III: case -> (W1 scale for joint torque, W2 scale for thrust); W = scale * E."""

DEFAULT_CASE: str = "C"
"""Table III case used when a scenario gives neither ``id.case`` nor ``id.weights``."""

MIN_RATE_HZ: float = 10.0
"""Lowest control rate (``rate_hz``) and physics rate (``sim.step_hz``) [Hz]: at 10 Hz a 0.1 s
motion still has two intervals; arm controllers run at 100 Hz to 1 kHz (docs/scenario.md)."""

MAX_RATE_HZ: float = 100_000.0
"""Highest control rate and physics rate [Hz]: 100 kHz, 100 x the paper's 1 kHz."""

MAX_DURATION_S: float = 3600.0
"""Longest run [s] (task motion + ``hold_after``): one hour; long runs are also bounded by
``limits.max_memory_mib``."""

DEFAULT_MAX_MEMORY_MIB: int = 4096
"""Default ``limits.max_memory_mib`` [MiB]: about 5 minutes of a 1 kHz run on dynarm3."""


class IKConfig(Frozen):
    """Damped least-squares inverse kinematics used to seed and track the joint trajectory."""

    max_iterations: StrictInt = Field(default=100, ge=1, description="integer >= 1")
    tolerance: PositiveReal = Field(
        default=1.0e-9, description="end-effector position error > 0 [m]"
    )
    damping: NonNegativeReal = Field(default=1.0e-8, description="number >= 0")
    max_step: PositiveReal = Field(
        default=0.2, description="largest joint step per iteration > 0 [rad]"
    )


class PlannerConfig(Frozen):
    """Joint-motion generator (paper Sec. IV-A, eq. (7)-(8))."""

    initial_posture: dict[JointName, Real] = Field(
        default_factory=dict, description="mapping joint name -> angle [rad]"
    )
    acceleration: Literal["pinv", "consistent"] = Field(
        default="pinv",
        description="pinv (J+ (a - Jdot qdot)) or consistent (exact time derivative of J+ v)",
    )
    kp: GainField = Field(
        default=0.0, description="number >= 0 or mapping joint -> number >= 0 [1/s^2]"
    )
    kd: GainField = Field(
        default=0.0, description="number >= 0 or mapping joint -> number >= 0 [1/s]"
    )
    ik: IKConfig = Field(default_factory=IKConfig, description="mapping")
    vectoring: Literal["vertical", "hold"] = Field(
        default="vertical", description="vertical (thrust axes along world +z) or hold"
    )
    acceleration_step_threshold: PositiveReal = Field(
        default=1.0,
        description="reference-acceleration step between control steps that plan reports, "
        "number > 0 [m/s^2]",
    )


class Weights(Frozen):
    """Explicit QP weight diagonals; a missing entry falls back to the Table III case."""

    torque: WeightField | None = Field(
        default=None,
        description="W1: number > 0, list of numbers > 0, or mapping joint -> number > 0",
    )
    thrust: WeightField | None = Field(
        default=None,
        description="W2: number > 0, list of numbers > 0, or mapping rotor -> number > 0",
    )


class IDConfig(Frozen):
    """Torque-thrust integrated inverse dynamics (paper eq. (3)-(6))."""

    form: Literal["reduced", "full"] = Field(
        default="reduced", description="reduced (QP over lambda) or full (QP over [tau; lambda])"
    )
    solver: StrictStr = Field(
        default="daqp", min_length=1, description="a qpsolvers backend name, e.g. daqp, osqp"
    )
    case: Literal["A", "B", "C", "D"] | None = Field(default=None, description="A, B, C, D or null")
    weights: Weights | None = Field(default=None, description="mapping with keys torque, thrust")
    torque_limits: Literal["peak", "rated"] = Field(default="peak", description="peak or rated")
    on_infeasible: Literal["stop", "least_violation"] = Field(
        default="stop", description="stop or least_violation"
    )
    solver_options: dict[OptionKey, OptionValue] = Field(
        default_factory=dict, description="mapping option name -> string, bool or number"
    )

    def weights_resolved(self) -> tuple[WeightSpec, WeightSpec]:
        """Return ``(W1, W2)`` diagonals: explicit weights first, else the Table III case scales.

        With neither ``case`` nor ``weights`` the default is case C (paper Sec. V-C).
        """
        base_torque, base_thrust = TABLE_III_WEIGHTS[self.case or DEFAULT_CASE]
        explicit = self.weights or Weights()
        torque = explicit.torque if explicit.torque is not None else base_torque
        thrust = explicit.thrust if explicit.thrust is not None else base_thrust
        return torque, thrust


# --------------------------------------------------------------------------------------------
# Closed-loop simulation
# --------------------------------------------------------------------------------------------


class JointPD(Frozen):
    """Joint torque PD added to the feed-forward command (paper Sec. IV-B)."""

    kp: GainField = Field(description="number >= 0 or mapping joint -> number >= 0 [N·m/rad]")
    kd: GainField = Field(description="number >= 0 or mapping joint -> number >= 0 [N·m·s/rad]")


class SensorNoise(Frozen):
    """Gaussian noise on the measured state (standard deviations); the ``base_*`` keys apply
    with ``base: floating`` only (docs/flight.md, "Realism")."""

    q: NonNegativeReal = Field(default=0.0, description="number >= 0 [rad]")
    qd: NonNegativeReal = Field(default=0.0, description="number >= 0 [rad/s]")
    base_position: NonNegativeReal = Field(
        default=0.0, description="number >= 0, per world axis [m]"
    )
    base_attitude: NonNegativeReal = Field(
        default=0.0, description="number >= 0, per base axis (rotation vector) [rad]"
    )
    base_velocity: NonNegativeReal = Field(
        default=0.0, description="number >= 0, per base axis [m/s]"
    )
    base_angular_velocity: NonNegativeReal = Field(
        default=0.0, description="number >= 0, per base axis [rad/s]"
    )


class ModelMismatch(Frozen):
    """Scale of the simulated robot's link masses and inertias vs the controller's model."""

    mass_scale: PositiveReal = Field(default=1.0, description="number > 0")
    inertia_scale: PositiveReal = Field(default=1.0, description="number > 0")


class SimConfig(Frozen):
    """Closed-loop dynamics simulation in DART (paper Sec. IV-B, V-C)."""

    step_hz: PositiveReal = Field(
        default=1000.0,
        ge=MIN_RATE_HZ,
        le=MAX_RATE_HZ,
        description="physics rate, an integer multiple of rate_hz, 10 ... 100000 [Hz]",
    )
    controller: Literal["integrated", "separated", "quasi_static"] = Field(
        default="integrated",
        description="integrated (torque-thrust ID), separated or quasi_static (Table I baselines)",
    )
    joint_pd: JointPD = Field(
        default_factory=lambda: JointPD(kp=100.0, kd=3.0), description="mapping with kp, kd"
    )
    gimbal_pd: JointPD = Field(
        default_factory=lambda: JointPD(kp=5.0, kd=0.1), description="mapping with kp, kd"
    )
    gimbal_feedforward: StrictBool = Field(
        default=False, description="add the ID torque of the thrust-vectoring joints"
    )
    actuator_limits: Literal["peak", "rated"] = Field(
        default="peak", description="joint-torque saturation of the commands: peak or rated"
    )
    rotor_time_constant: NonNegativeReal = Field(
        default=0.0, description="first-order thrust lag, 0 = none [s]"
    )
    thrust_noise: NonNegativeReal = Field(default=0.0, description="thrust noise std [N]")
    sensor_noise: SensorNoise = Field(default_factory=SensorNoise, description="mapping")
    model_mismatch: ModelMismatch = Field(default_factory=ModelMismatch, description="mapping")
    seed: StrictInt = Field(default=0, ge=0, description="integer >= 0")
    max_flagged_steps: StrictInt = Field(
        default=50, ge=1, description="consecutive least-violation steps before stopping"
    )
    joint_limit_margin: NonNegativeReal = Field(
        default=0.1, description="overshoot of a joint limit that counts as divergence [rad]"
    )
    max_ee_error: PositiveReal = Field(
        default=0.5, description="end-effector tracking error that counts as divergence [m]"
    )


class FlightConfig(Frozen):
    """Flight settings of a ``base: floating`` run (docs/flight.md); ignored with a fixed base."""

    controller: Literal["whole_body", "multirotor"] = Field(
        default="whole_body",
        description=(
            "whole_body (flight ID over the whole body) or multirotor (the baseline: rigid "
            "multirotor allocation from the current shape, joints by PD)"
        ),
    )
    base_position: Point = Field(
        default=(0.0, 0.0, 1.5), description="[x, y, z] the base holds, world frame [m]"
    )
    base_kp: PositiveReal = Field(default=25.0, description="base pose PD, number > 0 [1/s²]")
    base_kd: PositiveReal = Field(default=10.0, description="base pose PD, number > 0 [1/s]")
    base_ki: NonNegativeReal = Field(
        default=0.0,
        description=(
            "base pose integral gain in simulate, number >= 0, < base_kp · base_kd, 0 = none [1/s³]"
        ),
    )
    base_integral_limit: PositiveReal = Field(
        default=2.0,
        description="anti-windup bound on each row of base_ki · ∫e, number > 0 [m/s², rad/s²]",
    )
    ee_weight: NonNegativeReal = Field(
        default=100.0,
        description="weight of the end-effector task in the flight ID, number >= 0",
    )
    direction_rate_hz: PositiveReal | None = Field(
        default=None,
        description=(
            "rate of the whole-body controller's direction stage (thrust vectors → gimbal "
            "commands) in simulate, number > 0, <= rate_hz, rate_hz a multiple of it; "
            "unset = every control cycle [Hz]"
        ),
    )
    qp_shortcut: StrictBool = Field(
        default=True,
        description=(
            "true (skip the flight ID backend when no limit binds: exact, status unconstrained) "
            "or false (the backend every step), simulate only"
        ),
    )


class Limits(Frozen):
    """Bounds on the size of a run, checked before anything is allocated (docs/scenario.md)."""

    max_memory_mib: StrictInt = Field(
        default=DEFAULT_MAX_MEMORY_MIB,
        ge=1,
        description="largest estimated memory of a run, integer >= 1 [MiB]",
    )


DEFAULT_TF_RATE_HZ: float = 100.0
"""Default ``log.tf_rate_hz`` [Hz]: Foxglove draws smoothly at 100 Hz, and the robot-drawing
channels then cost a few µs per 1 kHz control step (docs/log-format.md)."""


class LogConfig(Frozen):
    """What the run's log carries beyond the per-step channels (docs/log-format.md)."""

    tf_rate_hz: NonNegativeReal = Field(
        default=DEFAULT_TF_RATE_HZ,
        le=MAX_RATE_HZ,
        description="rate of /tf and the thrust markers, 0 = static channels only [Hz]",
    )
    compression: Literal["zstd", "lz4", "none"] = Field(
        default="zstd", description="MCAP chunk compression: zstd, lz4 or none"
    )
    compression_level: StrictInt | None = Field(
        default=None,
        ge=-7,
        le=22,
        description=(
            "zstd level, integer -7..22 (negative: zstd's fast levels); unset = 3 for a "
            "fixed-base log, -1 for a flight log"
        ),
    )

    @field_validator("compression_level")
    @classmethod
    def _level_is_zstd(cls, level: int | None, info: ValidationInfo) -> int | None:
        """Only zstd takes a level."""
        compression = info.data.get("compression")
        if level is not None and compression != "zstd":
            raise ValueError(f"applies to log.compression: zstd only, not {compression}")
        return level


# --------------------------------------------------------------------------------------------
# Scenario
# --------------------------------------------------------------------------------------------


class ScenarioSpec(Frozen):
    """The user-facing keys of a scenario file (exactly what a YAML file may contain)."""

    name: StrictStr = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="[A-Za-z0-9_.-]+")
    robot: StrictStr = Field(
        min_length=1,
        description="a builtin robot name or a path to a robot YAML relative to the scenario",
    )
    base: Literal["fixed", "floating"] | None = Field(
        default=None,
        description="fixed, floating or null (null: the robot file's base)",
    )
    rate_hz: PositiveReal = Field(
        default=1000.0, ge=MIN_RATE_HZ, le=MAX_RATE_HZ, description="10 <= number <= 100000 [Hz]"
    )
    task: Task = Field(
        description="mapping with key type: min_jerk, circle, figure_eight, waypoints"
    )
    planner: PlannerConfig = Field(default_factory=PlannerConfig, description="mapping")
    id: IDConfig = Field(default_factory=IDConfig, description="mapping")
    sim: SimConfig = Field(default_factory=SimConfig, description="mapping")
    limits: Limits = Field(default_factory=Limits, description="mapping with key max_memory_mib")
    flight: FlightConfig = Field(default_factory=FlightConfig, description="mapping")
    log: LogConfig = Field(
        default_factory=LogConfig,
        description="mapping with keys tf_rate_hz, compression, compression_level",
    )
    expect: dict[str, Bound] = Field(
        default_factory=dict,
        description='mapping summary metric -> {min, max} (docs/sweeps.md, "Gates in CI")',
    )

    @field_validator("expect", mode="before")
    @classmethod
    def _expect_keys(cls, value: object) -> object:
        """Check the metric names' syntax (the names themselves: dynarm_cli.metrics.expect)."""
        if isinstance(value, dict):
            for key in value:
                check_expect_key(key)
        return value

    @field_validator("task")
    @classmethod
    def _duration_bounded(cls, task: Task) -> Task:
        """The run (task motion + ``hold_after``) lasts at most :data:`MAX_DURATION_S`."""
        motion = task.motion_time()
        if not motion + task.hold_after <= MAX_DURATION_S:
            raise ValueError(
                f"lasts {motion + task.hold_after:.6g} s (motion {motion:.6g} s + hold_after "
                f"{task.hold_after:.6g} s) (allowed: at most {MAX_DURATION_S:g} s in all)"
            )
        return task


class Scenario(ScenarioSpec):
    """A validated scenario plus where it came from; build it with :func:`~dynarm_cli.scenario.load_scenario`.

    Attributes beyond the file keys:
        robot_file: absolute path of the robot description YAML.
        source: the file the scenario was read from, as named in error messages.
        base_dir: absolute directory relative robot paths are resolved against.
        source_text: the raw scenario text (for embedding in logs).
        scenario_hash: sha256 hex digest of the file bytes (of the canonical YAML when the
            scenario did not come from a file, or after CLI overrides changed it).
    """

    robot_file: Path
    source: str
    base_dir: Path
    source_text: str
    scenario_hash: str

    @property
    def duration(self) -> float:
        """Total run length [s]: the task's moving time plus ``task.hold_after``."""
        return self.task.motion_time() + self.task.hold_after

    @property
    def dt(self) -> float:
        """Control period [s] (``1 / rate_hz``)."""
        return 1.0 / self.rate_hz

    def weights_resolved(self) -> tuple[WeightSpec, WeightSpec]:
        """Return the ``(W1, W2)`` weight diagonals; see :meth:`IDConfig.weights_resolved`."""
        return self.id.weights_resolved()

    def spec_dict(self) -> dict[str, Any]:
        """The file-level keys as plain YAML/JSON data (lists, floats, strings); an empty
        ``expect`` is left out (see :func:`spec_keys`)."""
        return self.model_dump(mode="json", include=spec_keys(self))


def spec_keys(spec: ScenarioSpec) -> set[str]:
    """The file-level keys written out for ``spec``: every key, ``expect`` only when it has
    bounds (so a scenario without expectations has the canonical YAML and hash it always had)."""
    keys = set(ScenarioSpec.model_fields)
    if not spec.expect:
        keys.discard("expect")
    return keys


DERIVED_KEYS = frozenset(Scenario.model_fields) - frozenset(ScenarioSpec.model_fields)
