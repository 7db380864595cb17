"""Minimum-jerk (quintic) rest-to-rest motion.

The normalised minimum-jerk profile is ``σ(τ) = 10τ³ − 15τ⁴ + 6τ⁵`` on ``τ ∈ [0, 1]``, with
``σ(0) = 0``, ``σ(1) = 1`` and zero first and second derivatives at both ends. A straight-line
motion over distance ``D`` [m] in time ``T`` [s] then has peak speed ``1.875·D/T`` at ``T/2`` and
peak acceleration magnitude ``(10/√3)·D/T² ≈ 5.7735·D/T²`` at ``τ = 1/2 ∓ √3/6``. The paper's
dynamic-deformation experiment (Sec. V-B) moves the end effector along such a trajectory.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from dynarm_cli.trajectory.base import (
    FloatArray,
    Trajectory,
    as_times,
    as_vec3,
    require_positive,
)

__all__ = [
    "MinimumJerk",
    "minjerk_basis",
    "minjerk_basis_integral",
    "minjerk_segment",
]


def minjerk_basis(tau: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Normalised minimum-jerk profile and its derivatives with respect to ``τ``.

    Returns ``(σ, dσ/dτ, d²σ/dτ²)`` for ``τ`` (any shape, dimensionless, normally in [0, 1]).
    """
    t2 = tau * tau
    t3 = t2 * tau
    s = t3 * (10.0 + tau * (-15.0 + 6.0 * tau))
    ds = t2 * (30.0 + tau * (-60.0 + 30.0 * tau))
    dds = tau * (60.0 + tau * (-180.0 + 120.0 * tau))
    return s, ds, dds


def minjerk_basis_integral(tau: FloatArray) -> FloatArray:
    """Integral ``∫₀^τ σ(x) dx = 2.5τ⁴ − 3τ⁵ + τ⁶`` of the normalised profile (1/2 at τ = 1)."""
    t4 = tau**4
    return t4 * (2.5 + tau * (-3.0 + tau))


def minjerk_segment(
    p0: FloatArray, p1: FloatArray, dt: FloatArray, tau: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Rest-to-rest minimum-jerk motion from ``p0`` to ``p1`` [m] lasting ``dt`` [s].

    ``p0`` and ``p1`` have shape ``(N, 3)`` or ``(3,)``; ``dt`` and the normalised time ``tau``
    (clamped to [0, 1] by the caller) have shape ``(N,)``. Returns ``(pos, vel, acc)`` of shape
    ``(N, 3)`` in [m], [m/s] and [m/s^2].
    """
    s, ds, dds = minjerk_basis(tau)
    delta = p1 - p0
    inv_dt = (1.0 / dt)[:, None]
    pos = p0 + delta * s[:, None]
    vel = delta * (ds[:, None] * inv_dt)
    acc = delta * (dds[:, None] * inv_dt * inv_dt)
    return pos, vel, acc


class MinimumJerk(Trajectory):
    """Straight-line rest-to-rest minimum-jerk motion from ``start`` to ``goal``.

    Args:
        start: start position, world frame [m], shape (3,).
        goal: goal position, world frame [m], shape (3,). May equal ``start`` (stationary).
        duration: motion time [s], > 0.

    Before ``t = 0`` the reference rests at ``start``; after ``duration`` it rests at ``goal``.
    """

    def __init__(self, start: ArrayLike, goal: ArrayLike, duration: float) -> None:
        self._start = as_vec3(start, "start")
        self._goal = as_vec3(goal, "goal")
        self._duration = require_positive(duration, "duration")

    @property
    def duration(self) -> float:
        """Motion time [s]."""
        return self._duration

    @property
    def start(self) -> FloatArray:
        """Start position [m] (a copy)."""
        return self._start.copy()

    @property
    def goal(self) -> FloatArray:
        """Goal position [m] (a copy)."""
        return self._goal.copy()

    @property
    def distance(self) -> float:
        """Straight-line distance ``|goal − start|`` [m]."""
        return float(np.linalg.norm(self._goal - self._start))

    @property
    def peak_speed(self) -> float:
        """Peak speed ``1.875·D/T`` [m/s], reached at ``T/2``."""
        return 1.875 * self.distance / self._duration

    @property
    def peak_acceleration(self) -> float:
        """Peak acceleration magnitude ``(10/√3)·D/T²`` [m/s^2]."""
        return 10.0 / np.sqrt(3.0) * self.distance / self._duration**2

    def sample_many(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Sample at times ``t`` [s]; returns ``(pos, vel, acc)`` of shape (N, 3) each."""
        tt = as_times(t)
        tau = np.clip(tt / self._duration, 0.0, 1.0)
        dt = np.full(tt.shape, self._duration)
        return minjerk_segment(self._start, self._goal, dt, tau)
