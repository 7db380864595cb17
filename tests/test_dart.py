"""Engine cross-checks: DART vs Pinocchio at seeded random states (issue: ≤ 1e-6)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.model.dynamics import compute_dynamics_terms
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.sim.dart_sim import DartArm


def _states(robot: RobotModel, seed: int, n: int) -> list[tuple[np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    return [
        (rng.uniform(0.8 * robot.q_lower, 0.8 * robot.q_upper), rng.normal(size=robot.nq))
        for _ in range(n)
    ]


def test_joint_mapping_is_by_name(robot: RobotModel) -> None:
    arm = DartArm(robot, 1000.0)
    names = [arm.skeleton.getDof(int(i)).getName() for i in arm._dof]
    assert names == list(robot.joint_names)


def test_mass_matrix_and_bias_forces_match_pinocchio(robot: RobotModel) -> None:
    arm = DartArm(robot, 1000.0)
    data = robot.model.createData()
    for q, qd in _states(robot, 11, 5):
        arm.set_state(q, qd)
        M = pin.crba(robot.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(arm.mass_matrix(), M, atol=1e-6)
        h = pin.nonLinearEffects(robot.model, data, q, qd)
        np.testing.assert_allclose(arm.bias_forces(), h, atol=1e-6)


def test_rotor_wrench_torques_match_thrust_map(robot: RobotModel) -> None:
    arm = DartArm(robot, 1000.0)
    data = robot.model.createData()
    rng = np.random.default_rng(12)
    for q, qd in _states(robot, 13, 5):
        lam = rng.uniform(0.0, robot.thrust_max)
        arm.set_state(q, qd)
        arm.apply(np.zeros(robot.nq), lam)
        B = compute_dynamics_terms(robot, data, q, qd, np.zeros(robot.nq)).thrust_map
        np.testing.assert_allclose(arm.external_generalized_forces(), B @ lam, atol=1e-6)


def test_forward_dynamics_agree_over_one_step(dynarm3: RobotModel) -> None:
    """One DART step from rest under τ and λ matches Pinocchio's ABA acceleration."""
    arm = DartArm(dynarm3, 1000.0)
    data = dynarm3.model.createData()
    rng = np.random.default_rng(14)
    q, qd = _states(dynarm3, 15, 1)[0]
    tau = rng.normal(size=dynarm3.nq)
    lam = rng.uniform(0.0, 20.0, size=dynarm3.nr)
    B = compute_dynamics_terms(dynarm3, data, q, qd, np.zeros(dynarm3.nq)).thrust_map
    qdd = pin.aba(dynarm3.model, data, q, qd, tau + B @ lam)
    arm.set_state(q, qd)
    arm.apply(tau, lam)
    arm.step()
    _, qd_next = arm.state()
    np.testing.assert_allclose((qd_next - qd) / arm.dt, qdd, rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("scale", [0.8, 1.3])
def test_model_mismatch_scales_the_simulated_masses(dynarm3: RobotModel, scale: float) -> None:
    nominal, scaled = DartArm(dynarm3, 1000.0), DartArm(dynarm3, 1000.0, mass_scale=scale)
    q = dynarm3.posture({"joint1_pitch": 0.3})
    for arm in (nominal, scaled):
        arm.set_state(q, np.zeros(dynarm3.nq))
    np.testing.assert_allclose(scaled.bias_forces(), scale * nominal.bias_forces(), rtol=1e-9)
