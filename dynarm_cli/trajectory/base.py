"""Common types of end-effector reference trajectories and argument validation helpers.

A :class:`Trajectory` maps time ``t`` [s] to the end-effector reference position [m], velocity
[m/s] and acceleration [m/s^2] in the world frame. Every trajectory is defined for any real ``t``:
times are clamped to ``[0, duration]`` and, unless a subclass documents otherwise, the reference is
at rest (zero velocity and acceleration) outside that interval.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray = NDArray[np.float64]
"""Alias of a float64 numpy array."""

__all__ = [
    "EEReference",
    "FloatArray",
    "Trajectory",
    "as_points",
    "as_times",
    "as_vec3",
    "require_finite",
    "require_nonnegative",
    "require_positive",
]


@dataclass(frozen=True)
class EEReference:
    """End-effector reference at one instant, world frame."""

    pos_world: FloatArray  # (3,) [m]
    vel_world: FloatArray  # (3,) [m/s]
    acc_world: FloatArray  # (3,) [m/s^2]


class Trajectory(abc.ABC):
    """End-effector reference trajectory in the world frame.

    Subclasses implement :attr:`duration` and the vectorised :meth:`sample_many`; :meth:`sample` is
    derived from :meth:`sample_many`, so the two always agree.
    """

    @property
    @abc.abstractmethod
    def duration(self) -> float:
        """Duration [s]; the reference is defined on ``[0, duration]`` and clamped outside."""

    @abc.abstractmethod
    def sample_many(self, t: ArrayLike) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Sample the reference at the times ``t`` [s] (scalar or 1-D array of N finite values).

        Returns ``(pos, vel, acc)``, each of shape ``(N, 3)``, in [m], [m/s] and [m/s^2].
        """

    def sample(self, t: float) -> EEReference:
        """Sample the reference at one time ``t`` [s]."""
        pos, vel, acc = self.sample_many(np.array([t], dtype=np.float64))
        return EEReference(
            pos_world=pos[0].copy(), vel_world=vel[0].copy(), acc_world=acc[0].copy()
        )


def require_finite(value: float, name: str) -> float:
    """Return ``value`` as a float; raise :class:`ValueError` unless it is a finite real number."""
    if isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name} must be a real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number, got {value!r}") from None
    if not np.isfinite(x):
        raise ValueError(f"{name} must be finite, got {x}")
    return x


def require_positive(value: float, name: str) -> float:
    """Return ``value`` as a float, raising :class:`ValueError` unless it is finite and > 0."""
    x = require_finite(value, name)
    if x <= 0.0:
        raise ValueError(f"{name} must be positive, got {x}")
    return x


def require_nonnegative(value: float, name: str) -> float:
    """Return ``value`` as a float, raising :class:`ValueError` unless it is finite and >= 0."""
    x = require_finite(value, name)
    if x < 0.0:
        raise ValueError(f"{name} must be non-negative, got {x}")
    return x


def as_vec3(value: ArrayLike, name: str) -> FloatArray:
    """Return ``value`` as a new finite float64 array of shape (3,), else raise ValueError."""
    try:
        v = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a 3-vector of real numbers, got {value!r}") from None
    if v.shape != (3,):
        raise ValueError(f"{name} must be a 3-vector, got shape {v.shape}")
    if not np.all(np.isfinite(v)):
        raise ValueError(f"{name} must be finite, got {v.tolist()}")
    return v


def as_points(value: ArrayLike, name: str) -> FloatArray:
    """Return ``value`` as a new finite float64 array of shape (N, 3), else raise ValueError."""
    try:
        p = np.array(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be an (N, 3) array of real numbers") from None
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(f"{name} must have shape (N, 3), got {p.shape}")
    if not np.all(np.isfinite(p)):
        raise ValueError(f"{name} must be finite")
    return p


def as_times(t: ArrayLike) -> FloatArray:
    """Return sample times ``t`` [s] as a 1-D finite float64 array (a scalar becomes length 1)."""
    try:
        tt = np.atleast_1d(np.asarray(t, dtype=np.float64))
    except (TypeError, ValueError):
        raise ValueError(f"sample times must be real numbers, got {t!r}") from None
    if tt.ndim != 1:
        raise ValueError(f"sample times must be a scalar or a 1-D array, got shape {tt.shape}")
    if not np.all(np.isfinite(tt)):
        raise ValueError("sample times must be finite")
    return tt
