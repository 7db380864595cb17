"""The simulator's true state next to the measured one (issue #12, item 8).

A noisy run logs the measured state (what the controller saw) and the true state (what only the
simulator knows); the summary's tracking errors are those of the true state, with the measured
ones side by side. Without sensor noise the two are bit-for-bit equal.
"""

from __future__ import annotations

import csv
import json
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.errors import LogFormatError
from dynarm_cli.log import read_log
from dynarm_cli.log.mcap_writer import McapLogWriter
from dynarm_cli.log.records import LogData, StepRecord
from dynarm_cli.metrics.summary import read_summary, summarize
from dynarm_cli.metrics.tracking import measured_tracking, tracking
from dynarm_cli.pipeline.build import load_robot, sim_realism
from dynarm_cli.pipeline.simulate import prepare_simulation, run_simulation
from dynarm_cli.runs.export import export_log
from dynarm_cli.scenario import Scenario, load_scenario, parse_scenario
from dynarm_cli.scenario.edit import with_edits
from tests.conftest import ROOT
from tests.test_log import copy_log

REALISM = ROOT / "scenarios" / "fig8_realism.yaml"


@cache
def _realism() -> Scenario:
    return load_scenario(REALISM)


@cache
def _noiseless() -> Scenario:
    # the Fig. 5 swing-up with lag, thrust noise and mismatch, but no sensor noise (1 s task)
    return with_edits(
        load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml"),
        {
            "sim.rotor_time_constant": 0.03,
            "sim.thrust_noise": 0.5,
            "sim.model_mismatch.mass_scale": 1.1,
            "sim.seed": 3,
        },
    )


_LOGS: dict[str, Path] = {}


def _log_of(s: Scenario, tmp_path_factory: pytest.TempPathFactory) -> Path:
    if s.name not in _LOGS:
        path = tmp_path_factory.mktemp(s.name) / "sim.mcap"
        with McapLogWriter(path, prepare_simulation(s)) as writer:
            run_simulation(s, writer.write_step)
        _LOGS[s.name] = path
    return _LOGS[s.name]


@pytest.fixture(scope="module")
def noisy(tmp_path_factory: pytest.TempPathFactory) -> LogData:
    return read_log(_log_of(_realism(), tmp_path_factory))


@pytest.fixture(scope="module")
def noiseless(tmp_path_factory: pytest.TempPathFactory) -> LogData:
    return read_log(_log_of(_noiseless(), tmp_path_factory))


def _fk(s: Scenario, q: np.ndarray) -> np.ndarray:
    """End-effector positions [m] of joint states ``q`` (N, Nq), by Pinocchio directly."""
    robot = load_robot(s)
    model = robot.model
    data = model.createData()
    out = np.empty((q.shape[0], 3))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        out[k] = data.oMf[robot.ee_frame_id].translation
    return out


def test_true_error_is_the_fk_of_the_true_state(noisy: LogData) -> None:
    """The summary's error is the FK of the logged true q against the target, recomputed here."""
    s = _realism()
    assert noisy.q_true is not None and noisy.q_meas is not None
    err_true = np.linalg.norm(_fk(s, noisy.q_true) - noisy.ee_pos_target, axis=1)
    err_meas = np.linalg.norm(_fk(s, noisy.q_meas) - noisy.ee_pos_target, axis=1)
    summary = summarize(noisy)
    true, meas = summary.tracking, summary.tracking_measured
    assert true is not None and meas is not None
    assert true.state == "true" and meas.state == "measured"
    assert true.ee_pos_error_max == pytest.approx(float(err_true.max()), rel=0, abs=1e-12)
    assert true.ee_pos_error_rms == pytest.approx(
        float(np.sqrt(np.mean(err_true**2))), rel=0, abs=1e-12
    )
    assert meas.ee_pos_error_max == pytest.approx(float(err_meas.max()), rel=0, abs=1e-12)
    # the logged true end effector is the FK of the true state
    np.testing.assert_allclose(noisy.ee_pos, _fk(s, noisy.q_true), rtol=0, atol=1e-12)
    # noise: the two differ, and the measured state is what the controller used
    assert true.ee_pos_error_max != meas.ee_pos_error_max
    np.testing.assert_array_equal(noisy.q, noisy.q_meas)
    sk = [noisy.meta.joint_names.index(j) for j in noisy.meta.skeleton_joints]
    q_err = np.abs(noisy.q_true - noisy.q_des)[:, sk].max()
    assert true.skeleton_q_error_max == float(q_err)
    for j, name in enumerate(noisy.meta.joint_names):
        assert summary.joints[name].max_abs_q_error == float(
            np.abs(noisy.q_true[:, j] - noisy.q_des[:, j]).max()
        )


def test_realism_settings_are_in_the_metadata(noisy: LogData, noiseless: LogData) -> None:
    assert noisy.meta.sim_realism == {
        "mass_scale": 1.1,
        "inertia_scale": 1.0,
        "sensor_noise_q": 0.001,
        "sensor_noise_qd": 0.01,
        "thrust_noise": 0.5,
        "rotor_time_constant": 0.03,
        "step_hz": 1000.0,
        "seed": 0,
    }
    assert noiseless.meta.sim_realism["seed"] == 3
    assert isinstance(noiseless.meta.sim_realism["seed"], int)


def test_without_sensor_noise_true_equals_measured(noiseless: LogData) -> None:
    log = noiseless
    assert log.q_true is not None and log.qd_true is not None
    assert log.ee_pos_meas is not None and log.ee_vel_meas is not None
    np.testing.assert_array_equal(log.q_true, log.q_meas)
    np.testing.assert_array_equal(log.qd_true, log.qd_meas)
    np.testing.assert_array_equal(log.ee_pos_meas, log.ee_pos)
    np.testing.assert_array_equal(log.ee_vel_meas, log.ee_vel)
    true, meas = tracking(log), measured_tracking(log)
    assert true is not None and meas is not None
    assert true.to_json() == {**meas.to_json(), "state": "true"}


def test_the_new_channels_round_trip(tmp_path: Path) -> None:
    """Records with a true state different from the measured one read back bit-exact."""
    s = _realism()
    records: list[StepRecord] = []

    class EnoughError(Exception):
        pass

    def sink(rec: StepRecord) -> None:
        records.append(rec)
        if len(records) == 40:
            raise EnoughError

    with pytest.raises(EnoughError):
        run_simulation(s, sink)
    path = tmp_path / "short.mcap"
    with McapLogWriter(path, prepare_simulation(s)) as writer:
        for rec in records:
            writer.write_step(rec)
    log = read_log(path)
    for name in ("q_meas", "qd_meas", "q_true", "qd_true", "ee_pos_meas", "ee_vel_meas"):
        np.testing.assert_array_equal(
            getattr(log, name), np.array([getattr(r, name) for r in records]), err_msg=name
        )
    assert not np.array_equal(log.q_true, log.q_meas)
    topics = {c.topic for c in _channels(path)}
    assert {"/dynarm/joints_true", "/dynarm/ee/pos_meas", "/dynarm/ee/vel_meas"} <= topics


def _channels(path: Path) -> list[Any]:
    from mcap.reader import make_reader

    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None
    return list(summary.channels.values())


def test_csv_has_the_true_state(noisy: LogData, tmp_path: Path) -> None:
    out = export_log(noisy, tmp_path / "sim.csv", "csv")
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    j = noisy.meta.joint_names
    assert noisy.q_true is not None and noisy.qd_true is not None
    for name in ("q_true", "qd_true", "q_meas", "qd_meas"):
        assert [f"{name}.{n}" for n in j] == [c for c in header if c.startswith(f"{name}.")]
    col = header.index(f"q_true.{j[1]}")
    assert [float(r[col]) for r in rows[1:]] == noisy.q_true[:, 1].tolist()
    col = header.index(f"qd_true.{j[0]}")
    assert [float(r[col]) for r in rows[1:]] == noisy.qd_true[:, 0].tolist()


def _old_log(noisy: LogData, tmp_path: Path) -> Path:
    """A log as dynarm wrote it before the true state had a channel: no joints_true, no
    ee/*_meas, no ``sim_realism``; joint_states held the simulator's state."""
    meta = noisy.meta
    path = tmp_path / "new.mcap"
    with McapLogWriter(path, meta) as writer:
        for k in range(noisy.n_steps):
            vec = {
                name: getattr(noisy, name)[k]
                for name in (
                    "q",
                    "qd",
                    "qdd",
                    "q_des",
                    "qd_des",
                    "tau",
                    "tau_by_thrust",
                    "rnea",
                    "thrust",
                    "ee_pos",
                    "ee_vel",
                    "ee_pos_target",
                    "ee_vel_target",
                    "ee_acc_target",
                    "tau_cmd",
                    "thrust_cmd",
                    "tau_applied",
                    "thrust_applied",
                )
            }
            assert noisy.q_true is not None and noisy.qd_true is not None
            writer.write_step(
                StepRecord(
                    t=float(noisy.t[k]),
                    status=noisy.status[k],
                    solve_time=float(noisy.solve_time[k]),
                    residual=float(noisy.residual[k]),
                    active_limits=noisy.active_limits[k],
                    flagged=bool(noisy.flagged[k]),
                    q_meas=noisy.q_true[k],
                    qd_meas=noisy.qd_true[k],
                    **vec,
                )
            )
    return copy_log(
        path,
        tmp_path / "old.mcap",
        metadata=lambda d: {k: v for k, v in d.items() if k != "sim_realism"},
    )


def test_an_old_log_falls_back_to_the_measured_state_and_says_so(
    noisy: LogData, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = _old_log(noisy, tmp_path)
    old = read_log(path)
    assert old.q_true is None and old.ee_pos_meas is None and old.meta.sim_realism == {}
    summary = summarize(old)
    assert summary.tracking is not None and summary.tracking.state == "measured"
    assert summary.tracking_measured is None
    # it read the joint state the old log had (there: the simulator's)
    new = summarize(noisy).tracking
    assert new is not None
    assert summary.tracking.ee_pos_error_max == new.ee_pos_error_max
    assert summary.tracking.skeleton_q_error_max == new.skeleton_q_error_max
    # the console line says which state the error is of
    from dynarm_cli.cli.run_cmds import _print_sim_summary

    _print_sim_summary(summary, path, tmp_path / "summary.json")
    out = " ".join(capsys.readouterr().out.split())
    assert "(measured: the log has no true state)" in out


@pytest.mark.parametrize(
    ("value", "match"),
    [
        ('["mass_scale"]', r"bad 'sim_realism': not a JSON object"),
        ('{"mass_scale": "1.1"}', r"bad 'sim_realism': mass_scale: '1\.1' is not a number"),
        ('{"seed": true}', r"bad 'sim_realism': seed: True is not a number"),
        ("{", r"bad 'sim_realism'"),
    ],
)
def test_a_bad_realism_record_is_refused(
    noiseless: LogData, tmp_path: Path, value: str, match: str
) -> None:
    assert noiseless.path is not None
    bad = copy_log(
        Path(noiseless.path), tmp_path / "bad.mcap", metadata=lambda d: {**d, "sim_realism": value}
    )
    with pytest.raises(LogFormatError, match=match):
        read_log(bad)


def test_the_log_replays_from_its_own_record(noiseless: LogData) -> None:
    """The attached scenario and ``sim_realism`` agree, and re-running the attached scenario
    gives the logged true state bit for bit (seeded noise, lag and mismatch)."""
    from dynarm_cli.config.yaml_io import parse_yaml
    from dynarm_cli.errors import ScenarioError

    meta = noiseless.meta
    data = parse_yaml(meta.scenario_yaml, "scenario.yaml", error=ScenarioError)
    replay = parse_scenario(data, "scenario.yaml", ROOT / "scenarios")
    assert sim_realism(replay) == meta.sim_realism
    records: list[StepRecord] = []
    run_simulation(replay, records.append)
    np.testing.assert_array_equal(np.array([r.q_true for r in records]), noiseless.q_true)
    np.testing.assert_array_equal(np.array([r.qd_true for r in records]), noiseless.qd_true)


def test_simulate_prints_true_and_measured_side_by_side(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """The realism run of item 8: `dynarm simulate scenarios/fig8_realism.yaml`."""
    assert main(["simulate", str(REALISM), "-o", str(tmp_path)]) == 0
    out = " ".join(capsys.readouterr().out.split())
    summary = read_summary(tmp_path / "summary.json")
    true, meas = summary.tracking, summary.tracking_measured
    assert true is not None and meas is not None
    assert (
        f"ee error max {1e3 * true.ee_pos_error_max:.2f} mm"  # type: ignore[operator]
        f", RMS {1e3 * true.ee_pos_error_rms:.2f} mm (true state; "  # type: ignore[operator]
        f"measured state: max {1e3 * meas.ee_pos_error_max:.2f} mm"  # type: ignore[operator]
    ) in out
    data = json.loads((tmp_path / "summary.json").read_text())
    assert data["tracking"]["state"] == "true"
    assert data["tracking_measured"]["state"] == "measured"
    # the realism: the measured error is larger than the true one on this seed
    assert meas.ee_pos_error_max > true.ee_pos_error_max  # type: ignore[operator]


def test_a_summary_written_before_still_reads(noiseless: LogData, tmp_path: Path) -> None:
    """Sweeps resume from summary.json files without ``tracking.state``/``tracking_measured``
    (their errors were of the simulator's state: ``true``)."""
    data = summarize(noiseless).to_json()
    del data["tracking_measured"], data["tracking"]["state"]
    (tmp_path / "summary.json").write_text(json.dumps(data))
    old = read_summary(tmp_path / "summary.json")
    assert old.tracking is not None and old.tracking.state == "true"
    assert old.tracking_measured is None


def test_fig9_and_the_snapshots_show_the_true_state(noisy: LogData) -> None:
    """Fig. 9's joint velocities and the robot snapshots are of the simulator's true state."""
    from matplotlib.figure import Figure

    from dynarm_cli.report import plan_report
    from dynarm_cli.report.figures import sample_index
    from dynarm_cli.report.figures.context import DrawContext
    from dynarm_cli.report.figures.tracking import draw_fig9
    from dynarm_cli.report.kinematics import robot_snapshots

    assert noisy.qd_true is not None and noisy.q_true is not None
    planned, _ = plan_report([noisy])
    fig9 = next(p for p in planned if p.spec.key == "fig9")
    figure = Figure()
    draw_fig9(figure, fig9, DrawContext(skipped=[]))
    [ax] = [a for a in figure.axes if a.get_title(loc="left") == "(c) joint velocity"]
    idx = sample_index(noisy.n_steps)
    # the data lines (the dashed ones are the speed limits)
    drawn = [
        np.asarray(line.get_ydata()) for line in ax.get_lines() if line.get_linestyle() != "--"
    ]
    true = noisy.qd_true[idx]
    assert drawn and all(
        any(np.array_equal(d, true[:, j]) for j in range(true.shape[1])) for d in drawn
    )
    assert not any(
        np.array_equal(d, noisy.qd[idx][:, j]) for d in drawn for j in range(noisy.meta.nq)
    )
    first = robot_snapshots(noisy, count=2)[0]
    end = _fk(_realism(), noisy.q_true[:1])[0]
    assert np.allclose(first.ee, end, rtol=0, atol=1e-12)


def test_the_report_metrics_cell_adds_the_measured_error(
    noisy: LogData, noiseless: LogData
) -> None:
    from dynarm_cli.report.select import describe_logs
    from dynarm_cli.report.tables import METRIC_COLUMNS, metrics_rows

    header = [h for h, _ in METRIC_COLUMNS]
    rows = [
        dict(zip(header, r, strict=True)) for r in metrics_rows(describe_logs([noisy, noiseless]))
    ]
    true, meas = summarize(noisy).tracking, summarize(noisy).tracking_measured
    assert true is not None and meas is not None
    assert true.ee_pos_error_max is not None and meas.ee_pos_error_max is not None
    assert rows[0]["ee err max [mm]"] == (
        f"{1e3 * true.ee_pos_error_max:.2f} (meas. {1e3 * meas.ee_pos_error_max:.2f})"
    )
    assert "meas." not in rows[1]["ee err max [mm]"]  # no sensor noise: one number
