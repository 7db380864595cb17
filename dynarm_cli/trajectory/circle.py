"""Circle in a world coordinate plane, traversed at constant speed with smooth start and stop."""

from __future__ import annotations

from typing import Literal

import numpy as np
from numpy.typing import ArrayLike

from dynarm_cli.trajectory.base import (
    FloatArray,
    as_vec3,
    require_finite,
    require_positive,
)
from dynarm_cli.trajectory.path import PathTrajectory

__all__ = ["PLANES", "Circle", "PlanarCirclePath", "Plane", "arc_curve", "plane_axes"]

Plane = Literal["xy", "yz", "xz"]
"""World coordinate plane of a planar trajectory, named by its (first, second) axes."""

PLANES: tuple[str, ...] = ("xy", "yz", "xz")
"""Valid values of :data:`Plane`."""

_AXIS = {"x": 0, "y": 1, "z": 2}


def plane_axes(plane: str) -> tuple[FloatArray, FloatArray]:
    """Unit vectors ``(u, w)`` of the plane's first and second axis (``"yz"`` → ``u=y, w=z``)."""
    if plane not in PLANES:
        raise ValueError(f"plane must be one of {', '.join(PLANES)}; got {plane!r}")
    u = np.zeros(3)
    w = np.zeros(3)
    u[_AXIS[plane[0]]] = 1.0
    w[_AXIS[plane[1]]] = 1.0
    return u, w


def arc_curve(
    center: FloatArray,
    radius: float,
    u: FloatArray,
    w: FloatArray,
    angle0: float,
    sense: float,
    s: FloatArray,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Unit-speed circle ``center + r(cos a·u + sin a·w)`` with ``a = angle0 + sense·s/r``.

    Args:
        center: circle centre [m], shape (3,).
        radius: radius ``r`` [m], > 0.
        u, w: orthonormal in-plane axes, shape (3,).
        angle0: angle at ``s = 0`` [rad], measured from ``u`` towards ``w``.
        sense: ``+1`` to turn from ``u`` towards ``w`` (counter-clockwise about ``u × w``),
            ``−1`` for the opposite sense.
        s: arc lengths [m], shape (N,).

    Returns:
        ``(c, c', c'')`` of shape (N, 3): point [m], unit tangent [-], curvature vector [1/m]
        (``c''`` points to the centre with magnitude ``1/r``).
    """
    a = angle0 + sense * s / radius
    ca = np.cos(a)[:, None]
    sa = np.sin(a)[:, None]
    radial = ca * u + sa * w
    c = center + radius * radial
    dc = sense * (-sa * u + ca * w)
    ddc = -radial / radius
    return c, dc, ddc


class PlanarCirclePath(PathTrajectory):
    """Base of the paths made of circles of one radius in a world plane (:class:`Circle`,
    :class:`~dynarm_cli.trajectory.figure_eight.FigureEight`): their centre, radius and plane.

    A subclass calls :meth:`_init_plane` first in its ``__init__``, then
    ``super().__init__(length, speed, ramp_time)``.
    """

    _center: FloatArray
    _radius: float
    _plane: Plane
    _u: FloatArray
    _w: FloatArray

    def _init_plane(self, center: ArrayLike, radius: float, plane: Plane) -> None:
        """Check and keep ``center`` [m], ``radius`` [m] (> 0) and ``plane`` with its in-plane
        axes ``(u, w)`` (:func:`plane_axes`)."""
        self._center = as_vec3(center, "center")
        self._radius = require_positive(radius, "radius")
        self._plane = plane
        self._u, self._w = plane_axes(plane)

    @property
    def center(self) -> FloatArray:
        """Centre point [m] (a copy): of a circle, or a figure-eight's crossing point."""
        return self._center.copy()

    @property
    def radius(self) -> float:
        """Radius [m] (of each circle of a figure-eight)."""
        return self._radius

    @property
    def plane(self) -> Plane:
        """World plane of the path."""
        return self._plane


class Circle(PlanarCirclePath):
    """Circle traversed at constant speed, with smooth (C² speed) start and stop ramps.

    The point at angle ``a`` is ``center + radius·(cos a·u + sin a·w)``, where ``(u, w)`` are the
    first and second axis of ``plane`` (``"yz"``: ``u = y``, ``w = z``). The angle increases with
    time (the circle is traversed from ``u`` towards ``w``), starting at ``start_angle``. The arc
    length follows a :class:`~dynarm_cli.trajectory.path.SpeedProfile` with total length
    ``laps·2π·radius``: in cruise the speed is ``speed`` and the (centripetal) acceleration
    magnitude is ``speed²/radius``.

    Args:
        center: circle centre, world frame [m], shape (3,).
        radius: circle radius [m], > 0.
        speed: cruise speed along the circle [m/s], > 0.
        plane: world plane containing the circle: ``"xy"``, ``"yz"`` or ``"xz"``.
        laps: number of revolutions, > 0 (need not be an integer).
        ramp_time: duration of the start and of the stop speed ramp [s], >= 0, with
            ``speed·ramp_time <= laps·2π·radius``.
        start_angle: angle of the start point [rad].

    The trajectory starts and ends at rest; before ``t = 0`` and after ``duration`` it rests at the
    start and end point respectively.
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        speed: float,
        plane: Plane = "yz",
        laps: float = 1,
        ramp_time: float = 0.5,
        start_angle: float = 0.0,
    ) -> None:
        self._init_plane(center, radius, plane)
        self._laps = require_positive(laps, "laps")
        self._start_angle = require_finite(start_angle, "start_angle")
        super().__init__(
            length=self._laps * 2.0 * np.pi * self._radius, speed=speed, ramp_time=ramp_time
        )

    @property
    def laps(self) -> float:
        """Number of revolutions."""
        return self._laps

    @property
    def start_angle(self) -> float:
        """Angle of the start point [rad]."""
        return self._start_angle

    def curve(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Point [m], unit tangent and curvature vector [1/m] at arc lengths ``s`` [m]."""
        return arc_curve(self._center, self._radius, self._u, self._w, self._start_angle, 1.0, s)
