"""The polyhedral inner approximation of the thrust set and the gimbal angles of a direction."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.control.flight_polytope import gimbal_angles, perpendicular_basis, thrust_polytope
from dynarm_cli.model.floating import FlightModel
from dynarm_cli.model.robot import RobotModel


def in_sector(f: np.ndarray, alpha: float, lam: float, tol: float = 1e-9) -> np.ndarray:
    """f (N, 3) inside K(α, λ): ‖f‖ ≤ λ and angle to +z ≤ α."""
    norm = np.linalg.norm(f, axis=1)
    return (norm <= lam + tol) & (f[:, 2] >= norm * np.cos(alpha) - tol)


@pytest.mark.parametrize("alpha", [0.3, 1.0, np.pi / 2])
@pytest.mark.parametrize(("facets", "rings"), [(8, 2), (6, 1), (16, 3)])
def test_polytope_is_inside_the_sector(alpha: float, facets: int, rings: int) -> None:
    lam = 38.0
    G, h, apex = thrust_polytope(alpha, lam, facets, rings)
    assert np.allclose(np.linalg.norm(G, axis=1), 1.0)
    assert np.all(h >= 0.0) and apex.any() and (~apex).any()
    rng = np.random.default_rng(0)
    f = rng.uniform(-lam, lam, size=(20000, 3))
    inside_poly = np.all(f @ G.T <= h + 1e-12, axis=1)
    assert inside_poly.sum() > 100
    assert np.all(in_sector(f[inside_poly], alpha, lam))  # inner approximation
    # and it reaches the sector's boundary: the tip and 0.99 of every ring vertex are inside
    assert np.all(np.array([0.0, 0.0, lam]) @ G.T <= h + 1e-9)
    for k in range(1, rings + 1):
        polar = alpha * k / rings
        for az in 2 * np.pi * np.arange(facets) / facets:
            v = (
                0.99
                * lam
                * np.array([np.sin(polar) * np.cos(az), np.sin(polar) * np.sin(az), np.cos(polar)])
            )
            assert np.all(v @ G.T <= h + 1e-9)


def test_half_space_polytope_has_the_plane_through_the_apex() -> None:
    G, _, apex = thrust_polytope(np.pi / 2, 10.0)
    plane = G[apex]
    assert plane.shape[0] == 1
    np.testing.assert_allclose(plane[0], [0.0, 0.0, -1.0], atol=1e-12)


def test_polytope_argument_errors() -> None:
    with pytest.raises(ValueError, match=r"half_angle 0\.0 outside"):
        thrust_polytope(0.0, 10.0)
    with pytest.raises(ValueError, match=r"half_angle .* outside"):
        thrust_polytope(2.0, 10.0)
    with pytest.raises(ValueError, match=r"thrust_max must be > 0"):
        thrust_polytope(1.0, 10.0, facets=2)


def test_perpendicular_basis() -> None:
    rng = np.random.default_rng(1)
    for _ in range(20):
        n, hint = rng.normal(size=3), rng.normal(size=3)
        E = perpendicular_basis(n, hint)
        np.testing.assert_allclose(E.T @ E, np.eye(3), atol=1e-12)
        np.testing.assert_allclose(E[:, 2], n / np.linalg.norm(n), atol=1e-12)
        assert np.linalg.det(E) == pytest.approx(1.0)
        assert E[:, 0] @ hint > 0
    E = perpendicular_basis(np.array([0.0, 0.0, 2.0]), np.array([0.0, 0.0, 1.0]))  # hint ∥ n
    np.testing.assert_allclose(E.T @ E, np.eye(3), atol=1e-12)


def test_gimbal_angles_turn_the_rotor_axis_onto_the_direction(
    dynarm3: RobotModel, dynarm4x2: RobotModel
) -> None:
    """Set the angles in q: the rotor's +z then lies along f (2-DoF), or as close as a roll-only
    gimbal gets: along f projected on the plane perpendicular to its roll axis."""
    rng = np.random.default_rng(2)
    for robot in (dynarm3, dynarm4x2):
        fm = FlightModel(robot, "fixed")
        data = fm.model.createData()
        for _ in range(10):
            q = rng.uniform(np.maximum(robot.q_lower, -1.0), np.minimum(robot.q_upper, 1.0))
            pin.framesForwardKinematics(fm.model, data, q)
            targets = []
            for i, rotor in enumerate(fm.rotors):
                R_wp = data.oMf[rotor.parent_frame_id].rotation
                f_world = R_wp @ np.array([*rng.uniform(-0.6, 0.6, 2), 1.0])
                targets.append(f_world / np.linalg.norm(f_world))
                angles = gimbal_angles(R_wp.T @ f_world, rotor.gimbal_dofs)
                q[list(robot.rotors[i].vectoring_idx)] = angles
            pin.framesForwardKinematics(fm.model, data, q)
            for i, rotor in enumerate(fm.rotors):
                axis = data.oMf[rotor.frame_id].rotation[:, 2]
                d = targets[i]
                if rotor.gimbal_dofs == 1:
                    roll = data.oMf[rotor.parent_frame_id].rotation @ rotor.roll_axis_parent
                    d = d - (d @ roll) * roll
                    d /= np.linalg.norm(d)
                np.testing.assert_allclose(axis, d, atol=1e-12)
    assert gimbal_angles(np.array([0.0, 0.0, 1.0]), 0).shape == (0,)
