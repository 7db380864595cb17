"""Figure-eight made of two tangent circles (the paper's continuous-deformation test, Fig. 8)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from dynarm_cli.trajectory.base import FloatArray, require_positive
from dynarm_cli.trajectory.circle import PlanarCirclePath, Plane, arc_curve

__all__ = ["FigureEight"]


class FigureEight(PlanarCirclePath):
    """Figure-eight of two circles of ``radius`` that touch at ``center``, at constant speed.

    With ``(u, w)`` the first and second axis of ``plane``, circle 1 has its centre at
    ``center + radius·u`` and circle 2 at ``center − radius·u``; both pass through ``center``,
    where they are tangent (the crossing point, tangent direction ``±w``). One eight is:

    1. once around circle 1, counter-clockwise about ``u × w`` (turning from ``u`` towards ``w``),
       starting at ``center`` heading ``−w``;
    2. once around circle 2 in the opposite (clockwise) sense, again leaving ``center`` heading
       ``−w``.

    ``laps`` repeats the eight; the path starts and ends at ``center`` at rest. The arc length
    follows a :class:`~dynarm_cli.trajectory.path.SpeedProfile` with total length
    ``laps·2·2π·radius``, so the speed is ``speed`` in cruise and ramps smoothly at the very start
    and end only.

    Continuity: position and velocity are continuous everywhere (the tangent is continuous at the
    crossing). The acceleration is **discontinuous at each crossing**: the centripetal term
    ``speed²/radius`` points to circle 1's centre (``+u``) before and to circle 2's centre (``−u``)
    after (and vice versa when passing from circle 2 back to circle 1). That jump of
    ``2·speed²/radius`` is inherent to joining two circles; it is not smoothed.
    :meth:`crossing_times` returns the instants at which it occurs.

    Args:
        center: crossing point (start and end), world frame [m], shape (3,).
        radius: radius of each circle [m], > 0 (the eight spans ``4·radius`` along ``u``).
        speed: cruise speed [m/s], > 0 (paper: 2.5 m/s with radius 0.4 m).
        plane: world plane containing the eight: ``"xy"``, ``"yz"`` (paper) or ``"xz"``.
        laps: number of eights, a positive integer.
        ramp_time: duration of the start and of the stop speed ramp [s], >= 0, with
            ``speed·ramp_time <= laps·4π·radius``.
    """

    def __init__(
        self,
        center: ArrayLike,
        radius: float,
        speed: float,
        plane: Plane = "yz",
        laps: int = 1,
        ramp_time: float = 0.5,
    ) -> None:
        self._init_plane(center, radius, plane)
        n_laps = require_positive(laps, "laps")
        if not n_laps.is_integer():
            raise ValueError(f"laps must be a positive integer for a figure-eight, got {laps!r}")
        self._laps = int(n_laps)
        self._circumference = 2.0 * np.pi * self._radius
        super().__init__(
            length=self._laps * 2.0 * self._circumference, speed=speed, ramp_time=ramp_time
        )

    @property
    def laps(self) -> int:
        """Number of eights."""
        return self._laps

    @property
    def circle_centers(self) -> tuple[FloatArray, FloatArray]:
        """Centres [m] of circle 1 (``center + r·u``, visited first) and circle 2."""
        offset = self._radius * self._u
        return self._center + offset, self._center - offset

    def crossing_times(self) -> FloatArray:
        """Times [s] at which the path passes ``center``, including start and end.

        There are ``2·laps + 1`` of them; at the interior ones the acceleration jumps.
        """
        return np.array(
            [self.profile.time_at(k * self._circumference) for k in range(2 * self._laps + 1)]
        )

    def curve(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Point [m], unit tangent and curvature vector [1/m] at arc lengths ``s`` [m]."""
        circ = self._circumference
        local = np.mod(s, 2.0 * circ)
        # Exactly at the end of the path stay on circle 2 (the point is the same: ``center``).
        local = np.where((local == 0.0) & (s > 0.0), 2.0 * circ, local)
        first = local < circ
        c1, c2 = self.circle_centers
        # Circle 1: ``center`` is at angle π, turning counter-clockwise.
        p1, d1, dd1 = arc_curve(c1, self._radius, self._u, self._w, np.pi, 1.0, local)
        # Circle 2: ``center`` is at angle 0, turning clockwise.
        p2, d2, dd2 = arc_curve(c2, self._radius, self._u, self._w, 0.0, -1.0, local - circ)
        sel = first[:, None]
        return np.where(sel, p1, p2), np.where(sel, d1, d2), np.where(sel, dd1, dd2)
