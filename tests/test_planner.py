"""Joint planner: IK, eq. (8) thrust vectoring, feed-forward accelerations (paper Sec. IV-A)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.errors import UnreachableTargetError
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.planning.ik import IKSettings, PositionIK
from dynarm_cli.planning.joint_planner import JointPlanner, PlannerSettings
from dynarm_cli.planning.vectoring import VerticalThrustRule, thrust_axes_world
from dynarm_cli.trajectory import MinimumJerk

SEED = {"joint1_pitch": 1.19, "joint2_pitch": -1.19}
FIG5 = MinimumJerk(start=np.array([1.5, 0, -0.5]), goal=np.array([1.5, 0, 0.8]), duration=1.0)


def _settings(robot: RobotModel, **kw: object) -> PlannerSettings:
    return PlannerSettings(kp=np.zeros(robot.nq), kd=np.zeros(robot.nq), **kw)  # type: ignore[arg-type]


def _random_skeleton(robot: RobotModel, rng: np.random.Generator) -> np.ndarray:
    q = robot.neutral()
    sk = robot.skeleton_idx
    q[sk] = rng.uniform(0.7 * robot.q_lower[sk], 0.7 * robot.q_upper[sk])
    return q


def _apply_vectoring(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, pin.Data]:
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, q, np.zeros(robot.nq), np.zeros(robot.nq))
    qv, _, _ = VerticalThrustRule(robot).targets(data)
    q = q.copy()
    q[robot.vectoring_idx] = qv
    pin.framesForwardKinematics(robot.model, data, q)
    return q, data


def test_eq8_makes_every_thrust_axis_vertical(dynarm3: RobotModel) -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        _, data = _apply_vectoring(dynarm3, _random_skeleton(dynarm3, rng))
        axes = thrust_axes_world(dynarm3, data)
        np.testing.assert_allclose(axes, np.tile([0.0, 0.0, 1.0], (3, 1)), atol=1e-12)


def test_eq8_as_printed_is_not_vertical(dynarm3: RobotModel) -> None:
    """The paper's φ = atan(R32/R33), θ = asin(−R31/R33) tilts the thrust (docs/model.md)."""
    rng = np.random.default_rng(4)
    tilts = []
    for _ in range(20):
        q = _random_skeleton(dynarm3, rng)
        data = dynarm3.model.createData()
        pin.framesForwardKinematics(dynarm3.model, data, q)
        for rotor in dynarm3.rotors:
            R = data.oMf[rotor.parent_frame_id].rotation
            phi = np.arctan(R[2, 1] / R[2, 2])
            theta = np.arcsin(np.clip(-R[2, 0] / R[2, 2], -1, 1))
            q[list(rotor.vectoring_idx)] = [phi, theta]
        pin.framesForwardKinematics(dynarm3.model, data, q)
        tilts.append(np.degrees(np.arccos(thrust_axes_world(dynarm3, data)[:, 2])).max())
    assert max(tilts) > 20.0


def test_single_axis_gimbal_gets_as_close_to_vertical_as_it_can(dynarm4x2: RobotModel) -> None:
    rng = np.random.default_rng(5)
    model = dynarm4x2.model
    for _ in range(20):
        q, data = _apply_vectoring(dynarm4x2, _random_skeleton(dynarm4x2, rng))
        best = thrust_axes_world(dynarm4x2, data)[:, 2]
        for i, rotor in enumerate(dynarm4x2.rotors):
            j = rotor.vectoring_idx[0]
            for delta in (-1e-3, 1e-3):
                q2 = q.copy()
                q2[j] += delta
                d2 = model.createData()
                pin.framesForwardKinematics(model, d2, q2)
                assert d2.oMf[rotor.frame_id].rotation[2, 2] <= best[i] + 1e-12


def test_vectoring_rates_match_finite_differences(robot: RobotModel) -> None:
    """q̇, q̈ of eq. (8) joints are the time derivatives of the angles along a skeleton motion."""
    rng = np.random.default_rng(6)
    sk = robot.skeleton_idx
    q0 = _random_skeleton(robot, rng)
    v = np.zeros(robot.nq)
    a = np.zeros(robot.nq)
    v[sk], a[sk] = rng.normal(size=sk.size), rng.normal(size=sk.size)
    rule = VerticalThrustRule(robot)
    data = robot.model.createData()

    def angles(t: float) -> np.ndarray:
        q = q0 + v * t + 0.5 * a * t * t
        pin.forwardKinematics(robot.model, data, q, v + a * t, a)
        return rule.targets(data)[0]

    h = 1e-5
    pin.forwardKinematics(robot.model, data, q0, v, a)
    _, qd, qdd = rule.targets(data)
    np.testing.assert_allclose((angles(h) - angles(-h)) / (2 * h), qd, atol=1e-6)
    np.testing.assert_allclose((angles(h) - 2 * angles(0) + angles(-h)) / h**2, qdd, atol=1e-3)


def test_ik_reaches_target_within_limits(dynarm3: RobotModel) -> None:
    ik = PositionIK(dynarm3, IKSettings())
    res = ik.solve(np.array([1.5, 0.0, -0.5]), dynarm3.posture(SEED))
    assert res.error <= 1e-9
    assert np.all(res.q >= dynarm3.q_lower) and np.all(res.q <= dynarm3.q_upper)
    assert ik.ee_position(res.q) == pytest.approx([1.5, 0.0, -0.5], abs=1e-9)


def _plain_dls(robot: RobotModel, target: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Unbounded damped least squares, for comparison."""
    data, sk = robot.model.createData(), robot.skeleton_idx
    for _ in range(200):
        pin.forwardKinematics(robot.model, data, q)
        e = target - pin.updateFramePlacement(robot.model, data, robot.ee_frame_id).translation
        J = pin.computeFrameJacobian(
            robot.model, data, q, robot.ee_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )[:3, sk]
        dq = J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(3), e)
        q = q.copy()
        q[sk] += dq * min(1.0, 0.2 / np.abs(dq).max())
    return q


def test_ik_respects_joint_limits_on_a_binding_target(dynarm3: RobotModel) -> None:
    """Below and behind the base: plain DLS leaves the ±90° pitch range, dynarm's IK does not."""
    target = np.array([-0.2, 0.0, -1.7])
    seed = dynarm3.posture(SEED)
    plain = _plain_dls(dynarm3, target, seed)
    assert np.any(plain > dynarm3.q_upper + 1e-3) or np.any(plain < dynarm3.q_lower - 1e-3)
    res = PositionIK(dynarm3, IKSettings(max_iterations=300)).solve(target, seed)
    assert res.error <= 1e-9
    assert np.all(res.q >= dynarm3.q_lower - 1e-12) and np.all(res.q <= dynarm3.q_upper + 1e-12)


def test_unreachable_target_is_a_clear_error(dynarm3: RobotModel) -> None:
    ik = PositionIK(dynarm3, IKSettings(max_iterations=50))
    with pytest.raises(UnreachableTargetError, match=r"t=0\.5000 s.*\[3, 0, 0\] m not reached"):
        ik.solve(np.array([3.0, 0.0, 0.0]), dynarm3.posture(SEED), t=0.5)


@pytest.mark.parametrize("mode", ["pinv", "consistent"])
def test_feedforward_reproduces_ee_acceleration(dynarm3: RobotModel, mode: str) -> None:
    planner = JointPlanner(dynarm3, _settings(dynarm3, acceleration=mode), dynarm3.posture(SEED))
    data = dynarm3.model.createData()
    fid = dynarm3.ee_frame_id
    for t in np.linspace(0.0, 1.0, 21):
        ref = FIG5.sample(float(t))
        jr = planner.step(ref, float(t))
        pin.forwardKinematics(dynarm3.model, data, jr.q, jr.qd, jr.qdd_des)
        acc = pin.getFrameClassicalAcceleration(
            dynarm3.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        ).linear
        vel = pin.getFrameVelocity(dynarm3.model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(vel.linear, ref.vel_world, atol=1e-6)
        np.testing.assert_allclose(acc, ref.acc_world, atol=1e-5)


def _planned(robot: RobotModel, mode: str, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    planner = JointPlanner(robot, _settings(robot, acceleration=mode), robot.posture(SEED))
    qs, qds, qdds = [], [], []
    for t in np.arange(0.0, 1.0 + dt / 2, dt):
        jr = planner.step(FIG5.sample(float(t)), float(t))
        qs.append(jr.q_des)
        qds.append(jr.qd_des)
        qdds.append(jr.qdd_des)
    return np.array(qs), np.array(qds), np.array(qdds)


def test_consistent_acceleration_is_the_derivative_of_the_velocity(dynarm3: RobotModel) -> None:
    """'consistent' q̈ = d/dt (J⁺v); 'pinv' q̈ = J⁺(a − J̇q̇) loses a null-space part."""
    dt = 1e-3
    sk = dynarm3.skeleton_idx
    _, qd_c, qdd_c = _planned(dynarm3, "consistent", dt)
    _, qd_p, qdd_p = _planned(dynarm3, "pinv", dt)
    fd_c = (qd_c[2:] - qd_c[:-2]) / (2 * dt)
    fd_p = (qd_p[2:] - qd_p[:-2]) / (2 * dt)
    err_c = np.abs(fd_c[:, sk] - qdd_c[1:-1, sk]).max()
    err_p = np.abs(fd_p[:, sk] - qdd_p[1:-1, sk]).max()
    assert err_c < 0.02  # central-difference error at dt = 1 ms
    assert err_p > 0.3  # the missing null-space term (~0.8 rad/s² on this task)
    # vectoring joints are consistent in both modes
    vi = dynarm3.vectoring_idx
    assert np.abs(fd_c[:, vi] - qdd_c[1:-1, vi]).max() < 0.05


def test_joint_velocity_is_the_derivative_of_ik_positions(dynarm3: RobotModel) -> None:
    dt = 1e-3
    q, qd, _ = _planned(dynarm3, "pinv", dt)
    fd = (q[2:] - q[:-2]) / (2 * dt)
    assert np.abs(fd - qd[1:-1]).max() < 5e-3


def test_eq7_feedback_terms(dynarm3: RobotModel) -> None:
    kp, kd = np.full(dynarm3.nq, 100.0), np.full(dynarm3.nq, 20.0)
    planner = JointPlanner(dynarm3, PlannerSettings(kp=kp, kd=kd), dynarm3.posture(SEED))
    ref = FIG5.sample(0.3)
    first = planner.step(ref, 0.3)
    q_meas = first.q_des + 0.01
    qd_meas = first.qd_des - 0.02
    planner2 = JointPlanner(dynarm3, PlannerSettings(kp=kp, kd=kd), first.q_des)
    jr = planner2.step(ref, 0.3, q=q_meas, qd=qd_meas)
    expected = jr.qdd_ff + kp * (jr.q_des - q_meas) + kd * (jr.qd_des - qd_meas)
    np.testing.assert_allclose(jr.qdd_des, expected, atol=1e-12)
    assert np.all(jr.q == q_meas)


def test_vectoring_from_jacobians_equals_the_frame_queries(robot: RobotModel) -> None:
    """Both routes to eq. (8)'s rates (frame queries after FK; world Jacobian + its derivative)."""
    rule = VerticalThrustRule(robot)
    assert rule.from_jacobians
    rng = np.random.default_rng(21)
    data = robot.model.createData()
    for _ in range(20):
        q = _random_skeleton(robot, rng)
        qd, qdd = rng.normal(size=robot.nq), rng.normal(scale=3.0, size=robot.nq)
        pin.forwardKinematics(robot.model, data, q, qd, qdd)
        expected = rule.targets(data)
        pin.computeJointJacobiansTimeVariation(robot.model, data, q, qd)
        got = rule.targets_from_jacobians(data, qd, qdd)
        for a, b in zip(got, expected, strict=True):
            np.testing.assert_allclose(a, b, atol=1e-10)


def test_ee_drift_from_jacobians_is_pinocchios_classical_acceleration(robot: RobotModel) -> None:
    from dynarm_cli.planning.kernels import ee_drift_world

    rng = np.random.default_rng(22)
    model, data = robot.model, robot.model.createData()
    fid = robot.ee_frame_id
    support = robot.support_mask(fid)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(20):
        q = _random_skeleton(robot, rng)
        qd = rng.normal(size=robot.nq)
        pin.forwardKinematics(model, data, q, qd, np.zeros(robot.nq))
        expected = pin.getFrameClassicalAcceleration(model, data, fid, lwa).linear
        p = pin.updateFramePlacement(model, data, fid).translation
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        np.testing.assert_allclose(
            ee_drift_world(data.J, data.dJ, qd, support, p), expected, atol=1e-10
        )
