"""`dynarm analyze` of flight logs (issue 15): the robot's flying variant, the summary's
``flight_metrics`` from the log, the forward kinematics from the measured base, the ID check's
reason, the flight figures of the analysis report; fixed-base logs as before.

The runs are short: a 0.4 s hover of the shipped ``flight_hover.yaml`` with sensor noise on the
base (so the true and the measured errors differ), and the shipped swing planned at 200 Hz.
"""

from __future__ import annotations

import json
import shutil
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import pytest
import yaml

from dynarm_cli.cli.main import main
from dynarm_cli.metrics.summary import read_summary
from dynarm_cli.runs.sources.dynarm import load_log

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@dataclass(frozen=True)
class FlightLogs:
    """A short noisy hover simulation and a planned swing, each with its run's summary.json."""

    sim: Path
    plan: Path


def _scenario(tmp: Path, name: str, edits: dict[str, object]) -> Path:
    doc = yaml.safe_load((SCENARIOS / name).read_text(encoding="utf-8"))
    for key, value in edits.items():
        *parents, leaf = key.split(".")
        node = doc
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    path = tmp / name
    path.write_text(yaml.safe_dump(doc), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def logs(tmp_path_factory: pytest.TempPathFactory) -> FlightLogs:
    root = tmp_path_factory.mktemp("flight_analyze")
    hover = _scenario(
        root,
        "flight_hover.yaml",
        {
            "task.hold_after": 0.3,
            "sim.sensor_noise.base_position": 2e-4,
            "sim.sensor_noise.base_attitude": 2e-4,
            "sim.seed": 3,
        },
    )
    swing = _scenario(root, "flight_swing.yaml", {"rate_hz": 200.0})
    assert main(["simulate", str(hover), "-o", str(root / "sim")]) == 0
    assert main(["plan", str(swing), "-o", str(root / "plan")]) == 0
    return FlightLogs(root / "sim" / "sim.mcap", root / "plan" / "plan.mcap")


def _analyze(log: Path, out: Path, *extra: str) -> dict[str, object]:
    assert main(["analyze", str(log), "-o", str(out), *extra]) == 0
    doc = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    assert isinstance(doc, dict)
    return doc


def _run_flight_metrics(log: Path) -> dict[str, float | None]:
    doc = json.loads(log.with_name("summary.json").read_text(encoding="utf-8"))
    metrics = doc["flight_metrics"]
    assert isinstance(metrics, dict)
    return metrics


def _assert_same_metrics(analysed: dict[str, object], run: dict[str, float | None]) -> None:
    for key, value in run.items():
        if value is None:
            continue
        got = analysed[key]
        assert isinstance(got, float), key
        assert got == pytest.approx(value, rel=1e-12, abs=1e-15), key


def test_analyze_of_a_flight_sim_log(
    logs: FlightLogs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The log's robot (dragon4) flying, as the run was made; simulate's flight_metrics; no
    spurious skips; the flight figures in the analysis report."""
    doc = _analyze(logs.sim, tmp_path / "a")
    err = capsys.readouterr().err
    assert "has them but the log does not" not in err and "forward kinematics" not in err
    analysis = doc["analysis"]
    assert isinstance(analysis, dict)
    assert analysis["robot"] == "dragon4" and analysis["base"] == "floating"
    assert [s["what"] for s in analysis["skipped"]] == ["id_check"]
    assert analysis["id_check"]["skipped"].startswith("flight log (base: floating): ")
    assert "q̈ of the joints only (no base-acceleration channel)" in err
    # the tables are those of dragon4: its skeleton and gimbal joints, its four rotors
    assert list(analysis["joints"]) == list(doc["joints"])
    assert analysis["joints"]["joint2_yaw"]["group"] == "skeleton"
    assert analysis["joints"]["gimbal1_roll"]["group"] == "vectoring"
    assert analysis["joints"]["joint2_yaw"]["limit"] == {"tau_rated": 15.0, "tau_peak": 30.0}
    assert analysis["joints"]["joint2_yaw"]["torques"]["tau"]["peak_abs"] > 0.0
    assert sorted(analysis["rotors"]) == ["thrust1", "thrust2", "thrust3", "thrust4"]
    assert analysis["rotor_totals"]["max_thrust"] > 5.0
    # forward kinematics of the measured joints from the measured base pose: the ground truth
    # up to the sensor noise on the base (2e-4 m, 2e-4 rad per axis)
    assert analysis["ee"]["source"] == "ground_truth"
    assert 1e-6 < analysis["ee"]["fk_vs_ground_truth"]["max"] < 5e-3
    metrics = doc["flight_metrics"]
    assert isinstance(metrics, dict)
    run = _run_flight_metrics(logs.sim)
    assert run["max_base_position_error_meas"] != run["max_base_position_error"]  # noisy
    _assert_same_metrics(metrics, run)
    assert {k for k, v in metrics.items() if v is not None} == {
        k for k, v in run.items() if v is not None
    }
    assert read_summary(tmp_path / "a" / "summary.json").flight_metrics is not None
    html = (tmp_path / "a" / "report.html").read_text(encoding="utf-8")
    assert '<figure id="flight-motion">' in html and '<figure id="flight-actuators">' in html
    assert 'id="fig5"' not in html


def test_analyze_of_a_flight_plan_log(
    logs: FlightLogs, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The plan's flight_metrics (its all-row residual included), and the peak thrust and torque
    ratios of the planned run, which the plan's own summary does not have."""
    doc = _analyze(logs.plan, tmp_path / "a", "--no-report")
    err = capsys.readouterr().err
    assert "has them but the log does not" not in err
    analysis = doc["analysis"]
    assert isinstance(analysis, dict)
    assert analysis["robot"] == "dragon4" and analysis["base"] == "floating"
    assert analysis["id_check"]["skipped"].endswith(
        "the plan's own residual on all rows, base rows included, is flight_metrics.max_residual"
    )
    metrics = doc["flight_metrics"]
    assert isinstance(metrics, dict)
    run = _run_flight_metrics(logs.plan)
    _assert_same_metrics(metrics, run)
    assert metrics["max_residual"] is not None and metrics["max_residual"] <= 1e-6
    log = load_log(logs.plan).log
    assert log is not None
    sk = [log.meta.joint_names.index(n) for n in log.meta.skeleton_joints]
    assert metrics["max_thrust_ratio"] == pytest.approx(
        float(np.max(log.thrust / log.meta.thrust_max)), rel=1e-15
    )
    assert metrics["max_torque_ratio"] == pytest.approx(
        float(np.max(np.abs(log.tau[:, sk]) / log.meta.torque_peak[sk])), rel=1e-15
    )
    assert metrics["max_base_position_error_meas"] is None  # a plan measures nothing


def test_flight_runs_compared(logs: FlightLogs, tmp_path: Path) -> None:
    """Several runs: comparison.json gains the base and the flight_metrics columns."""
    out = tmp_path / "a"
    assert main(["analyze", str(logs.sim), str(logs.plan), "-o", str(out), "--no-report"]) == 0
    rows = json.loads((out / "comparison.json").read_text(encoding="utf-8"))
    assert [r["base"] for r in rows] == ["floating", "floating"]
    for row, log in zip(rows, (logs.sim, logs.plan), strict=True):
        run = _run_flight_metrics(log)
        assert row["flight_metrics.max_base_position_error"] == pytest.approx(
            run["max_base_position_error"], rel=1e-12
        )
        assert row["flight_metrics.max_ee_error"] == pytest.approx(run["max_ee_error"], rel=1e-12)
    assert rows[0]["flight_metrics.max_residual"] is None
    assert rows[1]["flight_metrics.max_residual"] is not None


def test_flight_fk_is_the_runs_own_measured_ee(logs: FlightLogs) -> None:
    """The floating forward kinematics (root at the measured base pose, twist in the base
    frame) gives the run's own ee_pos_meas / ee_vel_meas, which the loop computed with the
    free-flyer model."""
    from dynarm_cli.metrics.ee import forward_kinematics
    from dynarm_cli.metrics.flight_analysis import flight_analysis
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.scenario import resolve_robot_file

    dataset = load_log(logs.sim)
    flight = flight_analysis(dataset)
    assert flight is not None and not isinstance(flight.fk_base, str)
    robot_file = resolve_robot_file("dragon4", Path.cwd())
    assert robot_file is not None
    pos, vel, notes = forward_kinematics(RobotModel.from_file(robot_file), dataset, flight.fk_base)
    log = dataset.log
    assert log is not None and log.ee_pos_meas is not None and log.ee_vel_meas is not None
    assert notes == []
    np.testing.assert_allclose(pos, log.ee_pos_meas, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel, log.ee_vel_meas, rtol=0, atol=1e-10)


def test_resampled_flight_log(logs: FlightLogs, tmp_path: Path) -> None:
    """--rate: flight_metrics are still those of the log's own steps, and so is the report; the
    FK says why it is not computed."""
    doc = _analyze(logs.sim, tmp_path / "a", "--rate", "500")
    analysis = doc["analysis"]
    assert isinstance(analysis, dict) and analysis["base"] == "floating"
    reasons = {s["what"]: s["reason"] for s in analysis["skipped"]}
    assert reasons["forward kinematics"].startswith("flight log resampled (--rate)")
    assert "id_check" in reasons
    metrics = doc["flight_metrics"]
    assert isinstance(metrics, dict)
    _assert_same_metrics(metrics, _run_flight_metrics(logs.sim))
    # the report draws the log on its own steps: the flight figures, not the arm's
    html = (tmp_path / "a" / "report.html").read_text(encoding="utf-8")
    assert '<figure id="flight-motion">' in html and 'id="fig7"' not in html


def test_flight_log_without_flight_channels(tmp_path: Path) -> None:
    """A log that says base: floating but has no flight channels: the base errors are null and
    the skip lines say why."""
    from dynarm_cli.log import McapLogWriter
    from dynarm_cli.metrics.analysis import analyze
    from dynarm_cli.pipeline.flight_sim import prepare_flight_simulation, run_flight_simulation
    from dynarm_cli.scenario import load_scenario, with_edits

    s = with_edits(load_scenario(SCENARIOS / "flight_hover.yaml"), {"task.hold_after": 0.0})
    path = tmp_path / "sim.mcap"
    with McapLogWriter(path, prepare_flight_simulation(s)) as writer:
        run_flight_simulation(s, writer.write_step)
    result = analyze(load_log(path), None)
    assert result.analysis is not None and result.analysis.base == "floating"
    reasons = {s.what: s.reason for s in result.analysis.skipped}
    assert reasons["flight_metrics base errors"].endswith("no /dynarm/flight/base_pose channels")
    assert reasons["forward kinematics"].startswith("flight log without readable base-pose")
    assert result.flight_metrics is not None
    assert result.flight_metrics.max_base_position_error is None
    assert result.flight_metrics.max_ee_error is not None


def test_log_robot_that_does_not_load(logs: FlightLogs, tmp_path: Path) -> None:
    """A dynarm log whose robot file is gone and whose robot is not built in: one stderr line,
    the analysis without a robot model."""
    from dynarm_cli.cli.log_cmds import _log_robot

    dataset = load_log(logs.plan)
    meta = dataset.log_meta
    assert meta is not None
    gone = replace(
        meta,
        robot_name="nosuchrobot",
        settings={**meta.settings, "robot_file": str(tmp_path / "gone.yaml")},
    )
    dataset.log_meta = gone
    model, why = _log_robot(dataset, None)
    assert model is None
    assert why == (
        f"robot file '{tmp_path / 'gone.yaml'}' does not exist and robot 'nosuchrobot' is not a "
        "builtin robot"
    )


def test_log_robot_failure_is_one_stderr_line(
    logs: FlightLogs,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    from dynarm_cli.report import kinematics

    def gone(_meta: object) -> Path:
        raise kinematics.SnapshotUnavailableError("robot 'x' is not a builtin robot")

    monkeypatch.setattr(kinematics, "robot_file_of", gone)
    doc = _analyze(logs.plan, tmp_path / "a", "--no-report")
    err = capsys.readouterr().err
    line = [x for x in err.splitlines() if "the log's robot" in x]
    assert line == [
        f"{logs.plan}: the log's robot: robot 'x' is not a builtin robot: analysed without a "
        "robot model (give --robot)"
    ]
    analysis = doc["analysis"]
    assert isinstance(analysis, dict) and analysis["robot"] is None
    assert doc["flight_metrics"] is not None  # the flight metrics need no robot model


def test_analyze_with_an_explicit_robot_keeps_the_logs_base(
    logs: FlightLogs, tmp_path: Path
) -> None:
    doc = _analyze(logs.plan, tmp_path / "a", "--robot", "dragon4", "--no-report")
    analysis = doc["analysis"]
    assert isinstance(analysis, dict)
    assert analysis["robot"] == "dragon4" and analysis["base"] == "floating"


def test_fixed_base_log_of_another_robot_is_analysed_with_it(tmp_path: Path) -> None:
    """Without --robot a dynarm log is analysed with its own robot, not with dynarm3."""
    scenario = yaml.safe_load((SCENARIOS / "flight_swing.yaml").read_text(encoding="utf-8"))
    start = [*scenario["task"]["start"][:2], 0.0]  # the swing's start, with the root at the origin
    scenario = {
        "name": "dragon4_fixed",
        "robot": "dragon4",
        "base": "fixed",
        "rate_hz": 100,
        "task": {
            "type": "min_jerk",
            "start": start,
            "goal": start,
            "duration": 0.1,
            "hold_after": 0.0,
        },
        "planner": scenario["planner"],
    }
    path = tmp_path / "fixed.yaml"
    path.write_text(yaml.safe_dump(scenario), encoding="utf-8")
    assert main(["plan", str(path), "-o", str(tmp_path / "p")]) == 0
    doc = _analyze(tmp_path / "p" / "plan.mcap", tmp_path / "a", "--no-report")
    analysis = doc["analysis"]
    assert isinstance(analysis, dict)
    assert analysis["robot"] == "dragon4" and analysis["base"] == "fixed"
    assert doc["flight_metrics"] is None
    assert not [s for s in analysis["skipped"] if "has them but the log does not" in s["reason"]]


def test_flight_report_numbers_are_the_metrics_of_the_log(logs: FlightLogs, tmp_path: Path) -> None:
    """The report's flight table, without its run's flight.json, reads the same numbers as
    analyze's flight_metrics (one implementation)."""
    from dynarm_cli.report.flight_data import flight_numbers

    copy = tmp_path / "sim.mcap"
    shutil.copy(logs.sim, copy)
    log = load_log(copy).log
    assert log is not None
    numbers = flight_numbers(log)
    metrics = _run_flight_metrics(logs.sim)
    assert numbers.source == "log"
    assert numbers.base_attitude_error == pytest.approx(metrics["max_base_attitude_error"])
    assert numbers.base_position_error == pytest.approx(metrics["max_base_position_error"])


# -- the one quaternion → attitude implementation ----------------------------------------------


def _random_quats(rng: np.random.Generator, n: int) -> np.ndarray:
    q = rng.normal(size=(n, 4))
    return np.asarray(q / np.linalg.norm(q, axis=1, keepdims=True), dtype=np.float64)


def test_attitude_angles_are_pinocchios_log3() -> None:
    import pinocchio as pin

    from dynarm_cli.metrics.flight import attitude_angles, relative_quaternions, rotation_vectors

    rng = np.random.default_rng(7)
    quat, target = _random_quats(rng, 50), _random_quats(rng, 50)
    angles = attitude_angles(quat, target)
    vectors = rotation_vectors(quat, target)
    for k in range(50):
        r = pin.Quaternion(*quat[k, [3, 0, 1, 2]]).toRotationMatrix()
        r_t = pin.Quaternion(*target[k, [3, 0, 1, 2]]).toRotationMatrix()
        log3 = pin.log3(r_t.T @ r)
        assert angles[k] == pytest.approx(np.linalg.norm(log3), abs=1e-12)
        np.testing.assert_allclose(vectors[k], log3, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(vectors, axis=1), angles, atol=1e-15)
    # a quaternion and its negative are one attitude
    np.testing.assert_array_equal(attitude_angles(-quat, target), angles)
    assert np.all(relative_quaternions(quat, target)[:, 3] >= 0.0)


def test_final_errors_use_the_attitude_angle() -> None:
    from dynarm_cli.metrics.flight import final_errors

    half = 0.2
    pose = np.array([1.0, 2.0, 3.0, 0.0, 0.0, np.sin(half), -np.cos(half)])
    target = np.array([1.0, 2.0, 2.0, 0.0, 0.0, 0.0, 1.0])
    out = final_errors(pose, target, np.array([0.0, 0.3, 0.4]), np.zeros(3))
    assert out == {
        "final_base_position_error": 1.0,
        "final_base_attitude_error": pytest.approx(2 * half, abs=1e-15),
        "final_ee_error": pytest.approx(0.5, abs=1e-15),
    }


def test_log_flight_metrics_of_an_empty_log(logs: FlightLogs) -> None:
    from dynarm_cli.log import LogData
    from dynarm_cli.metrics.flight import log_flight_metrics

    log = load_log(logs.plan).log
    assert log is not None
    empty = LogData.from_records(log.meta, [])
    metrics = log_flight_metrics(empty, None)
    assert all(v is None for v in metrics.to_json().values())
