"""Closed-loop simulation in DART (paper Sec. IV-B, V-C; Figs. 7-9) and the Table I baselines."""

from __future__ import annotations

from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from dynarm_cli.cli.main import main
from dynarm_cli.control.controllers import ee_state, hover_thrust
from dynarm_cli.errors import InfeasibleIDError, SimulationDivergedError
from dynarm_cli.log import read_log
from dynarm_cli.log.records import LogData, LogMeta, StepRecord
from dynarm_cli.metrics import read_summary
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import load_robot
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.pipeline.simulate import run_simulation
from dynarm_cli.scenario import Scenario, load_scenario, parse_scenario, scenario_to_yaml
from dynarm_cli.sim.dart_sim import DartArm
from tests.conftest import ROOT

SCENARIOS = ROOT / "scenarios"


def _scenario(name: str, **changes: Any) -> Scenario:
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    if not changes:
        return s
    data = yaml.safe_load(scenario_to_yaml(s))
    for dotted, value in changes.items():
        node = data
        *head, last = dotted.split("__")
        for key in head:
            node = node[key]
        node[last] = value
    return parse_scenario(data, source=f"{name}-variant.yaml", base_dir=SCENARIOS)


def _log(records: list[StepRecord], s: Scenario) -> LogData:
    from dynarm_cli.pipeline.build import log_meta

    meta: LogMeta = log_meta(s, load_robot(s), "sim")
    return LogData.from_records(meta, records)


@cache
def _sim(name: str, **changes: Any) -> tuple[Scenario, LogData]:
    s = _scenario(name, **changes)
    records: list[StepRecord] = []
    run_simulation(s, records.append)
    return s, _log(records, s)


def _metrics(log: LogData, robot: RobotModel) -> dict[str, float]:
    assert log.q_meas is not None and log.tau_applied is not None
    assert log.thrust_applied is not None
    sk, vi = robot.skeleton_idx, robot.vectoring_idx
    return {
        "ee_err": float(np.linalg.norm(log.ee_pos - log.ee_pos_target, axis=1).max()),
        "q_err": float(np.abs(log.q_meas - log.q_des)[:, sk].max()),
        "gimbal_err": float(np.abs(log.q_meas - log.q_des)[:, vi].max()),
        "tau_peak": float(np.abs(log.tau_applied[:, sk]).max()),
        "thrust_max": float(log.thrust_applied.max()),
    }


def test_fig7_min_jerk_tracking() -> None:
    """Paper Fig. 7: max end-effector error < 0.05 m; dynarm aims for ≤ 0.01 m, joints ≤ 0.05 rad."""
    s, log = _sim("fig5_case_C")
    m = _metrics(log, load_robot(s))
    assert m["ee_err"] <= 0.01
    assert m["q_err"] <= 0.05
    # the controller ran online: the ID used the simulator's measured state
    assert log.q_meas is not None
    np.testing.assert_array_equal(log.q, log.q_meas)


def test_fig9_figure_eight_within_limits() -> None:
    s, log = _sim("fig8_figure_eight")
    robot = load_robot(s)
    m = _metrics(log, robot)
    assert m["ee_err"] <= 0.05
    assert (
        log.tau_applied is not None and log.tau_cmd is not None and log.thrust_applied is not None
    )
    assert np.all(np.abs(log.tau_applied) <= robot.torque_peak + 1e-9)
    assert np.all(np.abs(log.tau_cmd) <= robot.torque_peak + 1e-9)  # never saturated
    assert np.all(log.thrust_applied <= robot.thrust_max + 1e-9)
    assert np.all(log.thrust_applied >= robot.thrust_min - 1e-9)
    speed = np.linalg.norm(log.ee_vel, axis=1)
    assert speed.max() == pytest.approx(2.5, abs=0.05)


@pytest.mark.parametrize("task", ["fig5_case_C", "fig8_figure_eight"])
def test_baselines_on_the_same_task(task: str) -> None:
    """Table I: separated control tracks far worse; quasi-static needs far more joint torque."""
    s, integrated = _sim(task)
    robot = load_robot(s)
    _, separated = _sim(task, sim__controller="separated")
    _, quasi = _sim(task, sim__controller="quasi_static")
    mi, ms, mq = (_metrics(x, robot) for x in (integrated, separated, quasi))
    assert ms["ee_err"] > 10 * mi["ee_err"] and ms["ee_err"] > 0.05
    assert mq["tau_peak"] > 1.2 * mi["tau_peak"]
    assert set(separated.status) == {"separated"} and set(quasi.status) == {"quasi_static"}
    # separated holds every rotor at its own link's hover thrust
    assert separated.thrust_applied is not None
    np.testing.assert_allclose(
        separated.thrust_applied, np.tile(hover_thrust(robot), (separated.n_steps, 1))
    )


def test_hover_thrust_carries_each_link(dynarm3: RobotModel) -> None:
    # link body (incl. the next module's stator) + its gimbal frames, times g
    # link structure + 20 % of the next module + gimbal frames + motor/propeller
    link_mass = 0.95 + 0.2 * 0.78 + 0.2 + 0.15
    last_mass = 0.95 + 0.2 + 0.15 + 1e-6
    np.testing.assert_allclose(
        hover_thrust(dynarm3), 9.81 * np.array([link_mass, link_mass, last_mass]), rtol=1e-6
    )


def test_gimbal_feedforward_removes_the_counter_torque_tilt() -> None:
    """PD-only gimbals lean under σλ; the ID's gimbal torque as feed-forward removes that."""
    s, pd_only = _sim("fig8_figure_eight")
    _, with_ff = _sim("fig8_figure_eight", sim__gimbal_feedforward=True)
    robot = load_robot(s)
    a, b = _metrics(pd_only, robot), _metrics(with_ff, robot)
    assert a["gimbal_err"] > 0.02  # degrees of tilt with a soft servo
    assert b["gimbal_err"] < a["gimbal_err"] / 10


def test_open_loop_plan_replay_reproduces_the_plan() -> None:
    """Planned τ, λ (consistent q̈) applied open loop from the exact initial state."""
    s = _scenario("fig5_case_C", planner__acceleration="consistent")
    recs: list[StepRecord] = []
    run_plan(s, recs.append)
    robot = load_robot(s)
    arm = DartArm(robot, s.rate_hz)
    data = robot.model.createData()
    arm.set_state(recs[0].q, recs[0].qd)
    worst = 0.0
    for rec in recs:
        q, qd = arm.state()
        worst = max(worst, float(np.linalg.norm(ee_state(robot, data, q, qd)[0] - rec.ee_pos)))
        arm.apply(rec.tau, rec.thrust)
        arm.step()
    assert worst < 3e-3


def test_realism_options_are_seeded_and_matter() -> None:
    base = {"sim__thrust_noise": 0.5, "sim__rotor_time_constant": 0.03}
    _, a = _sim("fig5_case_C", **base, sim__seed=1)
    _, b = _sim("fig5_case_C", **base, sim__seed=1)
    _, c = _sim("fig5_case_C", **base, sim__seed=2)
    s, clean = _sim("fig5_case_C")
    assert a.thrust_applied is not None and b.thrust_applied is not None
    assert c.thrust_applied is not None
    np.testing.assert_array_equal(a.thrust_applied, b.thrust_applied)
    assert np.abs(a.thrust_applied - c.thrust_applied).max() > 0.1
    robot = load_robot(s)
    assert _metrics(a, robot)["ee_err"] > _metrics(clean, robot)["ee_err"]
    # a 20 % heavier simulated robot is still tracked within the paper's bound
    _, heavy = _sim(
        "fig5_case_C", sim__model_mismatch__mass_scale=1.2, sim__model_mismatch__inertia_scale=1.2
    )
    assert _metrics(heavy, robot)["ee_err"] < 0.05


def test_sensor_noise_reaches_the_controller_only() -> None:
    _, log = _sim("fig5_case_C", sim__sensor_noise__q=1e-3, sim__sensor_noise__qd=1e-2)
    assert log.q_meas is not None and log.q_true is not None and log.qd_meas is not None
    assert log.qd_true is not None
    # the controller used the measured state; the true state is the simulator's own
    np.testing.assert_array_equal(log.q, log.q_meas)
    np.testing.assert_array_equal(log.qd, log.qd_meas)
    assert 0.5e-3 < float(np.std(log.q_meas - log.q_true)) < 2e-3
    assert 0.5e-2 < float(np.std(log.qd_meas - log.qd_true)) < 2e-2


def test_divergence_stops_with_an_error() -> None:
    s = _scenario("fig8_figure_eight", sim__controller="separated", sim__actuator_limits="rated")
    records: list[StepRecord] = []
    with pytest.raises(
        SimulationDivergedError,
        match=r"t=\d\.\d+ s: (joint \w+ at .* beyond its limits|end-effector error)",
    ):
        run_simulation(s, records.append)
    assert 100 < len(records) < 2500


def test_joint_limit_divergence() -> None:
    s = _scenario(
        "fig8_figure_eight",
        sim__controller="separated",
        sim__actuator_limits="rated",
        sim__max_ee_error=10.0,
        sim__joint_limit_margin=0.0,
    )
    with pytest.raises(SimulationDivergedError, match=r"joint \w+ at .* beyond its limits"):
        run_simulation(s, lambda r: None)


def test_cli_simulate_writes_log_and_summary(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["simulate", "-o", str(tmp_path)]) == 0
    summary = read_summary(tmp_path / "summary.json")
    tr = summary.tracking
    assert (
        tr is not None and tr.ee_pos_error_max is not None and tr.skeleton_q_error_max is not None
    )
    assert tr.ee_pos_error_max <= 0.01 and tr.skeleton_q_error_max <= 0.05
    assert summary.timing is not None and summary.timing.wall_time > 0
    assert summary.timing.real_time_factor is not None and summary.timing.real_time_factor > 0
    assert summary.settings["controller"] == "integrated"
    log = read_log(tmp_path / "sim.mcap")
    assert log.complete and log.meta.kind == "sim" and log.n_steps == 1001
    assert "dartpy" in log.meta.versions
    assert "ee error max" in capsys.readouterr().out


def test_cli_diverged_simulation_keeps_a_closed_partial_log(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = (SCENARIOS / "fig8_figure_eight.yaml").read_text()
    text = text.replace("controller: integrated", "controller: separated")
    text = text.replace("actuator_limits: peak", "actuator_limits: rated")
    text = text.replace("robot: dynarm3", f"robot: {ROOT / 'robots/dynarm3/robot.yaml'}")
    scen = tmp_path / "diverge.yaml"
    scen.write_text(text)
    code = main(["simulate", str(scen), "-o", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code != 0 and len(err.strip().splitlines()) == 1
    assert "beyond its limits" in err or "end-effector error" in err
    assert err.startswith("dynarm: error: ")
    partial = tmp_path / "out" / "sim.partial.mcap"
    log = read_log(partial)
    assert not log.complete and "SimulationDivergedError" in log.error
    assert 100 < log.n_steps < 2500
    assert err.strip().endswith(f"; partial log kept: {partial} ({log.n_steps} steps)")
    # the rule of docs/simulation.md: a run that does not finish keeps its partial log only
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["sim.partial.mcap"]


def test_infeasible_step_in_simulation_stops_cleanly() -> None:
    s = _scenario(
        "fig8_figure_eight",
        sim__model_mismatch__mass_scale=3.0,
        sim__model_mismatch__inertia_scale=3.0,
        id__torque_limits="rated",
    )
    with pytest.raises(InfeasibleIDError, match=r"t=0\.\d+ s"):
        run_simulation(s, lambda r: None)


def test_bad_step_rate(capsys: pytest.CaptureFixture[str]) -> None:
    from dynarm_cli.errors import ScenarioError
    from dynarm_cli.pipeline.simulate import prepare_simulation

    with pytest.raises(ScenarioError, match=r"sim\.step_hz: 1500 Hz must be an integer multiple"):
        prepare_simulation(_scenario("fig5_case_C", sim__step_hz=1500.0))


def test_second_robot_closed_loop() -> None:
    """dynarm4x2 (16 joints, 8 roll-gimballed rotors) tracks its swing in closed loop."""
    s, log = _sim("dynarm4x2_swing")
    m = _metrics(log, load_robot(s))
    assert m["ee_err"] <= 0.01 and m["q_err"] <= 0.05
