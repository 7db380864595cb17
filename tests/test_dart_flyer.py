"""DART with a free root vs Pinocchio's free-flyer model: conventions, M, h, rotor wrenches."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.model.floating import FlightModel
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.sim.dart_flyer import (
    DartFlyer,
    base_velocity_map,
    dart_to_pinocchio_base,
    pinocchio_to_dart_base,
)

SEEDS = range(6)


def random_state(fm: FlightModel, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(100 + seed)
    r = fm.robot
    qj = rng.uniform(np.maximum(r.q_lower, -2.0), np.minimum(r.q_upper, 2.0))
    q = fm.configuration(qj, rng.normal(size=3), rng.normal(size=4))
    return q, rng.normal(size=fm.nv)


@pytest.mark.parametrize("seed", SEEDS)
def test_dart_matches_pinocchio_m_h_and_rotor_wrench(robot: RobotModel, seed: int) -> None:
    fm, sim = FlightModel(robot), DartFlyer(robot, 1000.0)
    q, v = random_state(fm, seed)
    sim.set_state(q, v)
    terms = fm.compute(q, v)
    np.testing.assert_allclose(sim.mass_matrix(), terms.mass_matrix, atol=1e-6)
    np.testing.assert_allclose(sim.bias_forces(), terms.bias, atol=1e-6)
    rng = np.random.default_rng(seed)
    f = rng.normal(scale=10.0, size=(fm.nr, 3))
    sim.apply_vectors(np.zeros(fm.n_joints), f)
    np.testing.assert_allclose(
        sim.external_generalized_forces(), terms.thrust_map_vector @ f.ravel(), atol=1e-6
    )
    lam = rng.uniform(0.0, 30.0, size=fm.nr)
    sim.apply(np.zeros(fm.n_joints), lam)
    np.testing.assert_allclose(
        sim.external_generalized_forces(), terms.thrust_map_axis @ lam, atol=1e-6
    )


def test_the_identity_map_would_be_wrong(dynarm3: RobotModel) -> None:
    """Reading DART's M in its own coordinates as Pinocchio's fails: the map matters."""
    fm, sim = FlightModel(dynarm3), DartFlyer(dynarm3, 1000.0)
    q, v = random_state(fm, 0)
    sim.set_state(q, v)
    M_dart_raw = np.asarray(sim.skeleton.getMassMatrix())
    assert np.abs(M_dart_raw - fm.compute(q, v).mass_matrix).max() > 1e-2


def test_measured_free_joint_convention(dynarm3: RobotModel) -> None:
    """DART's FreeJoint velocities are [ω_W; ṗ_W]; Pinocchio's are [v_B; ω_B]."""
    fm, sim = FlightModel(dynarm3), DartFlyer(dynarm3, 1000.0)
    q, _ = random_state(fm, 1)
    v = np.zeros(fm.nv)
    v[:3], v[3:6] = [0.0, 0.0, 1.0], [0.5, 0.0, 0.0]
    sim.set_state(q, v)
    _, R = fm.base_pose(q)
    body = sim.skeleton.getBodyNode(0)
    np.testing.assert_allclose(body.getAngularVelocity(), R @ v[3:6], atol=1e-12)
    np.testing.assert_allclose(body.getLinearVelocity(), R @ v[:3], atol=1e-12)
    T = np.asarray(body.getWorldTransform().matrix())
    np.testing.assert_allclose(T[:3, :3], R, atol=1e-12)
    np.testing.assert_allclose(T[:3, 3], q[:3], atol=1e-12)
    pos = np.asarray(sim.skeleton.getPositions())
    np.testing.assert_allclose(pos[:3], pin.log3(R), atol=1e-12)
    np.testing.assert_allclose(
        np.asarray(sim.skeleton.getVelocities())[:6], np.r_[R @ v[3:6], R @ v[:3]]
    )


@pytest.mark.parametrize("seed", SEEDS)
def test_state_round_trip(seed: int) -> None:
    rng = np.random.default_rng(seed)
    quat = rng.normal(size=4)
    quat /= np.linalg.norm(quat)
    q = np.concatenate([rng.normal(size=3), quat])
    v = rng.normal(size=6)
    pos, vel = pinocchio_to_dart_base(q, v)
    q2, v2 = dart_to_pinocchio_base(pos, vel)
    # the quaternion comes back up to sign
    q2[3:] *= np.sign(q2[3:] @ q[3:])
    np.testing.assert_allclose(q2, q, atol=1e-12)
    np.testing.assert_allclose(v2, v, atol=1e-12)
    R = np.array(pin.Quaternion(q[3:]).toRotationMatrix())
    assert np.allclose(base_velocity_map(R) @ base_velocity_map(R).T, np.eye(6))


def test_free_fall_and_joint_state(dynarm3: RobotModel) -> None:
    """No thrust: the base falls at g (½ g t² after 0.1 s), joints read back in Pinocchio order."""
    fm, sim = FlightModel(dynarm3), DartFlyer(dynarm3, 1000.0)
    qj = np.linspace(-0.3, 0.3, 12)
    q = fm.configuration(qj, np.array([0.1, 0.2, 1.0]))
    sim.set_state(q, np.zeros(fm.nv))
    q0, _ = sim.state()
    np.testing.assert_allclose(q0[7:], qj, atol=1e-12)
    for _ in range(100):
        sim.apply(np.zeros(12), np.zeros(3))
        sim.step()
    # the centre of mass falls ½ g t²; compare it in Pinocchio at DART's state
    q1, _ = sim.state()
    data = fm.model.createData()
    com0 = pin.centerOfMass(fm.model, data, q)
    com1 = pin.centerOfMass(fm.model, data, q1)
    assert com1[2] - com0[2] == pytest.approx(-0.5 * 9.81 * 0.1**2, rel=2e-2)
    np.testing.assert_allclose(com1[:2], com0[:2], atol=1e-6)
