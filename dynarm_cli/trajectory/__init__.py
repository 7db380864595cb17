"""End-effector reference trajectories (world frame, pure numpy).

Every trajectory is a :class:`Trajectory`: ``sample(t)`` returns an :class:`EEReference`
(position [m], velocity [m/s], acceleration [m/s^2]) and ``sample_many(t)`` the same for an array
of times as three ``(N, 3)`` arrays. Times are clamped to ``[0, duration]`` [s].

* :class:`MinimumJerk` — straight-line rest-to-rest quintic.
* :class:`Circle` — constant-speed circle with smooth start/stop speed ramps.
* :class:`FigureEight` — two tangent circles (the paper's Fig. 8), same speed ramps.
* :class:`Lemniscate` — the C² figure-eight of the same size (lemniscate of Gerono).
* :class:`Waypoints` — timed waypoints, quintic spline or stop-and-go min-jerk.
* :class:`SpeedProfile` / :class:`PathTrajectory` — arc-length machinery for new curves.
"""

from __future__ import annotations

from dynarm_cli.trajectory.base import EEReference, FloatArray, Trajectory
from dynarm_cli.trajectory.circle import (
    PLANES,
    Circle,
    PlanarCirclePath,
    Plane,
    arc_curve,
    plane_axes,
)
from dynarm_cli.trajectory.diagnostics import AccelerationStep, acceleration_steps
from dynarm_cli.trajectory.figure_eight import FigureEight
from dynarm_cli.trajectory.lemniscate import Lemniscate
from dynarm_cli.trajectory.minjerk import (
    MinimumJerk,
    minjerk_basis,
    minjerk_basis_integral,
    minjerk_segment,
)
from dynarm_cli.trajectory.path import PathTrajectory, SpeedProfile
from dynarm_cli.trajectory.waypoints import Waypoints

__all__ = [
    "PLANES",
    "AccelerationStep",
    "Circle",
    "EEReference",
    "FigureEight",
    "FloatArray",
    "Lemniscate",
    "MinimumJerk",
    "PathTrajectory",
    "PlanarCirclePath",
    "Plane",
    "SpeedProfile",
    "Trajectory",
    "Waypoints",
    "acceleration_steps",
    "arc_curve",
    "minjerk_basis",
    "minjerk_basis_integral",
    "minjerk_segment",
    "plane_axes",
]
