"""Expectations: the bounds of an ``expect:`` block resolved to metrics and checked on a summary.

:func:`resolve_expectations` turns an ``expect`` mapping (metric name or pattern ->
:class:`~dynarm_cli.scenario.expect.Bound`) into :class:`Expectation` objects, checking every
name against the summary schema (:mod:`dynarm_cli.metrics.catalog`) and the robot's joint and
rotor names; :func:`check_expectation` checks one on a :class:`RunSummary` and returns a typed
:class:`ExpectationCheck` naming the metric, the bound and the value.

An undefined value (``null`` in ``summary.json``: no data, or a ratio to an unbounded limit)
fails its expectation: a gate cannot pass on a metric it could not measure.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Literal

from dynarm_cli.config import one_line
from dynarm_cli.config.yaml_io import ErrorFactory
from dynarm_cli.metrics.catalog import MetricPatternError, expand_pattern, metric_value
from dynarm_cli.metrics.summary import RunSummary
from dynarm_cli.scenario.expect import Bound

if TYPE_CHECKING:
    from dynarm_cli.scenario import Scenario

__all__ = [
    "SIM_ONLY_SECTIONS",
    "Expectation",
    "ExpectationCheck",
    "MetricCheck",
    "check_expectation",
    "margin",
    "resolve_expectations",
    "robot_names",
    "scenario_expectations",
]

#: Summary sections a plan does not have (``null`` in a plan's ``summary.json``).
SIM_ONLY_SECTIONS = ("tracking.", "tracking_measured.", "timing.")


@dataclass(frozen=True)
class Expectation:
    """One entry of an ``expect:`` block, resolved.

    Attributes:
        pattern: the key as written (``rotors.*.steps_at_max``).
        bound: its bounds.
        metrics: the concrete metric names it covers (one, or one per matched joint / rotor).
        origin: where it was written, e.g. ``sweeps/ci_gate.yaml: expect`` (for messages).
    """

    pattern: str
    bound: Bound
    metrics: tuple[str, ...]
    origin: str

    def label(self) -> str:
        """``tracking.ee_pos_error_max <= 0.01``: the expectation as one short line."""
        return f"{self.pattern} {self.bound.text()}"


@dataclass(frozen=True)
class MetricCheck:
    """One metric against one bound.

    Attributes:
        metric: the concrete metric name.
        value: its value (``None``: undefined in the summary).
        ok: whether ``min <= value <= max``.
        margin: distance to the nearest bound, in the metric's unit (negative: violated;
            ``None`` for an undefined value).
        relative_margin: ``margin / |bound|`` for a non-zero bound, else ``None``.
    """

    metric: str
    value: float | None
    ok: bool
    margin: float | None
    relative_margin: float | None


@dataclass(frozen=True)
class ExpectationCheck:
    """One expectation checked on one summary.

    Attributes:
        expectation: what was checked.
        metrics: one check per covered metric, in catalogue order.
    """

    expectation: Expectation
    metrics: tuple[MetricCheck, ...]

    @property
    def ok(self) -> bool:
        """Whether every covered metric is within the bounds."""
        return all(m.ok for m in self.metrics)

    def failed(self) -> tuple[MetricCheck, ...]:
        """The covered metrics outside the bounds (or undefined)."""
        return tuple(m for m in self.metrics if not m.ok)

    def worst(self) -> MetricCheck:
        """The covered metric closest to (or furthest beyond) its bound; undefined ones first."""
        return min(self.metrics, key=_badness)

    def message(self) -> str:
        """``tracking.ee_pos_error_max = 0.0123 (bound <= 0.01, exceeded by 0.0023)``: the worst
        failing metric (and how many others fail), or the worst margin when it holds."""
        worst = self.worst()
        bound = self.expectation.bound.text()
        if worst.value is None:
            text = f"{worst.metric} is undefined (null in the summary; bound {bound})"
        elif worst.ok:
            text = f"{worst.metric} = {worst.value:.6g} (bound {bound}, margin {worst.margin:.3g})"
        else:
            assert worst.margin is not None
            text = (
                f"{worst.metric} = {worst.value:.6g} (bound {bound}, "
                f"{'exceeded' if _over_max(self.expectation.bound, worst.value) else 'short'} "
                f"by {-worst.margin:.3g})"
            )
        others = len(self.failed()) - (0 if worst.ok else 1)
        if others > 0:
            text += f"; {others} more of {self.expectation.pattern} fail"
        return text


def _over_max(bound: Bound, value: float) -> bool:
    """Whether ``value`` is above the upper bound."""
    return bound.max is not None and value > bound.max


def _badness(check: MetricCheck) -> tuple[int, float]:
    """Sort key: undefined first, then the smallest (relative where defined) margin."""
    if check.margin is None:
        return (0, 0.0)
    rel = check.relative_margin
    return (1, rel if rel is not None else check.margin)


def margin(bound: Bound, value: float) -> tuple[float, float | None]:
    """Distance of ``value`` to the nearest bound (negative when violated) and the same divided
    by ``|bound|`` (``None`` for a zero bound)."""
    sides: list[tuple[float, float]] = []
    if bound.max is not None:
        sides.append((bound.max - value, bound.max))
    if bound.min is not None:
        sides.append((value - bound.min, bound.min))
    distance, limit = min(sides)
    return distance, (distance / abs(limit) if limit != 0 else None)


def check_expectation(expectation: Expectation, summary: RunSummary) -> ExpectationCheck:
    """Check ``expectation`` on ``summary`` (every covered metric)."""
    checks = []
    for name in expectation.metrics:
        value = metric_value(summary, name)
        if value is None or not math.isfinite(value):
            checks.append(MetricCheck(name, None, False, None, None))
            continue
        distance, relative = margin(expectation.bound, value)
        checks.append(MetricCheck(name, value, distance >= 0.0, distance, relative))
    return ExpectationCheck(expectation, tuple(checks))


def resolve_expectations(
    expect: Mapping[str, Bound],
    *,
    origin: str,
    joints: Sequence[str],
    rotors: Sequence[str],
    mode: Literal["plan", "simulate"] | None = None,
    error: ErrorFactory,
) -> tuple[Expectation, ...]:
    """The expectations of an ``expect`` block, every name checked.

    Args:
        expect: metric name or pattern -> bounds (a validated ``expect:`` block).
        origin: the file and key, as named in messages (``scenarios/x.yaml: expect``).
        joints, rotors: the robot's joint and rotor names (what wildcards go over).
        mode: ``"plan"`` rejects the metrics only a simulation has (``tracking``, ``timing``).
        error: the caller's error class.

    Raises:
        error: ``<origin>.<name>: <problem> (allowed: …)`` — an unknown metric (the allowed names
            listed), a wildcard outside a joint or rotor name, an unknown joint or rotor, or a
            simulation metric in a plan sweep.
    """
    out: list[Expectation] = []
    for pattern, bound in expect.items():
        try:
            metrics = expand_pattern(pattern, joints, rotors)
        except MetricPatternError as exc:
            raise error(one_line(f"{origin}.{pattern}: {exc}")) from None
        if mode == "plan" and pattern.startswith(SIM_ONLY_SECTIONS):
            raise error(
                one_line(
                    f"{origin}.{pattern}: a plan has no {pattern.split('.')[0]} metrics "
                    "(allowed: in a simulation: dynarm simulate, sweep mode: simulate; "
                    "else a metric of joints, rotors, totals, saturation, derived)"
                )
            )
        out.append(Expectation(pattern=pattern, bound=bound, metrics=metrics, origin=origin))
    return tuple(out)


def robot_names(robot_file: Path) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The joint names (skeleton, then vectoring) and rotor names of a robot file, as a summary
    lists them (the robot file only: no model is built)."""
    from dynarm_cli.model.robot_spec import load_robot_spec

    spec = load_robot_spec(robot_file)
    joints = [j.name for j in spec.skeleton_joints]
    joints += [j.name for r in spec.rotors for j in r.vectoring_joints]
    return tuple(joints), tuple(r.name for r in spec.rotors)


def scenario_expectations(
    scenario: Scenario, mode: Literal["plan", "simulate"]
) -> tuple[Expectation, ...]:
    """The resolved ``expect:`` block of a scenario run in ``mode`` (``dynarm plan``/``simulate``).

    Raises:
        ScenarioError: an unknown metric, joint or rotor, or a simulation metric in a plan
            (``<file>: expect.<key>: … (allowed: …)``).
    """
    from dynarm_cli.errors import ScenarioError

    if not scenario.expect:
        return ()
    joints, rotors = robot_names(scenario.robot_file)
    return resolve_expectations(
        scenario.expect,
        origin=f"{scenario.source}: expect",
        joints=joints,
        rotors=rotors,
        mode=mode,
        error=ScenarioError,
    )
