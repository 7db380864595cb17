"""The flight figures and the flight table of the report (issue 15, "Log, export, report"), and
the flight runs of the paper suite. The DART runs are ≤ 1.5 s simulated (the shipped swing, a
0.3 s hover); the plan runs at 200 Hz."""

from __future__ import annotations

import json
import re
import shutil
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.log import LogData
from dynarm_cli.report import ReportError, build_report, plan_report
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.runs.sources.dynarm import load_log
from dynarm_cli.scenario import Scenario, load_scenario, with_edits

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


@dataclass(frozen=True)
class FlightRuns:
    """Files of a short swing (whole body, multirotor baseline, plan) and a short hover."""

    swing: Path
    baseline: Path
    plan: Path
    hover: Path

    @property
    def logs(self) -> list[Path]:
        return [self.swing, self.baseline, self.plan, self.hover]


def _swing(**edits: object) -> Scenario:
    """The shipped aerial swing (1.5 s): the must-show task, so the table's verdicts are real."""
    s = load_scenario(SCENARIOS / "flight_swing.yaml")
    return with_edits(s, edits) if edits else s


@pytest.fixture(scope="module")
def flight(tmp_path_factory: pytest.TempPathFactory) -> FlightRuns:
    from dynarm_cli.pipeline.runs import plan_to_files, simulate_to_files

    root = tmp_path_factory.mktemp("flight")
    hover = with_edits(load_scenario(SCENARIOS / "flight_hover.yaml"), {"task.hold_after": 0.2})
    return FlightRuns(
        swing=simulate_to_files(_swing(), root / "swing").log,
        baseline=simulate_to_files(_swing(**{"flight.controller": "multirotor"}), root / "mr").log,
        plan=plan_to_files(_swing(rate_hz=200.0), root / "plan").log,
        hover=simulate_to_files(hover, root / "hover").log,
    )


def _runs(paths: list[Path]) -> list[Dataset]:
    return [load_log(p) for p in paths]


def _pdf_pages(path: Path) -> int:
    return len(re.findall(rb"/Type\s*/Page[^s]", path.read_bytes()))


def test_report_of_a_flight_sim_log_draws_the_flight_figures(
    flight: FlightRuns, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "r"
    assert main(["report", str(flight.swing), "-o", str(out)]) == 0
    assert "report.pdf" in capsys.readouterr().out
    html = (out / "report.html").read_text(encoding="utf-8")
    for key in ("flight-motion", "flight-actuators"):
        assert f'<figure id="{key}">' in html
    assert "Fig. F1: Flight in simulation, base and end effector" in html
    assert "Fig. F2: Flight in simulation, thrust vectors, gimbals and joint torques" in html
    assert 'id="fig5"' not in html and 'id="fig7"' not in html  # no fixed-base figures
    assert '<section id="flight"><h3>Flight: the must-show numbers (issue 15)</h3>' in html
    # cover, Tables II / III / flight, the two figures
    assert _pdf_pages(out / "report.pdf") == 4


def test_report_of_a_flight_plan_log(flight: FlightRuns, tmp_path: Path) -> None:
    result = build_report(_runs([flight.plan]), tmp_path)
    assert result.figures == ("flight-motion", "flight-actuators") and result.skipped == ()
    html = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert "Planned flight, base and end effector: #1 flight_swing (plan, case C)" in html


def test_whole_body_and_baseline_side_by_side(flight: FlightRuns) -> None:
    """Given the baseline first, the comparison still shows the whole body first; the baseline
    gets no figures of its own."""
    logs = [load_log(p).log for p in (flight.baseline, flight.swing)]
    planned, skipped = plan_report(logs)
    assert skipped == []
    assert [(p.spec.key, p.spec.number) for p in planned] == [
        ("flight-motion", "Fig. F1"),
        ("flight-actuators", "Fig. F2"),
        ("flight-compare", "Fig. F3"),
    ]
    compare = planned[2]
    assert [i.index for i in compare.logs] == [2, 1]
    assert "(whole_body vs multirotor)" in compare.spec.title
    assert planned[0].logs[0].index == 2  # the whole-body run's own figures


def test_flight_section_of_the_suites_report(flight: FlightRuns, tmp_path: Path) -> None:
    """The four flight runs of the paper suite: 7 flight figures and the flight table."""
    result = build_report(_runs(flight.logs), tmp_path)
    assert result.figures == (
        "flight-motion",
        "flight-actuators",
        "flight-motion-2",
        "flight-actuators-2",
        "flight-compare",
        "flight-motion-3",
        "flight-actuators-3",
    )
    assert result.skipped == ()
    assert _pdf_pages(tmp_path / "report.pdf") == 2 + len(result.figures)
    html = (tmp_path / "report.html").read_text(encoding="utf-8")
    assert html.count('<figure id="flight-') == 7
    assert '<a href="#flight">Flight: the must-show numbers (issue 15)</a>' in html


def _cell(value: float, fmt: str, scale: float = 1.0) -> str:
    return format(value * scale, fmt)


def test_flight_table_numbers_equal_flight_json(flight: FlightRuns) -> None:
    from dynarm_cli.report.flight_tables import flight_rows
    from dynarm_cli.report.select import describe_logs

    logs = [load_log(p).log for p in flight.logs]
    rows = flight_rows(describe_logs(logs))
    assert [r[0][:4] for r in rows] == [
        ("#1", "flight_swing", "sim, whole_body", "min_jerk"),
        ("#2", "flight_swing", "sim, multirotor", "min_jerk"),
        ("#3", "flight_swing", "plan", "min_jerk"),
        ("#4", "flight_hover", "sim, whole_body", "hover"),
    ]
    for path, (cells, numbers) in zip(flight.logs, rows, strict=True):
        doc = json.loads(path.with_name("flight.json").read_text())
        assert numbers.source == "flight.json"
        assert numbers.base_position_error == doc["max_base_position_error"]
        assert numbers.base_attitude_error == doc["max_base_attitude_error"]
        assert numbers.ee_error == doc["max_ee_error"]
        assert cells[5] == _cell(doc["max_base_position_error"], ".3g", 1e3)
        assert cells[6] == _cell(doc["max_base_attitude_error"], ".3g", 180.0 / np.pi)
        assert cells[7] == _cell(doc["max_ee_error"], ".3g", 1e3)
        if "max_thrust_ratio" in doc:  # a simulation
            assert numbers.thrust_ratio == doc["max_thrust_ratio"]
            assert numbers.torque_ratio == doc["max_torque_ratio"]
            assert cells[8] == _cell(doc["max_thrust_ratio"], ".3f")
            assert cells[9] == _cell(doc["max_torque_ratio"], ".3f")
            assert cells[10] == "–"
        else:
            assert numbers.residual == doc["max_residual"]
            assert cells[10] == _cell(doc["max_residual"], ".2g")
    # the baseline misses the end effector on the same task, the whole body does not
    assert rows[0][0][-1] == "met"
    assert rows[1][0][-1].startswith("missed: ee ") and "> 10 mm" in rows[1][0][-1]
    assert rows[3][0][-1] == "met"


def test_numbers_computed_from_a_log_without_its_flight_json(
    flight: FlightRuns, tmp_path: Path
) -> None:
    """A log copied away from its flight.json: the same numbers from its channels."""
    from dynarm_cli.report.flight_data import flight_numbers

    for path in (flight.swing, flight.plan):
        copy = tmp_path / path.parent.name / path.name
        copy.parent.mkdir()
        shutil.copy(path, copy)
        doc = json.loads(path.with_name("flight.json").read_text())
        numbers = flight_numbers(load_log(copy).log)
        assert numbers.source == "log"
        for field, key in (
            ("base_position_error", "max_base_position_error"),
            ("base_attitude_error", "max_base_attitude_error"),
            ("ee_error", "max_ee_error"),
            ("thrust_ratio", "max_thrust_ratio"),
            ("torque_ratio", "max_torque_ratio"),
            ("residual", "max_residual"),
        ):
            if key in doc:
                assert getattr(numbers, field) == pytest.approx(doc[key], rel=1e-12, abs=1e-15)


def test_flight_json_of_other_steps_is_not_used(flight: FlightRuns, tmp_path: Path) -> None:
    from dynarm_cli.report.flight_data import flight_numbers

    copy = tmp_path / "sim.mcap"
    shutil.copy(flight.swing, copy)
    doc = json.loads(flight.swing.with_name("flight.json").read_text())
    (tmp_path / "flight.json").write_text(json.dumps({**doc, "steps": 3, "max_ee_error": 9.0}))
    numbers = flight_numbers(load_log(copy).log)
    assert numbers.source == "log" and numbers.ee_error == pytest.approx(doc["max_ee_error"])


def test_fast_flight_reader_equals_the_rosbags_decoder(flight: FlightRuns) -> None:
    from dynarm_cli.log.flight_channels import read_flight_series
    from dynarm_cli.log.flight_read import read_flight_arrays

    for path in (flight.swing, flight.plan):
        rotors = load_log(path).log.meta.rotor_names
        fast, slow = read_flight_arrays(path, rotors), read_flight_series(path, rotors)
        assert sorted(fast.fields) == sorted(slow.fields)
        for name, values in slow.fields.items():
            np.testing.assert_array_equal(fast[name], values)
        np.testing.assert_array_equal(fast.t, slow.t)
    plan_fields = read_flight_arrays(flight.plan, rotors).fields
    assert "base_pose_meas" not in plan_fields


def test_bulk_decode_refuses_varying_layouts() -> None:
    from dynarm_cli.log.flight_read import _bulk

    a = bytes(12) + b"\x05\x00\x00\x00world\x00\x00\x00" + np.arange(3.0).tobytes()
    assert _bulk([a, a], 3) is not None
    assert _bulk([a, a + b"\x00" * 8], 3) is None  # another length
    b = a[:16] + b"W" + a[17:]
    assert _bulk([a, b], 3) is None  # another frame id
    assert _bulk([a[:20]], 3) is None  # shorter than the values


def test_gimbal_commands_are_the_gimbal_joints_q_des(flight: FlightRuns) -> None:
    """The gimbal figure's commands: /dynarm/joints_target's gimbal q_des (docs/log-format.md)."""
    from dynarm_cli.report.flight_data import gimbal_columns

    log = load_log(flight.swing).log
    cols = gimbal_columns(log)
    names = log.meta.joint_names
    assert [[names[j] for j in c] for c in cols] == [
        [f"gimbal{i}_roll", f"gimbal{i}_pitch"] for i in range(1, 5)
    ]
    gimbals = [j for c in cols for j in c]
    lag = np.abs(log.q_true[:, gimbals] - log.q_des[:, gimbals])
    assert 1e-4 < float(np.max(lag)) < 0.3  # the servos lag their commands, and follow them


def test_rotation_vectors() -> None:
    from dynarm_cli.report.flight_data import rotation_vectors

    angle = 0.3
    q = np.array([[0.0, np.sin(angle / 2), 0.0, np.cos(angle / 2)], [0.0, 0.0, 0.0, 1.0]])
    ident = np.tile([0.0, 0.0, 0.0, 1.0], (2, 1))
    np.testing.assert_allclose(rotation_vectors(q, ident), [[0.0, angle, 0.0], [0, 0, 0]])
    np.testing.assert_allclose(rotation_vectors(-q, ident), [[0.0, angle, 0.0], [0, 0, 0]])
    # against a target: the error of the target itself is zero
    np.testing.assert_allclose(rotation_vectors(q, q), np.zeros((2, 3)), atol=1e-15)


def test_flight_log_without_its_file_cannot_be_drawn(flight: FlightRuns, tmp_path: Path) -> None:
    from dynarm_cli.report.flight_data import FlightDataError, flight_view

    log = load_log(flight.swing).log
    memory = LogData(**{**log.__dict__, "path": None})
    with pytest.raises(FlightDataError, match="not read from a file"):
        flight_view(memory)
    from dynarm_cli.runs.sources.dynarm import dataset_from_log

    with pytest.raises(ReportError, match=r"flight-motion: the log was not read from a file"):
        build_report([dataset_from_log(memory)], tmp_path)


def test_flight_log_whose_file_is_gone(flight: FlightRuns, tmp_path: Path) -> None:
    from dynarm_cli.report.flight_data import FlightDataError, flight_view

    copy = tmp_path / "sim.mcap"
    shutil.copy(flight.swing, copy)
    log = load_log(copy).log
    copy.unlink()
    with pytest.raises(FlightDataError, match=r"sim\.mcap: No such file"):
        flight_view(log)


def test_flight_log_without_flight_channels(flight: FlightRuns, tmp_path: Path) -> None:
    """A log that says base: floating but has no flight channels (not written by dynarm's flight
    runs): its figures are skipped, with the reason."""
    from dynarm_cli.log import McapLogWriter
    from dynarm_cli.pipeline.flight_sim import prepare_flight_simulation, run_flight_simulation
    from dynarm_cli.report.flight_data import FlightDataError, flight_view

    s = with_edits(load_scenario(SCENARIOS / "flight_hover.yaml"), {"task.hold_after": 0.0})
    path = tmp_path / "sim.mcap"
    with McapLogWriter(path, prepare_flight_simulation(s)) as writer:
        run_flight_simulation(s, writer.write_step)
    bare = load_log(path).log
    with pytest.raises(FlightDataError, match=r"no /dynarm/flight/base_pose channels"):
        flight_view(bare)
    with pytest.raises(ReportError, match=r"flight-motion: log .*no /dynarm/flight/base_pose"):
        build_report([load_log(path)], tmp_path / "r", formats=("html",))


def test_flight_channels_shorter_than_the_log(
    flight: FlightRuns, monkeypatch: pytest.MonkeyPatch
) -> None:
    from dynarm_cli.log.flight_channels import FlightSeries
    from dynarm_cli.report import flight_data

    log = load_log(flight.hover).log
    full = flight_data._series(log)
    short = FlightSeries(full.t[:5], {k: v[:5] for k, v in full.fields.items()})
    monkeypatch.setattr(flight_data, "_series", lambda _log: short)
    with pytest.raises(flight_data.FlightDataError, match=r"hold 5 steps, the log \d+"):
        flight_data.flight_view(log)


def test_paper_suite_has_the_flight_runs() -> None:
    from dynarm_cli.pipeline.suite import load_suite
    from dynarm_cli.resources import paper_suite_file

    _, runs = load_suite(paper_suite_file())
    flight = [
        (r.scenario.name, r.mode, r.scenario.flight.controller, r.folder)
        for r in runs
        if r.scenario.base == "floating"
    ]
    assert flight == [
        ("flight_swing", "simulate", "whole_body", "11_flight_swing_simulate"),
        ("flight_swing", "simulate", "multirotor", "12_flight_swing_simulate_multirotor"),
        ("flight_swing", "plan", "whole_body", "13_flight_swing_plan"),
        ("flight_hover", "simulate", "whole_body", "14_flight_hover_simulate_2s"),
    ]
    for r in runs:
        if r.scenario.base == "floating":
            task = r.scenario.task
            assert task.duration + task.hold_after <= 2.0 + 1e-12  # short: the 10 s budget
    assert len(runs) == 15  # the 11 fixed-base runs of Figs. 5-9 stay


def test_dynarm_run_of_a_flight_scenario(tmp_path: Path) -> None:
    """``dynarm run SCENARIO`` plans and simulates a flight scenario and reports both."""
    text = (SCENARIOS / "flight_swing.yaml").read_text()
    text = text.replace("duration: 1.2", "duration: 0.3").replace(
        "hold_after: 0.3", "hold_after: 0.0"
    )
    scen = tmp_path / "swing.yaml"
    scen.write_text(text)
    out = tmp_path / "out"
    assert main(["run", str(scen), "-o", str(out)]) == 0
    html = (out / "report.html").read_text(encoding="utf-8")
    for key in ("flight-motion", "flight-actuators", "flight-motion-2", "flight-actuators-2"):
        assert f'<figure id="{key}">' in html
    assert "Planned flight" in html and "Flight in simulation" in html
    table = html[html.index('<section id="flight">') :]
    table = table[: table.index("</section>")]
    assert table.count("<tr><td>#") == 2  # the plan and the simulation


def test_suite_pool_starts_the_flight_runs_first(tmp_path: Path) -> None:
    """The slow flight runs start first (the results keep the suite order); a scenario without
    ``base`` flies when its robot file's base is floating."""
    from dynarm_cli.pipeline.suite import load_suite, submission_order
    from dynarm_cli.resources import paper_suite_file

    _, runs = load_suite(paper_suite_file())
    assert submission_order(runs) == [11, 12, 13, 14, *range(11)]
    text = (SCENARIOS / "flight_hover.yaml").read_text().replace("base: floating\n", "")
    (tmp_path / "hover.yaml").write_text(text)
    fig5 = SCENARIOS / "fig5_case_C.yaml"
    suite = tmp_path / "s.yaml"
    suite.write_text(
        f"name: s\nruns:\n  - {{scenario: {fig5}, mode: plan}}\n"
        "  - {scenario: hover.yaml, mode: plan}\n"
    )
    _, runs = load_suite(suite)
    assert runs[1].scenario.base is None
    assert submission_order(runs) == [1, 0]
