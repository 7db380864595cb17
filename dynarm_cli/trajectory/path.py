"""Arc-length parameterised paths traversed with a smooth trapezoidal speed profile.

A :class:`PathTrajectory` composes a unit-speed curve ``c(s)`` (``|c'(s)| = 1``, arc length ``s``
[m]) with a :class:`SpeedProfile` ``s(t)``:

    pos = c(s),   vel = c'(s)·ṡ,   acc = c''(s)·ṡ² + c'(s)·s̈.

The speed profile ramps ``0 → speed`` over ``ramp_time`` with the minimum-jerk shape
``ṡ = speed·σ(t/ramp_time)``, cruises at ``speed`` and ramps back down symmetrically. The speed is
C² (so the acceleration is continuous and the jerk bounded), each ramp covers ``speed·ramp_time/2``
of arc length, and the total duration is ``ramp_time + length/speed``.
"""

from __future__ import annotations

import abc

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import brentq

from dynarm_cli.trajectory.base import (
    FloatArray,
    Trajectory,
    as_times,
    require_finite,
    require_nonnegative,
    require_positive,
)
from dynarm_cli.trajectory.minjerk import minjerk_basis, minjerk_basis_integral

__all__ = ["PathTrajectory", "SpeedProfile"]


class SpeedProfile:
    """Arc length ``s(t)`` along a path of ``length`` travelled at cruise ``speed``.

    Args:
        length: total arc length [m], > 0.
        speed: cruise speed [m/s], > 0.
        ramp_time: duration of each speed ramp (start and stop) [s], >= 0. Must satisfy
            ``speed·ramp_time <= length`` (the two ramps together cover ``speed·ramp_time``).
            ``ramp_time = 0`` gives an instantaneous start and stop: the speed jumps between 0 and
            ``speed`` at ``t = 0`` and ``t = duration`` (an impulsive acceleration that is not
            represented), so use it only when that is intended.

    Outside ``[0, duration]`` the arc length is clamped (0 before, ``length`` after) and
    ``ṡ = s̈ = 0``.
    """

    def __init__(self, length: float, speed: float, ramp_time: float = 0.5) -> None:
        self._length = require_positive(length, "length")
        self._speed = require_positive(speed, "speed")
        self._ramp_time = require_nonnegative(ramp_time, "ramp_time")
        ramp_distance = self._speed * self._ramp_time
        if ramp_distance > self._length * (1.0 + 1e-12):
            raise ValueError(
                f"ramp_time {self._ramp_time} s is too long: at speed {self._speed} m/s the start "
                f"and stop ramps cover {ramp_distance:.6g} m, more than the path length "
                f"{self._length:.6g} m; use ramp_time <= length/speed = "
                f"{self._length / self._speed:.6g} s"
            )
        self._duration = self._ramp_time + self._length / self._speed

    @property
    def length(self) -> float:
        """Total arc length [m]."""
        return self._length

    @property
    def speed(self) -> float:
        """Cruise speed [m/s]."""
        return self._speed

    @property
    def ramp_time(self) -> float:
        """Duration of each speed ramp [s]."""
        return self._ramp_time

    @property
    def duration(self) -> float:
        """Total time ``ramp_time + length/speed`` [s]."""
        return self._duration

    @property
    def cruise_interval(self) -> tuple[float, float]:
        """Time interval ``(ramp_time, duration − ramp_time)`` [s] at constant cruise speed."""
        return self._ramp_time, self._duration - self._ramp_time

    def evaluate(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Arc length ``s`` [m], speed ``ṡ`` [m/s] and ``s̈`` [m/s^2] at times ``t`` [s].

        Each output has shape ``(N,)`` for ``N`` sample times.
        """
        tt = as_times(t)
        v, tr, total = self._speed, self._ramp_time, self._duration
        tc = np.clip(tt, 0.0, total)
        # Cruise everywhere first, then overwrite the ramps.
        s = v * (tc - 0.5 * tr)
        sd = np.full_like(tc, v)
        sdd = np.zeros_like(tc)
        if tr > 0.0:
            up = tc < tr
            tau = tc[up] / tr
            sig, dsig, _ = minjerk_basis(tau)
            s[up] = v * tr * minjerk_basis_integral(tau)
            sd[up] = v * sig
            sdd[up] = v * dsig / tr

            down = tc > total - tr
            tau = (total - tc[down]) / tr
            sig, dsig, _ = minjerk_basis(tau)
            s[down] = self._length - v * tr * minjerk_basis_integral(tau)
            sd[down] = v * sig
            sdd[down] = -v * dsig / tr
        outside = (tt < 0.0) | (tt > total)
        s = np.clip(s, 0.0, self._length)
        sd[outside] = 0.0
        sdd[outside] = 0.0
        return s, sd, sdd

    def time_at(self, s: float) -> float:
        """Earliest time [s] at which the arc length reaches ``s`` [m] (``0 <= s <= length``)."""
        x = require_finite(s, "s")
        if x < 0.0 or x > self._length:
            raise ValueError(f"s must lie in [0, {self._length:.6g}] m, got {x}")
        v, tr, total = self._speed, self._ramp_time, self._duration
        ramp_distance = 0.5 * v * tr
        if tr == 0.0 or ramp_distance <= x <= self._length - ramp_distance:
            return x / v + 0.5 * tr
        if x == 0.0:
            return 0.0
        if x == self._length:
            return total

        def _residual(tq: float) -> float:
            return float(self.evaluate(tq)[0][0]) - x

        lo, hi = (0.0, tr) if x < ramp_distance else (total - tr, total)
        return float(brentq(_residual, lo, hi, xtol=1e-14, rtol=4 * np.finfo(float).eps))


class PathTrajectory(Trajectory):
    """A unit-speed curve ``c(s)`` traversed with a :class:`SpeedProfile`.

    Subclasses call ``super().__init__(length, speed, ramp_time)`` and implement :meth:`curve`.

    Args:
        length: curve arc length [m], > 0.
        speed: cruise speed [m/s], > 0.
        ramp_time: duration of the start and stop speed ramps [s], >= 0.
    """

    def __init__(self, length: float, speed: float, ramp_time: float) -> None:
        self._profile = SpeedProfile(length=length, speed=speed, ramp_time=ramp_time)

    @property
    def profile(self) -> SpeedProfile:
        """The speed profile ``s(t)``."""
        return self._profile

    @property
    def duration(self) -> float:
        """Total duration [s] including both speed ramps."""
        return self._profile.duration

    @property
    def length(self) -> float:
        """Curve arc length [m]."""
        return self._profile.length

    @property
    def speed(self) -> float:
        """Cruise speed [m/s]."""
        return self._profile.speed

    @property
    def ramp_time(self) -> float:
        """Duration of each speed ramp [s]."""
        return self._profile.ramp_time

    @abc.abstractmethod
    def curve(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Curve point ``c`` [m], unit tangent ``c'`` [-] and ``c''`` [1/m] at arc lengths ``s``.

        ``s`` has shape ``(N,)`` with values in ``[0, length]``; each output has shape ``(N, 3)``.
        """

    def sample_many(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Sample at times ``t`` [s]; returns ``(pos, vel, acc)`` of shape (N, 3) each."""
        s, sd, sdd = self._profile.evaluate(t)
        c, dc, ddc = self.curve(s)
        vel = dc * sd[:, None]
        acc = ddc * (sd * sd)[:, None] + dc * sdd[:, None]
        return c, vel, acc
