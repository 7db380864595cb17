"""Trajectory through timed waypoints: one smooth quintic spline or stop-and-go min-jerk."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import make_interp_spline

from dynarm_cli.trajectory.base import FloatArray, Trajectory, as_points, as_times
from dynarm_cli.trajectory.minjerk import minjerk_segment

__all__ = ["Waypoints"]


class Waypoints(Trajectory):
    """Pass through ``points[i]`` at ``times[i]``, starting and ending at rest.

    Two modes:

    * ``stop_at_waypoints=False`` (default): one C⁴ quintic interpolating B-spline through all
      points (:func:`scipy.interpolate.make_interp_spline`, degree 5) with zero velocity and
      acceleration at the first and last waypoint. The motion does not stop at intermediate
      waypoints and may overshoot between them. With two points it equals :class:`MinimumJerk`.
    * ``stop_at_waypoints=True``: a rest-to-rest minimum-jerk segment between consecutive points,
      so velocity and acceleration are zero at every waypoint (straight lines between them).

    Args:
        points: waypoint positions, world frame [m], shape (N, 3), N >= 2.
        times: arrival times [s], shape (N,), strictly increasing, ``times[0] >= 0``.
        stop_at_waypoints: select the stop-and-go mode.

    The duration is ``times[-1]``. Before ``times[0]`` the reference rests at ``points[0]`` and
    after ``times[-1]`` at ``points[-1]``.
    """

    def __init__(
        self, points: ArrayLike, times: ArrayLike, stop_at_waypoints: bool = False
    ) -> None:
        pts = as_points(points, "points")
        try:
            tms = np.array(times, dtype=np.float64)
        except (TypeError, ValueError):
            raise ValueError("times must be a 1-D array of real numbers") from None
        if tms.ndim != 1:
            raise ValueError(f"times must be a 1-D array, got shape {tms.shape}")
        if pts.shape[0] < 2:
            raise ValueError(f"at least 2 waypoints are required, got {pts.shape[0]}")
        if tms.shape[0] != pts.shape[0]:
            raise ValueError(
                f"times has {tms.shape[0]} entries but there are {pts.shape[0]} points"
            )
        if not np.all(np.isfinite(tms)):
            raise ValueError("times must be finite")
        if tms[0] < 0.0:
            raise ValueError(f"times[0] must be >= 0, got {tms[0]}")
        if np.any(np.diff(tms) <= 0.0):
            bad = int(np.argmax(np.diff(tms) <= 0.0))
            raise ValueError(
                f"times must be strictly increasing; times[{bad}] = {tms[bad]} and "
                f"times[{bad + 1}] = {tms[bad + 1]}"
            )
        self._points = pts
        self._times = tms
        self._stop = bool(stop_at_waypoints)
        if not self._stop:
            zero = np.zeros(3)
            rest = [(1, zero), (2, zero)]
            spline = make_interp_spline(tms, pts, k=5, bc_type=(rest, rest), axis=0)
            self._spline = spline
            self._dspline = spline.derivative(1)
            self._ddspline = spline.derivative(2)

    @property
    def duration(self) -> float:
        """Arrival time at the last waypoint [s]."""
        return float(self._times[-1])

    @property
    def points(self) -> FloatArray:
        """Waypoint positions [m], shape (N, 3) (a copy)."""
        return self._points.copy()

    @property
    def times(self) -> FloatArray:
        """Waypoint times [s], shape (N,) (a copy)."""
        return self._times.copy()

    @property
    def stop_at_waypoints(self) -> bool:
        """Whether the motion comes to rest at every waypoint."""
        return self._stop

    def sample_many(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Sample at times ``t`` [s]; returns ``(pos, vel, acc)`` of shape (N, 3) each."""
        tt = as_times(t)
        t0, t1 = self._times[0], self._times[-1]
        tc = np.clip(tt, t0, t1)
        if self._stop:
            seg = np.clip(
                np.searchsorted(self._times, tc, side="right") - 1, 0, len(self._times) - 2
            )
            ta = self._times[seg]
            dt = self._times[seg + 1] - ta
            tau = np.clip((tc - ta) / dt, 0.0, 1.0)
            return minjerk_segment(self._points[seg], self._points[seg + 1], dt, tau)
        pos = np.asarray(self._spline(tc), dtype=np.float64)
        vel = np.asarray(self._dspline(tc), dtype=np.float64)
        acc = np.asarray(self._ddspline(tc), dtype=np.float64)
        outside = (tt <= t0) | (tt >= t1)
        # At (and beyond) the end points the boundary conditions make these zero; remove round-off.
        vel[outside] = 0.0
        acc[outside] = 0.0
        pos[tt <= t0] = self._points[0]
        pos[tt >= t1] = self._points[-1]
        return pos, vel, acc
