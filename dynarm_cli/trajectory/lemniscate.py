"""Figure-eight as a lemniscate of Gerono: the C^∞ option of the figure-eight task.

The two tangent circles of :class:`~dynarm_cli.trajectory.figure_eight.FigureEight` meet with a
step of ``2·speed²/radius`` in the acceleration. The lemniscate of Gerono

    P(φ) = center + 2r sin φ · u − r sin 2φ · w,      φ ∈ [0, 2π) per eight,

has the same bounding box (``4r`` along ``u``, ``2r`` along ``w``), starts at ``center`` and
visits the ``+u`` lobe first, turning counter-clockwise about ``u × w`` as circle 1 does. Its
curvature is smooth and zero at the crossing (an inflection), so at constant speed the
acceleration ``κ(s)·speed²`` is continuous: the reference is C² (C^∞ away from the speed
ramps). It differs from the circles in three ways: it crosses ``center`` at ±45° to ``u``
instead of tangentially along ``−w``; one eight is :data:`GERONO_LAP_ARC_PER_RADIUS` · r of
arc (12.194 r, 3 % shorter than the circles' 4π r); its peak curvature is 2.395 / r near the top
and bottom of each lobe (the circles: 1 / r), so its peak centripetal acceleration at the same
speed is 2.4 × higher.

Arc length: S(φ) is integrated with 8-point Gauss-Legendre on 4096 intervals per eight
(exact to rounding), and φ(s) is the C² cubic spline through those nodes; the unit tangent and
curvature vector are evaluated in closed form at φ(s), so |c'(s)| = 1 exactly and the position
error along the path is below 1e-12 r.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.interpolate import CubicSpline

from dynarm_cli.trajectory.base import FloatArray, require_positive
from dynarm_cli.trajectory.circle import PlanarCirclePath, Plane

__all__ = ["GERONO_LAP_ARC_PER_RADIUS", "Lemniscate"]

_NODES = 4096


def _speed(phi: FloatArray) -> FloatArray:
    """|dP/dφ| / r = 2 √(cos² φ + cos² 2φ) [-]."""
    return 2.0 * np.sqrt(np.cos(phi) ** 2 + np.cos(2.0 * phi) ** 2)


def _arc_table() -> tuple[FloatArray, FloatArray]:
    """(φ nodes, S(φ)/r at the nodes) over one eight."""
    phi = np.linspace(0.0, 2.0 * np.pi, _NODES + 1)
    x, w = np.polynomial.legendre.leggauss(8)
    half = 0.5 * np.diff(phi)
    mid = 0.5 * (phi[1:] + phi[:-1])
    inner = (_speed(mid[:, None] + half[:, None] * x[None, :]) * w[None, :]).sum(axis=1) * half
    return phi, np.concatenate([[0.0], np.cumsum(inner)])


_PHI, _ARC = _arc_table()
_PHI_OF_ARC = CubicSpline(_ARC, _PHI)

#: Arc of one eight of the lemniscate per metre of ``radius``: ∫₀^{2π} 2√(cos²φ + cos²2φ) dφ.
GERONO_LAP_ARC_PER_RADIUS: float = float(_ARC[-1])


class Lemniscate(PlanarCirclePath):
    """Lemniscate of Gerono of half-height ``radius`` around ``center`` (module docstring), at
    constant ``speed`` with the smooth start and stop ramps of
    :class:`~dynarm_cli.trajectory.path.SpeedProfile`.

    Args:
        center: crossing point (start and end), world frame [m], shape (3,).
        radius: r [m] > 0: the eight spans ``4r`` along ``u`` and ``2r`` along ``w``, as the
            two circles of radius r do.
        speed: cruise speed [m/s], > 0.
        plane: ``"xy"``, ``"yz"`` or ``"xz"``.
        laps: number of eights, a positive integer.
        ramp_time: duration of each speed ramp [s], >= 0, with
            ``speed·ramp_time <= laps·GERONO_LAP_ARC_PER_RADIUS·radius``.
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
        self._lap_length = GERONO_LAP_ARC_PER_RADIUS * self._radius
        super().__init__(length=self._laps * self._lap_length, speed=speed, ramp_time=ramp_time)

    @property
    def laps(self) -> int:
        """Number of eights."""
        return self._laps

    def crossing_times(self) -> FloatArray:
        """Times [s] at which the path passes ``center`` (start, end and twice per eight)."""
        half = 0.5 * self._lap_length
        return np.array([self.profile.time_at(k * half) for k in range(2 * self._laps + 1)])

    def phase(self, s: FloatArray) -> FloatArray:
        """φ(s) [rad] at arc lengths ``s`` [m] (continuous over the laps)."""
        lap = np.floor(s / self._lap_length)
        lap = np.where((s >= self._lap_length * self._laps) & (s > 0), self._laps - 1, lap)
        local = (s - lap * self._lap_length) / self._radius
        return lap * 2.0 * np.pi + _PHI_OF_ARC(local)

    def curve(self, s: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
        """Point [m], unit tangent and curvature vector [1/m] at arc lengths ``s`` [m]."""
        r, u, w = self._radius, self._u, self._w
        phi = self.phase(np.asarray(s, dtype=float))
        sp, cp = np.sin(phi)[:, None], np.cos(phi)[:, None]
        s2, c2 = np.sin(2.0 * phi)[:, None], np.cos(2.0 * phi)[:, None]
        pos = self._center + r * (2.0 * sp * u - s2 * w)
        d1 = r * (2.0 * cp * u - 2.0 * c2 * w)  # dP/dφ
        d2 = r * (-2.0 * sp * u + 4.0 * s2 * w)  # d²P/dφ²
        norm = np.linalg.norm(d1, axis=1, keepdims=True)
        tangent = d1 / norm
        normal = d2 - (d2 * tangent).sum(axis=1, keepdims=True) * tangent
        return pos, tangent, normal / (norm * norm)
