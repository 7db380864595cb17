"""Typed results of ``dynarm analyze``: the metrics of a recorded run beyond the summary.

Units: m, m/s, rad, rad/s, N·m, N, s; solve times in µs. ``None``: undefined (no data, an infinite
limit). Every metric that could not be computed is absent (``None``) and listed in ``skipped``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from dynarm_cli.metrics.id_check import IDCheck
from dynarm_cli.metrics.result import JsonResult
from dynarm_cli.metrics.stats import Stats

#: Version of the analysis section.
ANALYSIS_VERSION = 2


@dataclass(frozen=True)
class AxisErrors(JsonResult):
    """Actual − target per world axis and as a norm."""

    x: Stats
    y: Stats
    z: Stats
    norm: Stats


@dataclass(frozen=True)
class EndEffector(JsonResult):
    """End-effector tracking.

    Attributes:
        source: ``ground_truth`` or ``fk`` (forward kinematics of ``q_meas``), ``None``: no data.
        fk_vs_ground_truth: ``‖FK − ground truth‖`` [m] when both exist.
        pos_error: position error [m].
        vel_error: velocity error [m/s].
    """

    source: str | None
    fk_vs_ground_truth: Stats | None = None
    pos_error: AxisErrors | None = None
    vel_error: AxisErrors | None = None


@dataclass(frozen=True)
class TorqueUsage(JsonResult):
    """One joint's use of one torque series (ID ``tau``, command ``tau_ff``, ``tau_meas``).

    Attributes:
        peak_abs: peak ``|τ|`` [N·m]; rms [N·m]; t_peak [s].
        ratio_to_rated, ratio_to_peak: peak ``|τ|`` over the limits.
        time_over_rated, time_over_peak: time beyond the limits [s].
        time_saturated: time with ``|τ|`` within :data:`SATURATION_REL` of the peak limit [s].
    """

    peak_abs: float | None
    rms: float | None = None
    t_peak: float | None = None
    ratio_to_rated: float | None = None
    ratio_to_peak: float | None = None
    time_over_rated: float | None = None
    time_over_peak: float | None = None
    time_saturated: float | None = None


@dataclass(frozen=True)
class TorqueLimits(JsonResult):
    """Rated and peak torque of a joint [N·m] (``None``: no robot model)."""

    tau_rated: float | None
    tau_peak: float | None


@dataclass(frozen=True)
class JointAnalysis(JsonResult):
    """One joint: tracking error and torque usage per logged torque series (name → usage)."""

    group: str
    limit: TorqueLimits
    q_error: Stats | None = None
    qd_error: Stats | None = None
    torques: dict[str, TorqueUsage] = field(default_factory=dict)


@dataclass(frozen=True)
class TorqueTotals(JsonResult):
    """One torque series over all joints: largest ratio to rated, time saturated / over rated."""

    max_ratio_to_rated: float | None
    time_saturated: float | None = None
    time_over_rated: float | None = None


@dataclass(frozen=True)
class JointTotals(JsonResult):
    """Joint errors over groups; ``*_target``: the quantity the errors are against."""

    q_error_target: str | None
    qd_error_target: str | None
    skeleton_q_error_max: float | None = None
    skeleton_qd_error_max: float | None = None
    vectoring_q_error_max: float | None = None
    vectoring_qd_error_max: float | None = None
    torques: dict[str, TorqueTotals] = field(default_factory=dict)


@dataclass(frozen=True)
class ThrustLimits(JsonResult):
    """Thrust bounds [N] (``None``: unbounded or no robot model)."""

    thrust_min: float | None
    thrust_max: float | None


@dataclass(frozen=True)
class ThrustUsage(JsonResult):
    """The clamped thrust command on the grid: range [N], mean [N], time at the bounds [s]."""

    max: float | None
    min: float | None
    mean: float | None
    t_max: float | None
    ratio_to_max: float | None
    time_at_max: float | None
    time_at_min: float | None


@dataclass(frozen=True)
class RequestedThrust(JsonResult):
    """The thrust requested before clamping, over its raw samples."""

    max: float | None
    min: float | None
    samples: int
    samples_clamped: int
    share_clamped: float
    time_clamped: float
    max_excess: float | None


@dataclass(frozen=True)
class RotorAnalysis(JsonResult):
    """One rotor: limits, command, request and command − clamped request [N]."""

    limit: ThrustLimits
    thrust: ThrustUsage | None = None
    requested: RequestedThrust | None = None
    command_vs_clamped_request: Stats | None = None


@dataclass(frozen=True)
class RotorTotals(JsonResult):
    """Largest thrust [N], time any rotor is at a bound [s], longest clamped time of a rotor [s]."""

    max_thrust: float | None = None
    time_saturated: float | None = None
    time_clamped_max_rotor: float | None = None


@dataclass(frozen=True)
class SolveTimeStats(JsonResult):
    """ID solve times of the raw samples [µs] and their rate [Hz]."""

    count: int
    mean: float | None = None
    median: float | None = None
    p95: float | None = None
    p99: float | None = None
    max: float | None = None
    min: float | None = None
    rate_hz: float | None = None


@dataclass(frozen=True)
class Transforming(JsonResult):
    """Time [s] and share of the run the robot was deforming."""

    time: float
    share: float


@dataclass(frozen=True)
class TopicSource(JsonResult):
    """How one topic was read (see :class:`~dynarm_cli.runs.dataset.TopicUse`)."""

    type: str
    count: int
    time_source: str
    rate_hz: float | None
    quantities: tuple[str, ...]
    type_source: str


@dataclass(frozen=True)
class QuantitySource(JsonResult):
    """Labels, unit, resampling method and topics of one quantity."""

    labels: tuple[str, ...]
    unit: str
    method: str
    topics: tuple[str, ...]


@dataclass(frozen=True)
class RunSource(JsonResult):
    """Where a run's data came from and how it was put on one grid."""

    name: str
    files: tuple[str, ...]
    format: str
    topic_map: str
    t0_ns: int
    steps: int
    duration: float
    grid: str
    alignment: dict[str, str]
    topics: dict[str, TopicSource]
    unmapped_topics: dict[str, str]
    quantities: dict[str, QuantitySource]


@dataclass(frozen=True)
class SkippedItem(JsonResult):
    """Something the ingest or the analysis left out, and why."""

    what: str
    reason: str


@dataclass(frozen=True)
class RunAnalysis(JsonResult):
    """The metrics of ``dynarm analyze`` (the ``analysis`` section of a summary).

    Attributes:
        analysis_version: :data:`ANALYSIS_VERSION`.
        name: run name.
        robot: robot model used (``None``: none given).
        base: ``fixed``, or ``floating`` for a dynarm flight log (the robot's flying variant,
            as the run was made: its metadata's ``settings.base``).
        source: provenance.
        steps, duration: grid points and span [s].
        ee, joints, joint_totals, rotors, rotor_totals, solve_time_us, is_transforming: metrics.
        id_check: the ID consistency check.
        skipped: everything left out, with the reason.
    """

    analysis_version: int
    name: str
    robot: str | None
    source: RunSource
    steps: int
    duration: float
    ee: EndEffector
    joints: dict[str, JointAnalysis]
    joint_totals: JointTotals
    rotors: dict[str, RotorAnalysis]
    rotor_totals: RotorTotals
    solve_time_us: SolveTimeStats | None
    id_check: IDCheck
    skipped: tuple[SkippedItem, ...]
    is_transforming: Transforming | None = None
    base: str = "fixed"
