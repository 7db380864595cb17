"""Scenario files: the YAML schema, the loader and its validation.

A scenario names a robot, a control rate, an end-effector task, the joint-motion planner settings
(paper Sec. IV-A) and the torque-thrust inverse-dynamics settings (paper Sec. III-C, eq. (3)-(6)).
Every user-facing failure — missing file, malformed YAML, unknown key, wrong type, out-of-range or
non-finite number, missing robot file — is raised as :class:`~dynarm_cli.errors.ScenarioError` with
a one-line message of the form::

    <file>: <dotted.key>: <what is wrong> (allowed: <what is allowed>)

Units: lengths in m, times in s, angles in rad, rates in Hz, speeds in m/s. Numbers are validated
strictly: YAML integers are accepted wherever a float is expected, but strings, booleans, NaN and
infinities are not.

Example::

    name: fig5_case_C
    robot: dynarm3
    rate_hz: 1000
    task: {type: min_jerk, start: [1.5, 0, -0.5], goal: [1.5, 0, 0.8], duration: 1.0}
    id: {case: C}
"""

from __future__ import annotations

import hashlib
import math
import numbers
import re
from collections.abc import Hashable, Mapping
from pathlib import Path
from typing import Annotated, Any, Literal, Union, get_args

import yaml
from pydantic import (
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    PlainSerializer,
    PlainValidator,
    StrictBool,
    StrictInt,
    StrictStr,
    ValidationError,
    ValidationInfo,
    field_validator,
)
from pydantic.fields import FieldInfo
from pydantic_core import PydanticCustomError

from dynarm_cli.errors import ScenarioError
from dynarm_cli.resources import (
    ROBOT_FILE,
    builtin_robot_file,
    builtin_robot_names,
    default_scenario_file,
)

__all__ = [
    "DEFAULT_CASE",
    "TABLE_III_WEIGHTS",
    "CircleTask",
    "FigureEightTask",
    "GainSpec",
    "IDConfig",
    "IKConfig",
    "JointPD",
    "MinJerkTask",
    "ModelMismatch",
    "PlannerConfig",
    "Scenario",
    "ScenarioSpec",
    "SensorNoise",
    "SimConfig",
    "Task",
    "Vec3",
    "WaypointsTask",
    "WeightSpec",
    "Weights",
    "builtin_robots",
    "default_scenario",
    "load_scenario",
    "parse_scenario",
    "resolve_robot_file",
    "scenario_to_yaml",
    "with_overrides",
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

Vec3 = tuple[float, float, float]
"""A point or vector ``[x, y, z]`` in the world frame {W} [m]."""

WeightSpec = Union[float, tuple[float, ...], dict[str, float]]  # noqa: UP007 (runtime alias)
"""Diagonal of a QP weight matrix: one scale for every entry, a list with one entry per joint
(W1) or rotor thrust (W2), or a mapping name -> weight (names are checked against the robot
later)."""

GainSpec = Union[float, dict[str, float]]  # noqa: UP007 (runtime alias)
"""A feedback gain: one value for every joint, or a mapping joint name -> value."""

_OPTION_KEY_RE = re.compile(r"[A-Za-z_][A-Za-z0-9_]*")
_SIMPLE_KEY_RE = re.compile(r"[A-Za-z0-9_.-]+")
_MAX_REPORTED_ERRORS = 3
_CLIP = 40


# --------------------------------------------------------------------------------------------
# Value descriptions and scalar validators
# --------------------------------------------------------------------------------------------


def _clip(text: str, limit: int = _CLIP) -> str:
    """Shorten ``text`` to at most ``limit`` characters, marking the cut with an ellipsis."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _got(value: object) -> str:
    """Describe a user-supplied value briefly and on one line, in YAML terms."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, numbers.Number):
        try:
            return _clip(repr(value))
        except ValueError:  # integer too large to convert to text
            return "a very large integer"
    if isinstance(value, str):
        return "string " + _clip(repr(value))
    if isinstance(value, Mapping):
        return f"a mapping with {len(value)} key(s)"
    if isinstance(value, (list, tuple)):
        return f"a list of {len(value)} item(s)"
    return f"a value of type {type(value).__name__}"


def _literal(value: object) -> str:
    """Describe a value given where one of a few words was expected (``'zz'``, ``5``, ``null``)."""
    return _clip(repr(value)) if isinstance(value, str) else _got(value)


def _fmt_num(value: object) -> str:
    """Format a constraint bound from pydantic's error context (``0.0`` -> ``0``)."""
    if isinstance(value, float) and value.is_integer():
        return str(int(value))
    return str(value)


def _fail(message: str) -> PydanticCustomError:
    """A pydantic error whose message is used verbatim (braces in ``message`` are safe)."""
    return PydanticCustomError("dynarm", "{message}", {"message": message})


def _finite_float(value: object) -> float:
    """Accept a real number (YAML int or float) and return it as a finite float.

    Rejects strings, booleans, null, containers, NaN and +-inf, so nothing is silently coerced.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(f"must be a number, got {_got(value)}")
    try:
        result = float(value)
    except (OverflowError, ValueError) as exc:
        raise _fail("must be a finite number, got a number too large for a float") from exc
    if not math.isfinite(result):
        raise _fail(f"must be a finite number, got {_got(value)}")
    return result


#: Public names of the value helpers, shared with other YAML schemas (sweep files).
describe_value = _got
finite_float = _finite_float

Real = Annotated[float, BeforeValidator(_finite_float)]
"""A finite float; YAML integers are accepted and converted."""
PositiveReal = Annotated[Real, Field(gt=0.0)]
NonNegativeReal = Annotated[Real, Field(ge=0.0)]


def _vec3(value: object) -> object:
    """Check that a point is a list of exactly three items before element-wise validation."""
    if not isinstance(value, (list, tuple)):
        raise _fail(f"must be a list of 3 numbers [x, y, z], got {_got(value)}")
    if len(value) != 3:
        raise _fail(f"must be a list of 3 numbers [x, y, z], got {len(value)} item(s)")
    return value


Point = Annotated[tuple[Real, Real, Real], BeforeValidator(_vec3)]
"""A validated ``[x, y, z]`` point [m]."""


def _list_of(value: object, what: str) -> object:
    """Require a YAML list (not a string or mapping) before element-wise validation."""
    if not isinstance(value, (list, tuple)):
        raise _fail(f"must be a list of {what}, got {_got(value)}")
    return value


def _mapping_of_numbers(value: Mapping[Any, Any], *, strictly_positive: bool) -> dict[str, float]:
    """Validate a mapping name -> number (> 0 or >= 0) and return a plain dict of floats."""
    bound = "> 0" if strictly_positive else ">= 0"
    result: dict[str, float] = {}
    for key, item in value.items():
        if not isinstance(key, str) or not key:
            raise _fail(f"key {_got(key)} must be a non-empty string (a joint or rotor name)")
        number = _finite_float(item)
        if number < 0 or (strictly_positive and number == 0):
            raise _fail(f"{key}: must be {bound}, got {_got(number)}")
        result[key] = number
    return result


def _weight_spec(value: object) -> WeightSpec:
    """Validate a QP weight diagonal: number > 0, list of numbers > 0, or mapping name -> > 0."""
    if isinstance(value, Mapping):
        if not value:
            raise _fail("must not be an empty mapping")
        return _mapping_of_numbers(value, strictly_positive=True)
    if isinstance(value, (list, tuple)):
        if not value:
            raise _fail("must not be an empty list")
        items: list[float] = []
        for index, item in enumerate(value):
            try:
                number = _finite_float(item)
            except PydanticCustomError as exc:
                raise _fail(f"item {index}: {exc.message()}") from exc
            if number <= 0:
                raise _fail(f"item {index}: must be > 0, got {_got(number)}")
            items.append(number)
        return tuple(items)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(
            f"must be a number > 0, a list of numbers > 0 or a mapping name -> number > 0, "
            f"got {_got(value)}"
        )
    number = _finite_float(value)
    if number <= 0:
        raise _fail(f"must be > 0, got {_got(number)}")
    return number


def _gain_spec(value: object) -> GainSpec:
    """Validate a feedback gain: number >= 0 or mapping joint name -> number >= 0."""
    if isinstance(value, Mapping):
        return _mapping_of_numbers(value, strictly_positive=False)
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise _fail(
            f"must be a number >= 0 or a mapping joint name -> number >= 0, got {_got(value)}"
        )
    number = _finite_float(value)
    if number < 0:
        raise _fail(f"must be >= 0, got {_got(number)}")
    return number


def _option_value(value: object) -> str | int | float | bool:
    """Validate a solver option value: a string, boolean, integer or finite float (kept as is)."""
    if isinstance(value, (str, bool, int)):
        return value
    if isinstance(value, float):
        return _finite_float(value)
    raise _fail(f"must be a string, boolean, integer or finite number, got {_got(value)}")


def _option_key(value: object) -> str:
    """Validate a solver option name: a Python identifier (it is passed as a keyword argument)."""
    if not isinstance(value, str) or not _OPTION_KEY_RE.fullmatch(value):
        raise _fail(f"option name must be an identifier, got {_got(value)}")
    return value


def _non_empty_name(value: object) -> str:
    """Validate a joint name used as a mapping key."""
    if not isinstance(value, str) or not value:
        raise _fail(f"joint name must be a non-empty string, got {_got(value)}")
    return value


def _as_is(value: object) -> object:
    """Serialize a union-typed value by its runtime type (tuple -> list in JSON mode)."""
    return value


_SERIALIZE_AS_IS = PlainSerializer(_as_is, return_type=Any)
WeightField = Annotated[WeightSpec, PlainValidator(_weight_spec), _SERIALIZE_AS_IS]
GainField = Annotated[GainSpec, PlainValidator(_gain_spec), _SERIALIZE_AS_IS]
OptionValue = Annotated[
    Union[str, int, float, bool],  # noqa: UP007
    PlainValidator(_option_value),
    _SERIALIZE_AS_IS,
]
OptionKey = Annotated[str, PlainValidator(_option_key)]
JointName = Annotated[str, PlainValidator(_non_empty_name)]


class _Frozen(BaseModel):
    """Base of all scenario models: immutable, unknown keys rejected, no str -> number coercion."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --------------------------------------------------------------------------------------------
# Tasks
# --------------------------------------------------------------------------------------------


class MinJerkTask(_Frozen):
    """Straight-line minimum-jerk end-effector move (paper Fig. 5), at rest at both ends."""

    type: Literal["min_jerk"] = Field(description="min_jerk")
    start: Point = Field(description="[x, y, z] in m")
    goal: Point = Field(description="[x, y, z] in m")
    duration: PositiveReal = Field(description="number > 0 [s]")
    hold_after: NonNegativeReal = Field(default=0.0, description="number >= 0 [s]")

    def motion_time(self) -> float:
        """Length of the moving part of the task [s] (``duration``)."""
        return self.duration


def _closed_curve_time(path_length: float, speed: float, ramp_time: float) -> float:
    """Moving time [s] of a constant-speed closed-curve task with smooth start and stop.

    The end effector accelerates from rest to ``speed`` [m/s] over ``ramp_time`` [s] with a
    symmetric smooth speed profile, cruises, and decelerates to rest over another ``ramp_time``. A
    ramp of length T_r with a symmetric profile covers ``speed * T_r / 2`` of arc, so both ramps
    together cover ``speed * T_r`` and a path of length L [m] takes ``T = L / speed + T_r``.
    """
    return path_length / speed + ramp_time


def _check_ramp(ramp_time: float, info: ValidationInfo, arc_per_radius: float) -> float:
    """Require ``ramp_time <= L / speed`` so that the constant-speed phase is not negative."""
    radius, speed, laps = (info.data.get(k) for k in ("radius", "speed", "laps"))
    if isinstance(radius, float) and isinstance(speed, float) and isinstance(laps, int):
        limit = laps * arc_per_radius * radius / speed
        if ramp_time > limit:
            raise _fail(
                f"must be <= path length / speed = {limit:.6g} s (the ramps would overlap), "
                f"got {_got(ramp_time)}"
            )
    return ramp_time


class CircleTask(_Frozen):
    """Constant-speed circle: ``p(θ) = center + radius (cos θ e1 + sin θ e2)``.

    ``(e1, e2)`` are the first and second axis of ``plane`` (yz: (y, z), xz: (x, z), xy: (x, y)),
    θ starts at ``start_angle`` and increases; one lap is ``2 π radius`` of arc.
    """

    type: Literal["circle"] = Field(description="circle")
    center: Point = Field(description="[x, y, z] in m")
    radius: PositiveReal = Field(description="number > 0 [m]")
    speed: PositiveReal = Field(description="tangential speed, number > 0 [m/s]")
    plane: Literal["yz", "xz", "xy"] = Field(default="yz", description="yz, xz, xy")
    laps: StrictInt = Field(default=1, ge=1, description="integer >= 1")
    ramp_time: NonNegativeReal = Field(
        default=0.5, validate_default=True, description="number >= 0 [s]"
    )
    start_angle: Real = Field(default=0.0, description="number [rad]")
    hold_after: NonNegativeReal = Field(default=0.0, description="number >= 0 [s]")

    @field_validator("ramp_time")
    @classmethod
    def _ramp_fits(cls, value: float, info: ValidationInfo) -> float:
        """Check the speed ramps fit into the path."""
        return _check_ramp(value, info, 2.0 * math.pi)

    def path_length(self) -> float:
        """Arc length over all laps [m]: ``laps * 2 π radius``."""
        return self.laps * 2.0 * math.pi * self.radius

    def motion_time(self) -> float:
        """Moving time [s]: ``path_length / speed + ramp_time`` (see :func:`_closed_curve_time`)."""
        return _closed_curve_time(self.path_length(), self.speed, self.ramp_time)


class FigureEightTask(_Frozen):
    """Constant-speed figure eight made of two circles of ``radius`` touching at ``center``.

    The circles lie side by side along the first axis of ``plane`` (paper Fig. 8: yz plane, circles
    side by side in y); one lap traverses both circles, ``4 π radius`` of arc.
    """

    type: Literal["figure_eight"] = Field(description="figure_eight")
    center: Point = Field(description="[x, y, z] in m")
    radius: PositiveReal = Field(description="number > 0 [m]")
    speed: PositiveReal = Field(description="tangential speed, number > 0 [m/s]")
    plane: Literal["yz", "xz", "xy"] = Field(default="yz", description="yz, xz, xy")
    laps: StrictInt = Field(default=1, ge=1, description="integer >= 1")
    ramp_time: NonNegativeReal = Field(
        default=0.5, validate_default=True, description="number >= 0 [s]"
    )
    hold_after: NonNegativeReal = Field(default=0.0, description="number >= 0 [s]")

    @field_validator("ramp_time")
    @classmethod
    def _ramp_fits(cls, value: float, info: ValidationInfo) -> float:
        """Check the speed ramps fit into the path."""
        return _check_ramp(value, info, 4.0 * math.pi)

    def path_length(self) -> float:
        """Arc length over all laps [m]: ``laps * 4 π radius`` (two circles per lap)."""
        return self.laps * 4.0 * math.pi * self.radius

    def motion_time(self) -> float:
        """Moving time [s]: ``path_length / speed + ramp_time`` (see :func:`_closed_curve_time`)."""
        return _closed_curve_time(self.path_length(), self.speed, self.ramp_time)


class WaypointsTask(_Frozen):
    """Pass through ``points[i]`` at ``times[i]``; optionally at rest at every waypoint."""

    type: Literal["waypoints"] = Field(description="waypoints")
    points: Annotated[
        tuple[Point, ...],
        BeforeValidator(lambda v: _list_of(v, "[x, y, z] points")),
        Field(min_length=2),
    ] = Field(description="list of >= 2 points [x, y, z] in m")
    times: Annotated[
        tuple[NonNegativeReal, ...], BeforeValidator(lambda v: _list_of(v, "times"))
    ] = Field(description="list of times >= 0 [s], strictly increasing, one per point")
    stop_at_waypoints: StrictBool = Field(default=False, description="true or false")
    hold_after: NonNegativeReal = Field(default=0.0, description="number >= 0 [s]")

    @field_validator("times")
    @classmethod
    def _times_match_points(
        cls, value: tuple[float, ...], info: ValidationInfo
    ) -> tuple[float, ...]:
        """Check ``times`` has one entry per point and increases strictly."""
        points = info.data.get("points")
        if points is not None and len(value) != len(points):
            raise _fail(f"must have one time per point ({len(points)}), got {len(value)}")
        for index in range(1, len(value)):
            if value[index] <= value[index - 1]:
                raise _fail(
                    f"must be strictly increasing, but times[{index}] = {value[index]!r} "
                    f"<= times[{index - 1}] = {value[index - 1]!r}"
                )
        return value

    def motion_time(self) -> float:
        """Length of the moving part of the task [s] (``times[-1]``)."""
        return self.times[-1]


Task = Annotated[
    Union[MinJerkTask, CircleTask, FigureEightTask, WaypointsTask],  # noqa: UP007
    Field(discriminator="type"),
]
"""An end-effector task, selected by its ``type`` key."""

_TASK_MODELS: dict[str, type[_Frozen]] = {
    "min_jerk": MinJerkTask,
    "circle": CircleTask,
    "figure_eight": FigureEightTask,
    "waypoints": WaypointsTask,
}


# --------------------------------------------------------------------------------------------
# Planner and inverse dynamics
# --------------------------------------------------------------------------------------------


class IKConfig(_Frozen):
    """Damped least-squares inverse kinematics used to seed and track the joint trajectory."""

    max_iterations: StrictInt = Field(default=100, ge=1, description="integer >= 1")
    tolerance: PositiveReal = Field(
        default=1.0e-9, description="end-effector position error > 0 [m]"
    )
    damping: NonNegativeReal = Field(default=1.0e-8, description="number >= 0")
    max_step: PositiveReal = Field(
        default=0.2, description="largest joint step per iteration > 0 [rad]"
    )


class PlannerConfig(_Frozen):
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


class Weights(_Frozen):
    """Explicit QP weight diagonals; a missing entry falls back to the Table III case."""

    torque: WeightField | None = Field(
        default=None,
        description="W1: number > 0, list of numbers > 0, or mapping joint -> number > 0",
    )
    thrust: WeightField | None = Field(
        default=None,
        description="W2: number > 0, list of numbers > 0, or mapping rotor -> number > 0",
    )


class IDConfig(_Frozen):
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


class JointPD(_Frozen):
    """Joint torque PD added to the feed-forward command (paper Sec. IV-B)."""

    kp: GainField = Field(description="number >= 0 or mapping joint -> number >= 0 [N·m/rad]")
    kd: GainField = Field(description="number >= 0 or mapping joint -> number >= 0 [N·m·s/rad]")


class SensorNoise(_Frozen):
    """Gaussian noise on the measured joint state (standard deviations)."""

    q: NonNegativeReal = Field(default=0.0, description="number >= 0 [rad]")
    qd: NonNegativeReal = Field(default=0.0, description="number >= 0 [rad/s]")


class ModelMismatch(_Frozen):
    """Scale of the simulated robot's link masses and inertias vs the controller's model."""

    mass_scale: PositiveReal = Field(default=1.0, description="number > 0")
    inertia_scale: PositiveReal = Field(default=1.0, description="number > 0")


class SimConfig(_Frozen):
    """Closed-loop dynamics simulation in DART (paper Sec. IV-B, V-C)."""

    step_hz: PositiveReal = Field(
        default=1000.0,
        le=1_000_000.0,
        description="physics rate, an integer multiple of rate_hz [Hz]",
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


# --------------------------------------------------------------------------------------------
# Scenario
# --------------------------------------------------------------------------------------------


class ScenarioSpec(_Frozen):
    """The user-facing keys of a scenario file (exactly what a YAML file may contain)."""

    name: StrictStr = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="[A-Za-z0-9_.-]+")
    robot: StrictStr = Field(
        min_length=1,
        description="a builtin robot name or a path to a robot YAML relative to the scenario",
    )
    rate_hz: PositiveReal = Field(
        default=1000.0, le=100_000.0, description="0 < number <= 100000 [Hz]"
    )
    task: Task = Field(
        description="mapping with key type: min_jerk, circle, figure_eight, waypoints"
    )
    planner: PlannerConfig = Field(default_factory=PlannerConfig, description="mapping")
    id: IDConfig = Field(default_factory=IDConfig, description="mapping")
    sim: SimConfig = Field(default_factory=SimConfig, description="mapping")


class Scenario(ScenarioSpec):
    """A validated scenario plus where it came from; build it with :func:`load_scenario`.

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
        """The file-level keys as plain YAML/JSON data (lists, floats, strings)."""
        return self.model_dump(mode="json", include=set(ScenarioSpec.model_fields))


_DERIVED_KEYS = frozenset(Scenario.model_fields) - frozenset(ScenarioSpec.model_fields)


# --------------------------------------------------------------------------------------------
# Error formatting
# --------------------------------------------------------------------------------------------

_LINE_BREAKS = str.maketrans(
    {c: repr(c)[1:-1] for c in "\n\r\v\f\x1c\x1d\x1e\x85\u2028\u2029"},
)


def _one_line(text: str) -> str:
    """Escape every character that would start a new line."""
    return text.translate(_LINE_BREAKS)


def _key_text(key: object) -> str:
    """Render one mapping key or list index of a dotted path."""
    if isinstance(key, str) and _SIMPLE_KEY_RE.fullmatch(key):
        return key
    if isinstance(key, int) and not isinstance(key, bool):
        return f"[{key}]"
    return _clip(repr(key))


def _join_path(parts: list[object]) -> str:
    """Join path elements into ``a.b[0].c``."""
    text = ""
    for part in parts:
        piece = _key_text(part)
        if piece.startswith("[") or not text:
            text += piece
        else:
            text += "." + piece
    return text


def _allowed_keys(model: type[BaseModel]) -> str:
    """Comma-separated user keys of ``model`` in declaration order."""
    return ", ".join(k for k in model.model_fields if k not in _DERIVED_KEYS)


def _nested_model(annotation: object) -> type[BaseModel] | None:
    """The model class a field annotation (possibly ``X | None``) refers to, if any."""
    if isinstance(annotation, type) and issubclass(annotation, BaseModel):
        return annotation
    for arg in get_args(annotation):
        found = _nested_model(arg)
        if found is not None:
            return found
    return None


class _Location:
    """Where a pydantic error points, translated to the user's dotted key path."""

    def __init__(self, loc: tuple[int | str, ...]) -> None:
        self.parts: list[object] = []
        self.field: FieldInfo | None = None
        self.parent: type[BaseModel] | None = ScenarioSpec
        model: type[BaseModel] | None = ScenarioSpec
        in_task_union = False
        for element in loc:
            if in_task_union:
                in_task_union = False
                if isinstance(element, str) and element in _TASK_MODELS:
                    model = _TASK_MODELS[element]
                    continue
            if model is not None:
                self.parent = model
                fields = model.model_fields
                if isinstance(element, str) and element in fields:
                    self.field = fields[element]
                    in_task_union = model is ScenarioSpec and element == "task"
                    model = None if in_task_union else _nested_model(self.field.annotation)
                else:
                    self.field = None
                    model = None
            else:
                self.parent = None
            if element != "[key]":
                self.parts.append(element)
        self.model_here = model

    @property
    def dotted(self) -> str:
        """The dotted key path, or ``(top level)``."""
        return _join_path(self.parts) or "(top level)"


_CONSTRAINT_MESSAGES: dict[str, tuple[str, str]] = {
    "greater_than": (">", "gt"),
    "greater_than_equal": (">=", "ge"),
    "less_than": ("<", "lt"),
    "less_than_equal": ("<=", "le"),
}


def _describe_error(error: Mapping[str, Any]) -> str:
    """Turn one pydantic error into ``dotted.key: what is wrong (allowed: ...)``."""
    loc = _Location(tuple(error.get("loc", ())))
    kind: str = error.get("type", "")
    ctx: Mapping[str, Any] = error.get("ctx") or {}
    value = error.get("input")
    hint = loc.field.description if loc.field is not None else None
    path = loc.dotted
    message: str

    if kind == "extra_forbidden":
        allowed = _allowed_keys(loc.parent) if loc.parent is not None else None
        message = "unknown key" + (f" (allowed: {allowed})" if allowed else "")
        return f"{path}: {message}"
    if kind == "invalid_key":
        allowed = _allowed_keys(loc.parent) if loc.parent is not None else None
        message = f"unknown key {_got(value)}, keys must be strings"
        return f"{path}: {message}" + (f" (allowed: {allowed})" if allowed else "")
    if kind in ("union_tag_invalid", "union_tag_not_found"):
        allowed = ", ".join(_TASK_MODELS)
        if kind == "union_tag_not_found":
            return f"{path}.type: required key is missing (allowed: {allowed})"
        tag = value.get("type") if isinstance(value, Mapping) else ctx.get("tag")
        return f"{path}.type: unknown task type {_literal(tag)} (allowed: {allowed})"
    if kind == "literal_error":
        expected = str(ctx.get("expected", "")).replace("'", "").replace(" or ", ", ")
        return f"{path}: invalid value {_literal(value)} (allowed: {expected})"
    if kind in _CONSTRAINT_MESSAGES:
        symbol, key = _CONSTRAINT_MESSAGES[kind]
        bound = ctx.get(key)
        if isinstance(bound, float) and isinstance(value, int) and not isinstance(value, bool):
            value = float(value)  # a float field given a YAML integer: show the value used
        return f"{path}: must be {symbol} {_fmt_num(bound)}, got {_got(value)}"

    if kind == "missing":
        message = "required key is missing"
    elif kind == "dynarm":
        message = str(error.get("msg", ""))
    elif kind in ("model_type", "model_attributes_type", "dict_type"):
        message = f"must be a mapping, got {_got(value)}"
        if loc.model_here is not None and hint in (None, "mapping"):
            hint = f"mapping with keys {_allowed_keys(loc.model_here)}"
    elif kind in ("tuple_type", "list_type"):
        message = f"must be a list, got {_got(value)}"
    elif kind in ("too_short", "too_long"):
        message = (
            f"must have {'at least' if kind == 'too_short' else 'at most'} "
            f"{ctx.get('min_length', ctx.get('max_length'))} item(s), "
            f"got {ctx.get('actual_length')}"
        )
    elif kind == "string_type":
        message = f"must be a string, got {_got(value)}"
    elif kind == "string_too_short":
        message = "must not be empty"
    elif kind == "string_pattern_mismatch":
        message = f"invalid characters in {_got(value)}"
    elif kind in ("int_type", "int_from_float", "int_parsing"):
        message = f"must be an integer, got {_got(value)}"
    elif kind in ("bool_type", "bool_parsing"):
        message = f"must be true or false, got {_got(value)}"
    else:
        message = str(error.get("msg", kind))
    if hint and "(allowed:" not in message:
        message += f" (allowed: {hint})"
    return f"{path}: {message}"


def _format_validation_error(source: str, exc: ValidationError) -> str:
    """One-line summary of a pydantic ``ValidationError`` (at most a few errors, then a count)."""
    errors = exc.errors(include_url=False)
    described: list[str] = []
    for error in errors:
        text = _describe_error(error)
        if text not in described:
            described.append(text)
    shown = described[:_MAX_REPORTED_ERRORS]
    more = len(described) - len(shown)
    summary = "; ".join(shown) + (f"; ... and {more} more error(s)" if more else "")
    return _one_line(f"{source}: {summary}")


def _error(source: str, message: str) -> ScenarioError:
    """A :class:`ScenarioError` with a one-line ``<source>: <message>``."""
    return ScenarioError(_one_line(f"{source}: {message}"))


# --------------------------------------------------------------------------------------------
# YAML reading
# --------------------------------------------------------------------------------------------


class _UniqueKeySafeLoader(yaml.SafeLoader):
    """PyYAML's SafeLoader, additionally rejecting duplicate keys in a mapping.

    Plain ``yaml.safe_load`` silently keeps the last of two equal keys, which hides typos such as
    a second ``id:`` block. Keys brought in by a ``<<`` merge may still be overridden.
    """

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Hashable, Any]:
        """Construct a mapping after checking its explicit keys are unique."""
        seen: set[object] = set()
        for key_node, _value_node in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=deep)
            try:
                duplicate = key in seen
            except TypeError:  # unhashable; the base class reports it
                continue
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    "while constructing a mapping",
                    node.start_mark,
                    f"found duplicate key {_literal(key)}",
                    key_node.start_mark,
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


def _yaml_message(exc: BaseException) -> str:
    """One-line description of a YAML parse failure, with its 1-based line and column."""
    if isinstance(exc, yaml.MarkedYAMLError):
        parts = [p for p in (exc.context, exc.problem) if p]
        text = ": ".join(parts) if parts else "parse error"
        mark = exc.problem_mark or exc.context_mark
        if mark is not None:
            text += f", line {mark.line + 1}, column {mark.column + 1}"
        return text
    if isinstance(exc, RecursionError):
        return "nesting too deep"
    if isinstance(exc, ValueError) and "integer string conversion" in str(exc):
        return "integer literal with too many digits"
    return " ".join(str(exc).split()) or type(exc).__name__


def _parse_yaml(text: str, source: str) -> object:
    """Parse YAML text safely; every failure becomes a one-line :class:`ScenarioError`."""
    try:
        return yaml.load(text, Loader=_UniqueKeySafeLoader)  # a SafeLoader subclass: safe
    except (yaml.YAMLError, ValueError, TypeError, OverflowError, RecursionError) as exc:
        # ValueError: e.g. integers longer than Python's int/str conversion limit, bad dates.
        raise _error(source, f"not valid YAML: {_yaml_message(exc)}") from None


# --------------------------------------------------------------------------------------------
# Robot resolution
# --------------------------------------------------------------------------------------------


def builtin_robots() -> list[str]:
    """Names of the built-in robots (shipped in the package's ``data/robots/``), sorted."""
    return builtin_robot_names()


def resolve_robot_file(robot: str, base_dir: Path) -> Path | None:
    """Resolve a scenario's ``robot`` value to an existing robot YAML, or ``None``.

    A bare name (no path separator) naming a built-in robot wins; otherwise ``robot`` is a path,
    relative to ``base_dir`` unless absolute. A directory is accepted if it has a ``robot.yaml``.
    """
    if "/" not in robot and "\\" not in robot:
        builtin = builtin_robot_file(robot)
        if builtin is not None:
            return builtin
    try:
        candidate = (base_dir / robot).resolve()
        if candidate.is_dir():
            candidate = candidate / ROBOT_FILE
        return candidate if candidate.is_file() else None
    except (OSError, ValueError, RuntimeError):
        return None


def _robot_not_found(robot: str, base_dir: Path) -> str:
    """Message for an unresolvable ``robot`` value."""
    try:
        where = str((base_dir / robot).resolve())
    except (OSError, ValueError, RuntimeError):
        where = robot
    names = ", ".join(builtin_robots()) or "none installed"
    return (
        f"robot: file not found: {where} (allowed: a builtin robot name ({names}) "
        f"or a path to a robot YAML relative to {base_dir})"
    )


# --------------------------------------------------------------------------------------------
# Public API
# --------------------------------------------------------------------------------------------


def _default_name(source: str) -> str:
    """Scenario name derived from the file stem, made to match ``[A-Za-z0-9_.-]+``."""
    stem = Path(source).stem if source else ""
    cleaned = re.sub(r"[^A-Za-z0-9_.-]", "_", stem)
    return cleaned or "scenario"


def _sha256(data: bytes) -> str:
    """Hex sha256 digest of ``data``."""
    return hashlib.sha256(data).hexdigest()


def _build(
    data: object,
    source: str,
    base_dir: Path,
    *,
    source_text: str | None,
    scenario_hash: str | None,
) -> Scenario:
    """Validate ``data`` and attach the provenance fields (text and hash default to canonical)."""
    if data is None:
        raise _error(
            source, "file is empty (allowed: a YAML mapping with at least the keys robot and task)"
        )
    if not isinstance(data, Mapping):
        raise _error(
            source,
            f"top level must be a mapping of keys to values, got {_got(data)} "
            f"(allowed: keys {_allowed_keys(ScenarioSpec)})",
        )
    for key in data:
        if key in _DERIVED_KEYS:
            raise _error(source, f"{key}: unknown key (allowed: {_allowed_keys(ScenarioSpec)})")
    fields = dict(data)
    fields.setdefault("name", _default_name(source))
    try:
        spec = ScenarioSpec.model_validate(fields)
    except ValidationError as exc:
        raise ScenarioError(_format_validation_error(source, exc)) from None

    base_dir = base_dir.resolve()
    robot_file = resolve_robot_file(spec.robot, base_dir)
    if robot_file is None:
        raise _error(source, _robot_not_found(spec.robot, base_dir))

    canonical = _spec_yaml(spec)
    return Scenario(
        **dict(spec),
        robot_file=robot_file,
        source=source,
        base_dir=base_dir,
        source_text=canonical if source_text is None else source_text,
        scenario_hash=_sha256(canonical.encode()) if scenario_hash is None else scenario_hash,
    )


def parse_scenario(data: object, source: str, base_dir: Path) -> Scenario:
    """Validate an already-parsed YAML document.

    Args:
        data: the parsed document (should be a mapping).
        source: names the file in error messages (e.g. ``"scen.yaml"``); its stem is the default
            scenario name.
        base_dir: directory a relative ``robot`` path is resolved against.

    Raises:
        ScenarioError: on any invalid key or value (one-line message).
    """
    return _build(data, source, base_dir, source_text=None, scenario_hash=None)


def load_scenario(path: Path) -> Scenario:
    """Read, parse and validate a scenario YAML file.

    The scenario's ``scenario_hash`` is the sha256 of the file bytes, ``source_text`` the decoded
    text, and relative robot paths resolve against the file's directory.

    Raises:
        ScenarioError: file missing or unreadable, not UTF-8, not valid YAML, or invalid content.
    """
    path = Path(path)
    source = str(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise _error(source, "file not found (allowed: path to a scenario YAML file)") from None
    except IsADirectoryError:
        raise _error(source, "is a directory (allowed: path to a scenario YAML file)") from None
    except OSError as exc:
        raise _error(source, f"cannot read file: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise _error(source, f"not UTF-8 text (invalid byte at offset {exc.start})") from None
    data = _parse_yaml(text, source)
    return _build(
        data,
        source,
        path.resolve().parent,
        source_text=text,
        scenario_hash=_sha256(raw),
    )


def default_scenario() -> Scenario:
    """The embedded default: the paper's Fig. 5/6 min-jerk swing-up on dynarm3, case C.

    Read from the package's ``data/default_scenario.yaml`` with ``base_dir`` = that folder; its
    ``scenario_hash`` is the sha256 of its canonical YAML (:func:`scenario_to_yaml`).
    """
    path = default_scenario_file()
    source = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise _error(source, f"cannot read the embedded default scenario: {exc}") from None
    return _build(
        _parse_yaml(text, source),
        source,
        path.parent,
        source_text=text,
        scenario_hash=None,
    )


def with_overrides(
    s: Scenario,
    *,
    solver: str | None = None,
    case: str | None = None,
    form: str | None = None,
    controller: str | None = None,
) -> Scenario:
    """Apply CLI overrides of ``id.solver``, ``id.case``, ``id.form``, ``sim.controller``.

    The result is re-validated.

    A ``case`` given on the command line replaces explicit ``id.weights`` from the file (the CLI is
    the more specific request). When anything changes, ``scenario_hash`` becomes the sha256 of the
    canonical YAML of the result; ``source_text`` keeps the original file text.

    Raises:
        ScenarioError: an override value is invalid; the message names ``<source> (CLI override)``.
    """
    if solver is None and case is None and form is None and controller is None:
        return s
    data = s.spec_dict()
    ident: dict[str, Any] = dict(data["id"])
    if solver is not None:
        ident["solver"] = solver
    if form is not None:
        ident["form"] = form
    if case is not None:
        ident["case"] = case
        ident["weights"] = None
    data["id"] = ident
    if controller is not None:
        data["sim"] = {**data["sim"], "controller": controller}
    result = _build(
        data,
        f"{s.source} (CLI override)",
        s.base_dir,
        source_text=s.source_text,
        scenario_hash=None,
    )
    if result.spec_dict() == s.spec_dict():
        return s
    return result.model_copy(update={"source": s.source})


def _spec_yaml(spec: ScenarioSpec) -> str:
    """Canonical YAML of the user-facing keys of ``spec`` (all defaults written out)."""
    data = spec.model_dump(mode="json", include=set(ScenarioSpec.model_fields))
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None)


def scenario_to_yaml(s: Scenario) -> str:
    """Canonical YAML of a validated scenario: every key, defaults included, in schema order.

    Parsing the result (with the same ``base_dir``) gives back an equal scenario specification.
    Provenance fields (``robot_file``, ``source``, hash ...) are not part of it.
    """
    return _spec_yaml(s)
