"""End-effector tasks of a scenario (the ``task:`` key), selected by their ``type``.

Units: positions in m (world frame {W}), times in s, speeds in m/s, angles in rad.
"""

from __future__ import annotations

import math
from typing import Annotated, ClassVar, Literal, Union

from pydantic import (
    BeforeValidator,
    Field,
    StrictBool,
    StrictInt,
    ValidationInfo,
    field_validator,
    model_validator,
)

from dynarm_cli.config import describe_value as _got
from dynarm_cli.config import fail as _fail
from dynarm_cli.scenario.values import (
    Frozen,
    NonNegativeReal,
    Point,
    PositiveReal,
    Real,
    list_of,
)

__all__ = [
    "TASK_MODELS",
    "CircleTask",
    "FigureEightTask",
    "MinJerkTask",
    "Task",
    "WaypointsTask",
]


class MinJerkTask(Frozen):
    """Straight-line minimum-jerk end-effector move (paper Fig. 5), at rest at both ends."""

    type: Literal["min_jerk"] = Field(description="min_jerk")
    start: Point = Field(description="[x, y, z] in m")
    goal: Point = Field(description="[x, y, z] in m")
    duration: PositiveReal = Field(description="number > 0 [s]")
    hold_after: NonNegativeReal = Field(default=0.0, description="number >= 0 [s]")

    def motion_time(self) -> float:
        """Length of the moving part of the task [s] (``duration``)."""
        return self.duration


class _PlanarCircles(Frozen):
    """What the circle and the figure-eight task share: a closed curve of circles of ``radius``
    in ``plane`` around ``center``, run ``laps`` times at constant ``speed`` with smooth start
    and stop.

    One lap is ``LAP_ARC_PER_RADIUS * radius`` of arc. The end effector accelerates from rest to
    ``speed`` [m/s] over ``ramp_time`` [s] with a symmetric smooth speed profile, cruises, and
    decelerates to rest over another ``ramp_time``. A ramp of length T_r with a symmetric profile
    covers ``speed * T_r / 2`` of arc, so both ramps together cover ``speed * T_r`` and a path of
    length L [m] takes ``T = L / speed + T_r``.
    """

    #: Arc of one lap per metre of radius [m/m] (2 π for a circle).
    LAP_ARC_PER_RADIUS: ClassVar[float]

    type: str
    center: Point = Field(description="[x, y, z] in m")
    radius: PositiveReal = Field(description="number > 0 [m]")
    speed: PositiveReal = Field(description="tangential speed, number > 0 [m/s]")
    plane: Literal["yz", "xz", "xy"] = Field(default="yz", description="yz, xz, xy")
    laps: StrictInt = Field(default=1, ge=1, description="integer >= 1")
    ramp_time: NonNegativeReal = Field(
        default=0.5, validate_default=True, description="number >= 0 [s]"
    )

    @field_validator("ramp_time")
    @classmethod
    def _ramp_fits(cls, ramp_time: float, info: ValidationInfo) -> float:
        """Require ``ramp_time <= L / speed`` so that the constant-speed phase is not negative."""
        radius, speed, laps = (info.data.get(k) for k in ("radius", "speed", "laps"))
        if isinstance(radius, float) and isinstance(speed, float) and isinstance(laps, int):
            limit = laps * cls.LAP_ARC_PER_RADIUS * radius / speed
            if ramp_time > limit:
                raise _fail(
                    f"must be <= path length / speed = {limit:.6g} s (the ramps would overlap), "
                    f"got {_got(ramp_time)}"
                )
        return ramp_time

    def path_length(self) -> float:
        """Arc length over all laps [m]: ``laps * LAP_ARC_PER_RADIUS * radius``."""
        return self.laps * self.LAP_ARC_PER_RADIUS * self.radius

    def motion_time(self) -> float:
        """Moving time [s]: ``path_length / speed + ramp_time`` (see the class docstring)."""
        return self.path_length() / self.speed + self.ramp_time


class CircleTask(_PlanarCircles):
    """Constant-speed circle: ``p(θ) = center + radius (cos θ e1 + sin θ e2)``.

    ``(e1, e2)`` are the first and second axis of ``plane`` (yz: (y, z), xz: (x, z), xy: (x, y)),
    θ starts at ``start_angle`` and increases; one lap is ``2 π radius`` of arc.
    """

    LAP_ARC_PER_RADIUS: ClassVar[float] = 2.0 * math.pi

    type: Literal["circle"] = Field(description="circle")
    start_angle: Real = Field(default=0.0, description="number [rad]")
    hold_after: NonNegativeReal = Field(default=0.0, description="number >= 0 [s]")


#: Arc of one eight of the lemniscate of Gerono per metre of ``radius``,
#: ∫₀^{2π} 2√(cos²φ + cos²2φ) dφ (the trajectory computes it; tests check both agree).
LEMNISCATE_LAP_ARC_PER_RADIUS: float = 12.194446940209838


class FigureEightTask(_PlanarCircles):
    """Constant-speed figure eight spanning ``4 radius`` x ``2 radius`` around ``center``.

    ``shape: circles`` (the paper, default): two circles of ``radius`` touching at ``center``,
    side by side along the first axis of ``plane`` (paper Fig. 8: yz plane, circles side by side
    in y); one lap traverses both circles, ``4 π radius`` of arc; the acceleration steps by
    ``2 speed² / radius`` at each crossing. ``shape: lemniscate``: the lemniscate of Gerono of
    the same size and speed, C² (docs/trajectories.md); one lap is
    :data:`LEMNISCATE_LAP_ARC_PER_RADIUS` ``radius`` of arc.
    """

    LAP_ARC_PER_RADIUS: ClassVar[float] = 4.0 * math.pi

    type: Literal["figure_eight"] = Field(description="figure_eight")
    hold_after: NonNegativeReal = Field(default=0.0, description="number >= 0 [s]")
    shape: Literal["circles", "lemniscate"] = Field(
        default="circles",
        description="circles (the paper: two tangent circles) or lemniscate (C2, same size)",
    )

    def path_length(self) -> float:
        """Arc length over all laps [m] (of the circles or of the lemniscate)."""
        per_radius = (
            LEMNISCATE_LAP_ARC_PER_RADIUS if self.shape == "lemniscate" else self.LAP_ARC_PER_RADIUS
        )
        return self.laps * per_radius * self.radius

    @model_validator(mode="after")
    def _lemniscate_ramp_fits(self) -> FigureEightTask:
        """The lemniscate is shorter than the circles: check ``ramp_time`` against its length."""
        limit = self.path_length() / self.speed
        if self.ramp_time > limit:
            raise ValueError(
                f"ramp_time: must be <= path length / speed = {limit:.6g} s for shape "
                f"{self.shape} (the ramps would overlap), got {_got(self.ramp_time)}"
            )
        return self


class WaypointsTask(Frozen):
    """Pass through ``points[i]`` at ``times[i]``; optionally at rest at every waypoint."""

    type: Literal["waypoints"] = Field(description="waypoints")
    points: Annotated[
        tuple[Point, ...],
        BeforeValidator(lambda v: list_of(v, "[x, y, z] points")),
        Field(min_length=2),
    ] = Field(description="list of >= 2 points [x, y, z] in m")
    times: Annotated[
        tuple[NonNegativeReal, ...], BeforeValidator(lambda v: list_of(v, "times"))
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

TASK_MODELS: dict[str, type[Frozen]] = {
    "min_jerk": MinJerkTask,
    "circle": CircleTask,
    "figure_eight": FigureEightTask,
    "waypoints": WaypointsTask,
}
