"""Integral action on the flight base task (``flight.base_ki``, docs/flight.md "Integral action"):
the clamped integrator, its keys, and the hover sag of a 10 % heavier robot with and without it
(DART, 1.5 s hovers)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.control.flight_tasks import (
    BaseIntegrator,
    BaseTarget,
    PoseGains,
    base_acceleration_target,
    base_pid_target,
    base_pose_error,
)
from dynarm_cli.errors import ScenarioError
from dynarm_cli.log.records import StepRecord
from dynarm_cli.scenario import Scenario, load_scenario
from dynarm_cli.scenario.edit import with_edits

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
G = 9.81  # Pinocchio's gravity [m/s²]


def _yaw(angle: float) -> np.ndarray:
    c, s = np.cos(angle), np.sin(angle)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def test_integrator_sums_error_times_period_and_reset_zeroes_it() -> None:
    gains = PoseGains(ki_pos=4.0, ki_rot=2.0, integral_limit=10.0)
    integ = BaseIntegrator(gains, 1e-3)
    e = np.array([0.01, -0.02, 0.03, 0.001, 0.0, -0.002])
    for _ in range(5):
        term = integ.update(e)
    np.testing.assert_allclose(integ.state, 5 * 1e-3 * e, rtol=1e-13)
    np.testing.assert_allclose(term, np.repeat([4.0, 2.0], 3) * 5e-3 * e, rtol=1e-13)
    integ.reset()
    np.testing.assert_array_equal(integ.state, np.zeros(6))


def test_integrator_clamp_bounds_each_row_of_the_integral_term() -> None:
    """Anti-windup: a persistent error drives every row of ki ∫e to ±integral_limit, no further;
    it leaves the bound as soon as the error changes sign."""
    gains = PoseGains(ki_pos=50.0, ki_rot=20.0, integral_limit=1.5)
    integ = BaseIntegrator(gains, 1e-3)
    e = np.array([0.5, -0.5, 0.2, 0.3, -0.1, 0.05])
    for _ in range(100_000):  # 100 s of a large error
        term = integ.update(e)
    np.testing.assert_allclose(term, 1.5 * np.sign(e), rtol=1e-12)
    term = integ.update(-e)
    assert np.all(np.abs(term) < 1.5)
    np.testing.assert_allclose(
        term, np.sign(e) * (1.5 - np.repeat([50.0, 20.0], 3) * 1e-3 * np.abs(e))
    )


def test_integrator_row_with_zero_gain_does_not_integrate() -> None:
    integ = BaseIntegrator(PoseGains(ki_pos=10.0, ki_rot=0.0), 1e-3)
    for _ in range(10):
        term = integ.update(np.ones(6))
    np.testing.assert_allclose(term[:3], 10.0 * 10e-3, rtol=1e-13)
    np.testing.assert_array_equal(term[3:], np.zeros(3))
    assert integ.active
    assert not BaseIntegrator(PoseGains(), 1e-3).active


@pytest.mark.parametrize(
    ("gains", "period", "match"),
    [
        (PoseGains(ki_pos=1.0), 0.0, r"control period 0\.0 s \(allowed: > 0\)"),
        (PoseGains(ki_pos=-1.0), 1e-3, r"ki_pos -1\.0, ki_rot 0\.0 \(allowed: >= 0\)"),
        (PoseGains(ki_pos=1.0, integral_limit=0.0), 1e-3, r"integral_limit 0\.0 \(allowed: > 0\)"),
    ],
)
def test_integrator_refuses_bad_settings(gains: PoseGains, period: float, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        BaseIntegrator(gains, period)


def test_base_pid_target_is_the_pd_bit_for_bit_without_integral_and_adds_ki_z_with_it() -> None:
    gains = PoseGains(kp_pos=9.0, kd_pos=3.0, kp_rot=4.0, kd_rot=2.0)
    target = BaseTarget.hold(np.array([0.0, 0.0, 1.5]), np.eye(3))
    R = _yaw(0.2)
    pos, v = np.array([0.01, -0.02, 1.49]), np.array([0.1, 0.0, -0.05, 0.0, 0.02, 0.1])
    pd = base_acceleration_target(pos, R, v, target, gains)
    off = BaseIntegrator(gains, 1e-3)  # ki = 0
    np.testing.assert_array_equal(base_pid_target(pos, R, v, target, gains, off), pd)
    np.testing.assert_array_equal(base_pid_target(pos, R, v, target, gains, None), pd)
    pid = PoseGains(9.0, 3.0, 4.0, 2.0, ki_pos=5.0, ki_rot=7.0)
    on = BaseIntegrator(pid, 1e-3)
    a = base_pid_target(pos, R, v, target, pid, on)
    e = base_pose_error(pos, R, target)
    np.testing.assert_allclose(e[:3], [-0.01, 0.02, 0.01], atol=1e-15)
    np.testing.assert_allclose(e[3:], [0.0, 0.0, -0.2], atol=1e-12)
    # the integral term enters the world-frame (p̈, ω̇), hence R_WBᵀ in the base frame
    term = np.repeat([5.0, 7.0], 3) * 1e-3 * e
    np.testing.assert_allclose(a - pd, np.concatenate([R.T @ term[:3], R.T @ term[3:]]), atol=1e-15)


# -- scenario keys ------------------------------------------------------------------------------


def _hover(**edits: object) -> Scenario:
    s = load_scenario(SCENARIOS / "flight_hover.yaml")
    return with_edits(s, {"task.hold_after": 1.4, **edits})


@pytest.mark.parametrize(
    ("key", "value", "match"),
    [
        ("flight.base_ki", -1.0, r"flight\.base_ki.*-1"),
        ("flight.base_ki", "fast", r"flight\.base_ki.*fast"),
        ("flight.base_integral_limit", 0.0, r"flight\.base_integral_limit.*0"),
    ],
)
def test_integral_keys_refuse_bad_values(key: str, value: object, match: str) -> None:
    with pytest.raises(ScenarioError, match=match):
        _hover(**{key: value})


def test_base_ki_at_or_beyond_the_stability_bound_is_refused_naming_the_bound() -> None:
    """s³ + kd s² + kp s + ki (the PID on a double integrator) is stable iff ki < kp kd."""
    from dynarm_cli.pipeline.flight_setup import flight_setup

    s = _hover(**{"flight.base_kp": 25.0, "flight.base_kd": 10.0, "flight.base_ki": 250.0})
    with pytest.raises(
        ScenarioError, match=r"flight\.base_ki: 250 \(allowed: 0 <= base_ki < .* = 250"
    ):
        flight_setup(s, "sim")
    setup = flight_setup(with_edits(s, {"flight.base_ki": 249.0}), "sim")
    assert setup.base_gains.ki_pos == setup.base_gains.ki_rot == 249.0
    assert setup.meta.settings["flight.base_ki"] == "249"


# -- DART: the sag of a 10 % heavier robot -----------------------------------------------------


def _hover_sag(controller: str, ki: float) -> tuple[float, float]:
    """(final, worst) base position error [m] of a 1.5 s hover of a 10 % heavier dragon4, base
    gains 100 /s², 20 /s."""
    from dynarm_cli.log.flight_channels import FlightStepRecord
    from dynarm_cli.pipeline.flight_sim import run_flight_simulation

    s = _hover(
        **{
            "flight.controller": controller,
            "flight.base_kp": 100.0,
            "flight.base_kd": 20.0,
            "flight.base_ki": ki,
            "sim.model_mismatch.mass_scale": 1.1,
        }
    )
    records: list[StepRecord] = []
    outcome = run_flight_simulation(s, records.append)
    last = records[-1]
    assert isinstance(last, FlightStepRecord)
    final = float(np.linalg.norm(last.base_pose[:3] - np.array(s.flight.base_position)))
    return final, outcome.max_base_position_error


def test_whole_body_hover_sag_is_dm_g_over_m_kp_without_integral_and_vanishes_with_it() -> None:
    """Steady state of the PD on the nominal model: m (g + kp e) = 1.1 m g, e = 0.1 g / kp
    = 9.81 mm at kp = 100 /s² (measured 9.82 mm); with ki = 200 /s³ (closed-loop poles −13.8,
    −3.1 ± 2.2j /s) the sag is gone after 1.5 s (measured 0.5 µm)."""
    sag_pd, _ = _hover_sag("whole_body", 0.0)
    assert sag_pd == pytest.approx(0.1 * G / 100.0, rel=0.01)
    sag_pid, worst_pid = _hover_sag("whole_body", 200.0)
    assert sag_pid < 1e-4
    assert worst_pid < sag_pd  # the transient dips less than the PD's steady sag


def test_multirotor_baseline_uses_the_same_integral_action() -> None:
    """The baseline's PD alone would sag ≈ 9.8 mm like the whole body's (same nominal mass)."""
    sag_pid, _ = _hover_sag("multirotor", 200.0)
    assert sag_pid < 1e-3
