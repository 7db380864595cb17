"""The realism options in flight simulation (issue #15, "Realism"; docs/flight.md): rotor lag,
thrust and sensor noise (joints and base), model mismatch. DART runs ≤ 0.1 s of flight."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.errors import ScenarioError
from dynarm_cli.log.flight_channels import FlightStepRecord
from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.flight_realism import RotorThrust, lag_factor, measure
from dynarm_cli.pipeline.flight_sim import FlightSimOutcome
from dynarm_cli.scenario import Scenario, load_scenario
from dynarm_cli.scenario.schema import SimConfig

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def _hover(**sim: object) -> Scenario:
    """flight_hover shortened to 0.1 s (101 cycles), with these ``sim`` keys."""
    s = load_scenario(SCENARIOS / "flight_hover.yaml")
    noise = sim.pop("sensor_noise", {})
    assert isinstance(noise, dict)
    mismatch = sim.pop("model_mismatch", {})
    assert isinstance(mismatch, dict)
    cfg = s.sim.model_copy(
        update={
            **sim,
            "sensor_noise": s.sim.sensor_noise.model_copy(update=noise),
            "model_mismatch": s.sim.model_mismatch.model_copy(update=mismatch),
        }
    )
    return s.model_copy(update={"sim": cfg, "task": s.task.model_copy(update={"hold_after": 0.0})})


def _run_with_outcome(s: Scenario) -> tuple[list[FlightStepRecord], FlightSimOutcome]:
    from dynarm_cli.pipeline.flight_sim import run_flight_simulation

    records: list[StepRecord] = []
    outcome = run_flight_simulation(s, records.append)
    assert all(isinstance(r, FlightStepRecord) for r in records)
    return records, outcome  # type: ignore[return-value]


def _run(s: Scenario) -> list[FlightStepRecord]:
    return _run_with_outcome(s)[0]


def test_rotor_lag_one_step_is_the_implicit_euler_first_order_response() -> None:
    """T λ̇ = λ_cmd − λ over one step Δt: λ₁ = λ₀ + Δt/(T + Δt) (λ_cmd − λ₀)."""
    cfg = SimConfig(rotor_time_constant=0.03)
    rotors = RotorThrust(cfg, 1e-3, np.zeros(2), np.full(2, 40.0), np.random.default_rng(0))
    np.testing.assert_allclose(rotors.apply(np.array([10.0, 20.0])), [10.0, 20.0])
    out = rotors.apply(np.array([20.0, 50.0]))  # 50 N is clipped to λ_max = 40 N
    alpha = 1e-3 / (0.03 + 1e-3)
    np.testing.assert_allclose(out, [10.0 + alpha * 10.0, 20.0 + alpha * 20.0], rtol=1e-14)
    assert lag_factor(0.0, 1e-3) == 1.0


def test_rotor_lag_in_flight_applies_the_first_order_response_of_the_command() -> None:
    s = _hover(rotor_time_constant=0.03)
    robot = RobotModel.from_file(s.robot_file)
    records = _run(s)
    cmd = np.array([np.clip(r.thrust_cmd, robot.thrust_min, robot.thrust_max) for r in records])
    applied = np.array([r.thrust_applied for r in records])
    alpha = 1e-3 / (0.03 + 1e-3)
    np.testing.assert_allclose(applied[0], cmd[0], rtol=1e-12)
    np.testing.assert_allclose(
        applied[1:], applied[:-1] + alpha * (cmd[1:] - applied[:-1]), rtol=1e-10, atol=1e-9
    )
    assert float(np.max(np.abs(applied - cmd))) > 1e-3  # the lag really changed the thrust


def test_flight_noise_is_seeded_and_only_in_the_measurement() -> None:
    noise = {"q": 0.001, "qd": 0.01, "base_position": 0.001, "base_attitude": 0.001}
    a, outcome = _run_with_outcome(_hover(thrust_noise=0.5, sensor_noise=dict(noise), seed=3))
    b = _run(_hover(thrust_noise=0.5, sensor_noise=dict(noise), seed=3))
    c = _run(_hover(thrust_noise=0.5, sensor_noise=dict(noise), seed=4))
    for name in ("q_meas", "qd_meas", "base_pose_meas", "thrust_applied", "base_pose"):
        np.testing.assert_array_equal(
            [getattr(r, name) for r in a], [getattr(r, name) for r in b], err_msg=name
        )
    assert not np.array_equal([r.base_pose_meas for r in a], [r.base_pose_meas for r in c])
    last = a[-1]
    assert last.base_pose_meas is not None
    pos_noise = np.array([r.base_pose_meas[:3] - r.base_pose[:3] for r in a])  # type: ignore[index]
    assert 0.5e-3 < float(pos_noise.std()) < 1.5e-3  # 1 mm per axis
    q_noise = np.array([r.q_meas - r.q_true for r in a])  # type: ignore[operator]
    assert 0.5e-3 < float(q_noise.std()) < 1.5e-3
    thrust_noise = np.array([r.thrust_applied - r.thrust_cmd for r in a])  # type: ignore[operator]
    assert 0.3 < float(thrust_noise.std()) < 0.7
    # the flight metrics are those of the true state, the measured ones alongside
    target = a[0].base_pose_target[:3]  # type: ignore[index]
    true_drift = max(float(np.linalg.norm(r.base_pose[:3] - target)) for r in a)  # type: ignore[index]
    meas_drift = max(float(np.linalg.norm(r.base_pose_meas[:3] - target)) for r in a)  # type: ignore[index]
    assert outcome.max_base_position_error == pytest.approx(true_drift, rel=1e-12)
    assert outcome.max_base_position_error_meas == pytest.approx(meas_drift, rel=1e-12)
    assert outcome.max_base_position_error_meas > 2 * outcome.max_base_position_error


def test_base_attitude_noise_is_a_rotation_of_the_stated_size() -> None:
    import pinocchio as pin

    cfg = SimConfig.model_validate({"sensor_noise": {"base_attitude": 0.01}})
    q = np.concatenate([[0.0, 0.0, 1.5], [0.0, 0.0, 0.0, 1.0], np.zeros(2)])
    angles = []
    rng = np.random.default_rng(0)
    for _ in range(400):
        m = measure(cfg, rng, q, np.zeros(8))
        assert m.noisy and abs(float(np.linalg.norm(m.q[3:7])) - 1.0) < 1e-12
        R = pin.Quaternion(m.q[3:7]).toRotationMatrix()
        angles.append(pin.log3(R))
    assert 0.008 < float(np.std(angles)) < 0.012
    exact = measure(SimConfig(), rng, q, np.zeros(8))
    assert not exact.noisy
    np.testing.assert_array_equal(exact.q, q)


def test_mass_mismatch_makes_the_simulated_robot_heavier_than_the_model() -> None:
    from dynarm_cli.model.floating import FlightModel
    from dynarm_cli.sim.dart_flyer import DartFlyer

    s = _hover()
    robot = RobotModel.from_file(s.robot_file)
    heavy = DartFlyer(robot, 1000.0, mass_scale=1.1)
    # the base block of DART's mass matrix (Skeleton.getMass() is a cache not updated by it)
    mass = FlightModel(robot).mass
    assert heavy.mass_matrix()[0, 0] == pytest.approx(1.1 * mass, rel=1e-12)
    # in closed loop: the controller's nominal hover thrust no longer holds the heavier robot
    nominal = _run(s)
    sagging = _run(_hover(model_mismatch={"mass_scale": 1.1}))
    z0 = nominal[0].base_pose_target[2]  # type: ignore[index]
    assert abs(nominal[-1].base_pose[2] - z0) < 1e-4  # type: ignore[index]
    assert sagging[-1].base_pose[2] - z0 < -2e-3  # type: ignore[index]


def test_base_noise_is_refused_with_a_fixed_base() -> None:
    from dynarm_cli.pipeline.simulate import prepare_simulation

    s = load_scenario(SCENARIOS / "fig5_case_C.yaml")
    noise = s.sim.sensor_noise.model_copy(update={"base_position": 0.001})
    s = s.model_copy(update={"sim": s.sim.model_copy(update={"sensor_noise": noise})})
    with pytest.raises(
        ScenarioError, match=r"sim\.sensor_noise\.base_position: 0\.001 needs base: floating"
    ):
        prepare_simulation(s)
