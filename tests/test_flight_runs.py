"""Flight as a job (issue #15 slice 5): dragon4, `plan`/`simulate` with base: floating, the flight
log channels and the multirotor baseline. DART runs stay ≤ 1.5 s; the 10 s hover is in
scripts/flight_hover.py and docs/flight.md."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.errors import ScenarioError
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.model.summary import summarize_robot
from dynarm_cli.resources import builtin_robot_file
from dynarm_cli.scenario import Scenario, load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
G = 9.81


def _scenario(name: str, **flight: object) -> Scenario:
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    if flight:
        s = s.model_copy(update={"flight": s.flight.model_copy(update=flight)})
    return s


def test_dragon4_is_a_flying_chain_with_stated_limits() -> None:
    path = builtin_robot_file("dragon4")
    assert path is not None
    robot = RobotModel.from_file(path)
    s = summarize_robot(robot)
    assert robot.spec.base == "floating"
    assert (len(s.skeleton_joints), len(s.vectoring_joints), len(s.rotors)) == (6, 8, 4)
    assert all(len(r.vectoring_joints) == 2 for r in s.rotors)
    # the floating root carries a rotor and is carried by the thrust: all 6.3 kg move
    assert s.fixed_base_mass == 0.0
    assert s.moving_mass == pytest.approx(4 * 1.2 + 3 * 0.5, abs=1e-5)  # + the 1 mg ee frame
    assert s.thrust_to_weight == pytest.approx(120.0 / (s.moving_mass * G), rel=1e-12)
    assert round(s.thrust_to_weight, 2) == 1.94
    assert robot.model.frames[robot.rotors[0].parent_frame_id].name.startswith("link1")


def test_flight_plan_residual_on_all_rows_and_limits(tmp_path: Path) -> None:
    from dynarm_cli.log.flight_channels import read_flight_series
    from dynarm_cli.pipeline.runs import plan_to_files
    from dynarm_cli.runs.sources.dynarm import load_log

    s = _scenario("flight_swing").model_copy(update={"rate_hz": 200.0})
    files = plan_to_files(s, tmp_path)
    numbers = json.loads((tmp_path / "flight.json").read_text())
    assert numbers["max_residual"] <= 1e-6  # base rows included
    assert numbers["max_base_position_error"] <= 1e-3
    assert numbers["max_ee_error"] <= 5e-3
    log = load_log(files.log).log
    meta = log.meta
    assert np.all(log.tau <= meta.torque_max + 1e-6) and np.all(log.tau >= meta.torque_min - 1e-6)
    assert np.all(log.thrust <= meta.thrust_max + 1e-6)
    series = read_flight_series(files.log, meta.rotor_names)
    n = log.n_steps
    assert series["base_pose"].shape == (n, 7) and series["base_twist_target"].shape == (n, 6)
    assert "base_pose_meas" not in series.fields  # plans have no measurement
    np.testing.assert_allclose(np.linalg.norm(series["thrust_vec"], axis=2), log.thrust, atol=1e-9)
    np.testing.assert_allclose(series["base_pose_target"][:, :3], [[0.0, 0.0, 1.5]] * n)
    np.testing.assert_allclose(series.t, log.t, atol=1e-9)
    # CSV export: base pose/twist, their target twins, world-frame thrust vectors
    from dynarm_cli.runs.export import export_log

    csv_path = export_log(log, tmp_path / "plan.csv")
    rows = list(csv.reader(csv_path.open()))
    header, values = rows[0], np.array(rows[1:], dtype=float)
    col = {name: i for i, name in enumerate(header)}
    for name in ("base_pos.z", "base_quat.w", "base_twist.wx", "base_pos_target.x"):
        assert name in col
    assert "base_pos_meas.x" not in col
    assert [h for h in header if h.startswith("q_meas")] == []  # plans: no measured joints
    np.testing.assert_allclose(values[:, col["base_pos.z"]], series["base_pose"][:, 2])
    np.testing.assert_allclose(values[:, col["base_quat.w"]], series["base_pose"][:, 6])
    np.testing.assert_allclose(values[:, col["base_twist.wz"]], series["base_twist"][:, 5])
    np.testing.assert_allclose(
        values[:, col["thrust_vec.thrust3.z"]], series["thrust_vec"][:, 2, 2]
    )
    assert sum(h.startswith("thrust_vec.") for h in header) == 3 * meta.nr


def test_flight_plan_backends_agree() -> None:
    """The cone through Clarabel and the polyhedral form through daqp plan the same motion."""
    from dynarm_cli.log.records import StepRecord
    from dynarm_cli.pipeline.flight_plan import run_flight_plan

    s = _scenario("flight_swing").model_copy(update={"rate_hz": 100.0})
    out: dict[str, list[StepRecord]] = {}
    for solver in ("clarabel", "daqp"):
        run = s.model_copy(update={"id": s.id.model_copy(update={"solver": solver})})
        out[solver] = []
        assert run_flight_plan(run, out[solver].append).max_residual <= 1e-6
    assert out["clarabel"][0].status == "optimal"
    for a, b in zip(out["clarabel"], out["daqp"], strict=True):
        np.testing.assert_allclose(a.thrust, b.thrust, atol=1e-5)
        np.testing.assert_allclose(a.tau, b.tau, atol=1e-5)


def test_flight_plan_refuses_the_closed_loop_baseline() -> None:
    from dynarm_cli.pipeline.flight_plan import prepare_flight_plan

    with pytest.raises(ScenarioError, match=r"flight\.controller: 'multirotor' is a closed-loop"):
        prepare_flight_plan(_scenario("flight_swing", controller="multirotor"))


def test_flight_sim_needs_one_dart_step_per_cycle() -> None:
    from dynarm_cli.pipeline.flight_sim import prepare_flight_simulation

    s = _scenario("flight_hover")
    s = s.model_copy(update={"sim": s.sim.model_copy(update={"step_hz": 2000.0})})
    with pytest.raises(ScenarioError, match=r"sim\.step_hz: 2000 Hz \(allowed with base: floating"):
        prepare_flight_simulation(s)


def test_flight_sim_refuses_a_fixed_base_controller() -> None:
    from dynarm_cli.pipeline.flight_sim import prepare_flight_simulation

    s = _scenario("flight_hover")
    s = s.model_copy(update={"sim": s.sim.model_copy(update={"controller": "separated"})})
    with pytest.raises(
        ScenarioError, match=r"sim\.controller: 'separated' is a fixed-base controller"
    ):
        prepare_flight_simulation(s)


def test_cli_flight_errors_are_one_line_and_write_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from dynarm_cli.cli.main import main

    text = (SCENARIOS / "flight_hover.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(text.replace("controller: whole_body", "controller: rigid"))
    assert main(["plan", str(bad), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "flight.controller" in err[0] and "whole_body" in err[0]
    slow = tmp_path / "slow.yaml"
    slow.write_text(text.replace("step_hz: 1000", "step_hz: 2000"))
    assert main(["simulate", str(slow), "-o", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "sim.step_hz: 2000 Hz" in err[0]
    base = tmp_path / "base.yaml"
    base.write_text(text.replace("controller: whole_body", "controller: multirotor"))
    assert main(["plan", str(base), "-o", str(tmp_path / "out")]) == 2
    assert "flight.controller: 'multirotor'" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_flight_swing_in_dart_meets_the_issue_numbers(tmp_path: Path) -> None:
    """EE ≤ 1 cm, base within 2 cm and 2°, thrust and torque within limits (issue #15)."""
    from dynarm_cli.log.flight_channels import read_flight_series
    from dynarm_cli.pipeline.runs import simulate_to_files

    files = simulate_to_files(_scenario("flight_swing"), tmp_path)
    numbers = json.loads((tmp_path / "flight.json").read_text())
    assert numbers["max_ee_error"] <= 0.01
    assert numbers["max_base_position_error"] <= 0.02
    assert np.degrees(numbers["max_base_attitude_error"]) <= 2.0
    assert numbers["max_thrust_ratio"] <= 1.0 and numbers["max_torque_ratio"] <= 1.0
    series = read_flight_series(files.log, _rotors())
    np.testing.assert_allclose(series["base_pose"], series["base_pose_meas"])
    from dynarm_cli.runs.export import export_log
    from dynarm_cli.runs.sources.dynarm import load_log

    log = load_log(files.log).log
    header = next(csv.reader(export_log(log, tmp_path / "sim.csv").open()))
    for name in ("base_pos_meas.x", "base_quat_meas.w", "base_twist_meas.vz", "base_twist.wy"):
        assert name in header
    assert [h for h in header if h.startswith("q_meas.")] == [
        f"q_meas.{j}" for j in log.meta.joint_names
    ]  # joints only, no base
    travel = np.linalg.norm(np.subtract([0.60, 0.82, 1.5], [0.94103581, 1.18585401, 1.5]))
    assert travel >= 0.5


def _rotors() -> tuple[str, ...]:
    path = builtin_robot_file("dragon4")
    assert path is not None
    return RobotModel.from_file(path).rotor_names


def test_multirotor_baseline_misses_the_end_effector_on_the_same_task() -> None:
    """The rigid-multirotor allocation with separate joint servos: the base holds, the end
    effector does not (measured: 8.4 cm against 0.7 cm, docs/flight.md)."""
    from dynarm_cli.pipeline.flight_sim import run_flight_simulation

    s = _scenario("flight_swing", controller="multirotor")
    s = s.model_copy(update={"task": s.task.model_copy(update={"hold_after": 0.0})})
    out = run_flight_simulation(s, lambda rec: None)
    assert out.max_base_position_error <= 0.02
    assert out.max_ee_error >= 0.05  # the whole-body controller: <= 0.01 on the same task


def test_flight_hover_short_in_dart() -> None:
    from dynarm_cli.pipeline.flight_sim import run_flight_simulation

    s = _scenario("flight_hover")
    s = s.model_copy(update={"task": s.task.model_copy(update={"hold_after": 0.4})})
    out = run_flight_simulation(s, lambda rec: None)
    assert out.max_base_position_error <= 1e-3
    assert np.degrees(out.max_base_attitude_error) <= 0.1
