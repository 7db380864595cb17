"""Tests of the log summary on a hand-made log with known peaks, saturations and timings."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pytest

from dynarm_cli.log import LogData, LogMeta, McapLogWriter, StepRecord, read_log
from dynarm_cli.metrics import LIMIT_TOL, RunSummary, read_summary, summarize, write_summary
from dynarm_cli.metrics.limits import JointLimitSet, SaturationCount
from dynarm_cli.metrics.log_view import log_view
from dynarm_cli.runs.sources.dynarm import dataset_from_log, load_log

INF = math.inf


def hand_meta() -> LogMeta:
    """2 joints (j1 skeleton, j2 vectoring), 2 rotors; r2 has no upper thrust limit."""
    return LogMeta(
        kind="plan",
        robot_name="hand",
        joint_names=("j1", "j2"),
        skeleton_joints=("j1",),
        vectoring_joints=("j2",),
        rotor_names=("r1", "r2"),
        torque_min=np.array([-20.0, -2.0]),
        torque_max=np.array([20.0, 2.0]),
        torque_rated=np.array([20.0, 2.0]),
        torque_peak=np.array([60.0, 6.0]),
        velocity_max=np.array([3.0, 5.0]),
        thrust_min=np.array([0.0, 0.0]),
        thrust_max=np.array([38.0, INF]),
        rate_hz=1000.0,
        scenario_name="hand",
        scenario_yaml="name: hand\n",
        scenario_hash="sha256:x",
        settings={"torque_limits": "rated"},
    )


def hand_records() -> list[StepRecord]:
    """Five steps whose peaks and limit hits are known by construction."""
    tau = [[5.0, 0.0], [-20.0, 1.0], [20.0 - 0.5 * LIMIT_TOL, -1.0], [19.99, 2.0], [-25.0, 0.5]]
    tau_by_thrust = [[0.0, 0.0], [-30.0, 0.0], [10.0, 0.0], [40.0, 0.0], [0.0, 0.0]]
    qd = [[0.0, 0.0], [1.0, -0.5], [-3.5, 0.0], [2.0, 0.0], [0.0, 0.1]]
    thrust = [[0.0, 1e-7], [10.0, 2.0], [38.0, 3.0], [38.0, 4.0], [5.0, 5.0]]
    residual = [1e-12, 3e-9, 0.0, 1e-10, 2e-12]
    solve_us = [10.0, 20.0, 30.0, 40.0, 100.0]
    status = ["optimal", "least_violation", "optimal", "least_violation", "unconstrained"]
    flagged = [False, True, False, True, False]
    ee_vel = [[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 0.0, 0.0]]
    ee_err = [[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.0, 0.0, 0.0], [0.03, 0.04, 0.0], [0.0, 0.0, 0.0]]
    records = []
    for k in range(5):
        target = np.array([1.5, 0.0, 0.15]) + 0.01 * k
        records.append(
            StepRecord(
                t=k / 1000.0,
                q=np.array([0.1 * k, -0.1 * k]),
                qd=np.array(qd[k]),
                qdd=np.zeros(2),
                q_des=np.zeros(2),
                qd_des=np.zeros(2),
                tau=np.array(tau[k]),
                tau_by_thrust=np.array(tau_by_thrust[k]),
                rnea=np.array(tau[k]) + np.array(tau_by_thrust[k]),
                thrust=np.array(thrust[k]),
                ee_pos=target + np.array(ee_err[k]),
                ee_vel=np.array(ee_vel[k]),
                ee_pos_target=target,
                ee_vel_target=np.zeros(3),
                ee_acc_target=np.zeros(3),
                status=status[k],
                solve_time=solve_us[k] * 1e-6,
                residual=residual[k],
                active_limits=(),
                flagged=flagged[k],
            )
        )
    return records


@pytest.fixture
def hand_log() -> LogData:
    return LogData.from_records(hand_meta(), hand_records())


def test_joint_peaks_and_limits(hand_log: LogData) -> None:
    s = summarize(hand_log)
    j1 = s.joints["j1"]
    assert j1.group == "skeleton"
    assert j1.peak_abs_tau == 25.0
    assert j1.t_peak_abs_tau == 0.004
    assert j1.peak_abs_tau_by_thrust == 40.0
    assert j1.peak_abs_qd == 3.5
    assert j1.limit == JointLimitSet(
        tau_min=-20.0, tau_max=20.0, tau_rated=20.0, tau_peak=60.0, velocity_max=3.0
    )
    assert j1.ratio_to_rated == 1.25
    assert j1.ratio_to_peak == pytest.approx(25.0 / 60.0, abs=0, rel=1e-15)
    # -20 (at min), 20 - 5e-7 (within tolerance of max), -25 (over min); 19.99 is not
    assert j1.steps_at_limit == 3
    assert j1.steps_at_max == 1
    assert j1.steps_at_min == 2
    assert j1.steps_over_rated == 1
    assert j1.steps_over_peak == 0
    assert j1.steps_over_velocity_max == 1
    j2 = s.joints["j2"]
    assert j2.group == "vectoring"
    assert j2.peak_abs_tau == 2.0
    assert j2.peak_abs_tau_by_thrust == 0.0
    assert j2.ratio_to_rated == 1.0
    assert j2.steps_at_limit == 1
    assert (j2.steps_at_max, j2.steps_at_min) == (1, 0)
    assert j2.steps_over_rated == 0


def test_rotor_range_and_saturation(hand_log: LogData) -> None:
    s = summarize(hand_log)
    r1 = s.rotors["r1"]
    assert (r1.max_thrust, r1.min_thrust) == (38.0, 0.0)
    assert r1.t_max_thrust == 0.002
    assert (r1.steps_at_max, r1.steps_at_min) == (2, 1)
    assert (r1.limit.thrust_min, r1.limit.thrust_max) == (0.0, 38.0)
    r2 = s.rotors["r2"]
    assert (r2.max_thrust, r2.min_thrust) == (5.0, 1e-7)
    assert (r2.steps_at_max, r2.steps_at_min) == (0, 1)
    assert r2.limit.thrust_max is None  # unbounded -> null, not Infinity


def test_totals(hand_log: LogData) -> None:
    totals = summarize(hand_log).totals
    assert totals.steps == 5
    assert totals.duration == 0.004
    assert totals.max_residual == 3e-9
    st = totals.solve_time_us
    assert st.median == pytest.approx(30.0, rel=1e-12)
    assert st.p95 == pytest.approx(88.0, rel=1e-12)  # 40 + 0.8 * (100 - 40)
    assert st.max == pytest.approx(100.0, rel=1e-12)
    assert totals.flagged_steps == 2
    assert totals.first_flagged_t == 0.001
    assert totals.status_counts == {"least_violation": 2, "optimal": 2, "unconstrained": 1}
    assert totals.peak_ee_speed == 5.0
    assert totals.max_ee_pos_error == pytest.approx(0.1, rel=1e-12)
    assert totals.peak_abs_tau == 25.0
    assert totals.max_thrust == 38.0


def test_run_identification(hand_log: LogData) -> None:
    s = summarize(hand_log)
    assert s.robot_name == "hand"
    assert s.kind == "plan"
    assert s.complete is True
    assert s.settings == {"torque_limits": "rated"}


def test_no_flagged_steps_and_zero_rated() -> None:
    meta = dataclasses.replace(hand_meta(), torque_rated=np.array([0.0, 2.0]))
    records = hand_records()
    for r in records:
        r.flagged = False
    s = summarize(LogData.from_records(meta, records))
    assert s.totals.flagged_steps == 0
    assert s.totals.first_flagged_t is None
    assert s.joints["j1"].ratio_to_rated is None


def test_empty_log_summary() -> None:
    s = summarize(LogData.from_records(hand_meta(), []))
    assert s.totals.steps == 0
    assert s.totals.solve_time_us.to_json() == {"median": None, "p95": None, "max": None}
    assert s.joints["j1"].peak_abs_tau is None
    assert s.rotors["r1"].max_thrust is None
    json.dumps(s.to_json(), allow_nan=False)
    assert s.tracking is None


def test_summary_of_file_equals_in_memory(tmp_path: Path, hand_log: LogData) -> None:
    path = tmp_path / "hand.mcap"
    with McapLogWriter(path, hand_meta()) as log:
        for rec in hand_records():
            log.write_step(rec)
    assert summarize(read_log(path)) == summarize(hand_log)


def test_summary_of_the_run_is_the_summary_of_its_log(tmp_path: Path, hand_log: LogData) -> None:
    """plan and simulate summarise the log they wrote as a run (through the dynarm adapter)."""
    path = tmp_path / "hand.mcap"
    with McapLogWriter(path, hand_meta()) as log:
        for rec in hand_records():
            log.write_step(rec)
    run = load_log(path)
    assert run.log is not None and run.n_steps == 5
    assert summarize(run) == summarize(hand_log)
    assert summarize(dataset_from_log(hand_log)) == summarize(hand_log)


def test_summary_of_a_resampled_run_is_that_of_its_view(hand_log: LogData) -> None:
    """Off its own steps a dynarm log is a run like a bag: summarised through its log view."""
    run = dataset_from_log(hand_log, rate_hz=500.0)
    assert run.log is None and run.n_steps == 3
    summary = summarize(run)
    assert summary == summarize(log_view(run, None))
    assert summary.totals.steps == 3
    # steps 0, 2, 4 kept: |Bλ| of j1 is 0, 10, 0 there (40 at the dropped step 3)
    assert summary.joints["j1"].peak_abs_tau_by_thrust == 10.0


def test_a_log_without_steps_is_a_run_without_rows(tmp_path: Path) -> None:
    """A simulation that fails at its first step leaves a log without steps: its run has no rows
    and the summary of an empty log (the adapter failed on it: "cannot reshape array of size 0")."""
    path = tmp_path / "empty.mcap"
    with McapLogWriter(path, hand_meta()):
        pass
    run = load_log(path)
    assert run.n_steps == 0 and run.log is not None
    assert run.get("tau").shape == (0, 2) and run.get("thrust").shape == (0, 2)
    assert summarize(run) == summarize(LogData.from_records(hand_meta(), []))


def test_write_summary_json(tmp_path: Path, hand_log: LogData) -> None:
    summary = summarize(hand_log)
    out = tmp_path / "reports" / "summary.json"
    write_summary(summary, out)
    text = out.read_text()
    assert text.startswith('{\n  "summary_version": 2,')
    assert "NaN" not in text and "Infinity" not in text
    data = json.loads(text)
    assert data["joints"]["j1"]["peak_abs_tau"] == 25.0
    assert data["rotors"]["r2"]["limit"]["thrust_max"] is None
    assert [p.name for p in out.parent.iterdir()] == ["summary.json"]
    # Read back typed: equal to the summary except the unbounded limit (null).
    back = read_summary(out)
    assert back.joints == summary.joints and back.totals == summary.totals
    assert back.rotors["r2"].limit.thrust_max is None


def test_json_ready_drops_non_finite_values() -> None:
    from dynarm_cli.metrics import json_ready

    extra = {"nan": float("nan"), "inf": np.float64(np.inf), "n": np.int64(3), "t": (1.0,)}
    assert json_ready(extra) == {"nan": None, "inf": None, "n": 3, "t": [1.0]}


def test_read_summary_rejects_other_versions_and_bad_fields(
    tmp_path: Path, hand_log: LogData
) -> None:
    from dynarm_cli.metrics import ResultFormatError

    data = summarize(hand_log).to_json()
    path = tmp_path / "summary.json"
    path.write_text(json.dumps({**data, "summary_version": 1}))
    with pytest.raises(ResultFormatError, match=r"summary_version: 1 is not supported"):
        read_summary(path)
    data["totals"]["steps"] = "many"
    path.write_text(json.dumps(data))
    with pytest.raises(ResultFormatError, match=r"summary.json: totals.steps: "):
        read_summary(path)
    path.write_text("{")
    with pytest.raises(ResultFormatError, match="cannot read the summary"):
        read_summary(path)
    assert RunSummary.from_json(summarize(hand_log).to_json()) == summarize(hand_log)


def hand_sim_log() -> LogData:
    """The hand log as a simulation: rotor r1's command sits at its 38 N limit at steps 2 and 3
    (the applied thrust lags: at the limit at step 3 only); joint j1's command exceeds its 60 N·m
    peak limit at step 3 and is applied at the limit."""
    meta = dataclasses.replace(hand_meta(), kind="sim", settings={"actuator_limits": "peak"})
    records = hand_records()
    tau_cmd = [[5.0, 0.0], [-20.0, 1.0], [20.0, -1.0], [61.0, 2.0], [-25.0, 0.5]]
    lam_applied = [[0.0, 1e-7], [9.0, 2.0], [37.9, 3.0], [38.0, 4.0], [5.0, 5.0]]
    for k, r in enumerate(records):
        r.q_meas, r.qd_meas = r.q.copy(), r.qd.copy()
        r.tau_cmd = np.array(tau_cmd[k])
        r.tau_applied = np.clip(r.tau_cmd, -meta.torque_peak, meta.torque_peak)
        r.thrust_cmd = r.thrust.copy()
        r.thrust_applied = np.array(lam_applied[k])
    return LogData.from_records(meta, records)


def test_saturation_counts_agree_everywhere(capsys: pytest.CaptureFixture[str]) -> None:
    """Issue #11 §4: a command at its limit is saturated; summary, console line, report and
    sweep table show the same counts (command and applied separately)."""
    from dynarm_cli.cli.run_cmds import _print_sim_summary
    from dynarm_cli.report.select import describe_logs
    from dynarm_cli.report.tables import METRIC_COLUMNS, metrics_rows
    from dynarm_cli.sweep.table import flatten

    log = hand_sim_log()
    summary = summarize(log)
    sat = summary.saturation
    assert sat.tolerance == LIMIT_TOL
    assert sat.torque == SaturationCount(command=1, applied=1)
    assert sat.thrust == SaturationCount(command=2, applied=1)
    assert summary.rotors["r1"].steps_at_max == sat.thrust.command
    _print_sim_summary(summary, Path("sim.mcap"), Path("summary.json"))
    line = " ".join(capsys.readouterr().out.split())
    assert "saturated steps (command / applied): torque 1 / 1, thrust 2 / 1" in line
    header = [h for h, _ in METRIC_COLUMNS]
    row = dict(zip(header, metrics_rows(describe_logs([log]))[0], strict=True))
    assert row["sat. τ / λ"] == "1 / 2 (applied 1 / 1)"
    flat = flatten(summary.to_json())
    assert flat["saturation.thrust.command"] == 2
    assert flat["saturation.thrust.applied"] == 1


def test_saturation_of_a_plan_is_the_id_output_at_its_limits(hand_log: LogData) -> None:
    sat = summarize(hand_log).saturation
    # τ_j1 at -20, 20 - 5e-7 and -25 (ID limits ±20: steps 1, 2, 4), τ_j2 at 2 (step 3); λ_r1 at
    # 38 twice (an idle rotor at 0 is not saturated)
    assert sat.torque == SaturationCount(command=4, applied=None)
    assert sat.thrust == SaturationCount(command=2, applied=None)


def test_derived_peaks_of_plan_and_sim(hand_log: LogData) -> None:
    """The peaks the sweep table and tune use: ID values for plans, applied values for sims."""
    plan = summarize(hand_log)
    assert plan.peak_skeleton_abs_tau() == 25.0  # j1 (skeleton) only; j2 is vectoring
    assert plan.peak_skeleton_tau_ratio_rated() == 25.0 / 20.0
    assert plan.max_thrust_used() == 38.0
    assert plan.peak_thrust_ratio() == 1.0  # r1 at 38 / 38; r2 is unbounded (skipped)
    sim = summarize(hand_sim_log())
    assert sim.peak_skeleton_abs_tau() == 60.0  # applied: the 61 N·m command clipped at 60
    assert sim.peak_skeleton_tau_ratio_rated() == 60.0 / 20.0
    assert sim.max_thrust_used() == 38.0
    assert sim.peak_thrust_ratio() == 1.0
    empty = summarize(LogData.from_records(hand_meta(), []))
    assert empty.peak_skeleton_abs_tau() is None and empty.peak_thrust_ratio() is None
