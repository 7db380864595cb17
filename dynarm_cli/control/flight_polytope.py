"""Polyhedral inner approximation of a rotor's thrust set, and gimbal angles from a thrust direction.

The exact set of thrust vectors a gimballed rotor can exert is the spherical sector

    K(α, λ_max) = { f : ‖f‖ ≤ λ_max,  angle(f, n) ≤ α }       (n: the rotor's nominal axis)

(a second-order cone in magnitude and, for α < π/2, in direction; α = π/2 is the half-space
f·n ≥ 0). For QP backends without cones, :func:`thrust_polytope` returns the convex hull of
points **on** the boundary of K: the apex 0, the tip λ_max n and ``rings`` rings of ``facets``
points at polar angles α·k/rings (k = 1 … rings) on the sphere of radius λ_max. Every vertex lies
in K and K is convex, so the hull is an **inner** approximation: a thrust it allows is always
feasible. Its facets through the apex bound the direction; the others bound the magnitude.
For α = π/2 (dynarm3's ±90° gimbals) the outer ring lies in the plane f·n = 0 with the apex.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import ConvexHull

FloatArray = NDArray[np.float64]


def thrust_polytope(
    half_angle: float, thrust_max: float, facets: int = 8, rings: int = 2
) -> tuple[FloatArray, FloatArray, NDArray[np.bool_]]:
    """Facets ``G f ≤ h`` of the inner polytope of K(α, λ_max) in the nominal frame (n = +z).

    Args:
        half_angle: α [rad], 0 < α ≤ π/2.
        thrust_max: λ_max [N] > 0.
        facets: points per ring (≥ 3).
        rings: number of rings (≥ 1).

    Returns:
        (G (m, 3) unit normals, h (m,) [N], through_apex (m,): True for direction facets).
    """
    if not 0.0 < half_angle <= np.pi / 2 + 1e-12:
        raise ValueError(f"half_angle {half_angle} outside (0, π/2]")
    if not thrust_max > 0.0 or facets < 3 or rings < 1:
        raise ValueError("thrust_max must be > 0, facets ≥ 3, rings ≥ 1")
    points = [np.zeros(3), np.array([0.0, 0.0, thrust_max])]
    azimuth = 2.0 * np.pi * np.arange(facets) / facets
    for k in range(1, rings + 1):
        polar = half_angle * k / rings
        ring = np.stack(
            [
                np.sin(polar) * np.cos(azimuth),
                np.sin(polar) * np.sin(azimuth),
                np.full(facets, np.cos(polar)),
            ],
            axis=1,
        )
        points.extend(thrust_max * ring)
    hull = ConvexHull(np.array(points))
    eq = hull.equations  # rows [normal, offset]: normal·x + offset ≤ 0 inside
    # Qhull triangulates: merge coplanar triangles (same plane to 1e-9).
    key = np.round(eq / np.array([1.0, 1.0, 1.0, thrust_max]), 9)
    _, first = np.unique(key, axis=0, return_index=True)
    eq = eq[np.sort(first)]
    G, h = eq[:, :3], -eq[:, 3]
    through_apex = np.abs(h) <= 1e-9 * thrust_max
    h[through_apex] = 0.0
    return np.ascontiguousarray(G), h, through_apex


def stacked_facets(
    polytopes: list[tuple[FloatArray, FloatArray, NDArray[np.bool_]] | None],
) -> tuple[NDArray[np.int64], NDArray[np.int64], FloatArray, FloatArray, NDArray[np.bool_]]:
    """Every rotor's facets in one array for the compiled kernels: (first row per rotor, −1 for
    none; rows per rotor; G stacked (m, 3); h stacked (m,); through_apex stacked (m,))."""
    starts, counts, k = [], [], 0
    facets, offsets, apex = [np.zeros((0, 3))], [np.zeros(0)], [np.zeros(0, dtype=bool)]
    for poly in polytopes:
        starts.append(-1 if poly is None else k)
        counts.append(0 if poly is None else poly[0].shape[0])
        if poly is not None:
            facets.append(poly[0])
            offsets.append(poly[1])
            apex.append(poly[2])
            k += poly[0].shape[0]
    return (
        np.array(starts, dtype=np.int64),
        np.array(counts, dtype=np.int64),
        np.ascontiguousarray(np.concatenate(facets)),
        np.concatenate(offsets),
        np.concatenate(apex),
    )


def perpendicular_basis(axis: FloatArray, hint: FloatArray | None = None) -> FloatArray:
    """Orthonormal (3, 3) [e1 e2 n] with n = ``axis``/‖axis‖; e1 along ``hint`` ⟂ n when given."""
    n = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    e1 = np.zeros(3) if hint is None else np.asarray(hint, dtype=float) - (hint @ n) * n
    if np.linalg.norm(e1) < 1e-9:
        e1 = np.eye(3)[int(np.argmin(np.abs(n)))]
        e1 = e1 - (e1 @ n) * n
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(n, e1), n], axis=1)


def gimbal_angles(direction_parent: FloatArray, dofs: int) -> FloatArray:
    """Gimbal angles [rad] that turn the rotor's +z along ``direction_parent`` (parent frame).

    Roll φ about the parent's x, then pitch θ about the rolled y (docs/model.md, eq. 8):
    Rx(φ) Ry(θ) ẑ = (sin θ, −sin φ cos θ, cos φ cos θ), so φ = atan2(−d_y, d_z),
    θ = asin(d_x). A roll-only gimbal (``dofs`` = 1) returns φ alone; 0 DoFs return an empty array.
    """
    d = np.asarray(direction_parent, dtype=float)
    d = d / np.linalg.norm(d)
    phi = np.arctan2(-d[1], d[2])
    if dofs == 0:
        return np.zeros(0)
    if dofs == 1:
        return np.array([phi])
    return np.array([phi, np.arcsin(np.clip(d[0], -1.0, 1.0))])
