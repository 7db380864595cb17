"""A dynarm simulation written as authors'-format bags: analysis gives back τ, λ, ee error and
solve times; dynarm MCAP input, multi-run table, export and ``dynarm info``."""

from __future__ import annotations

import csv
import dataclasses
import json
import re
import time
from pathlib import Path
from typing import Any

import numpy as np
import pyarrow.parquet as pq
import pytest

from dynarm_cli.ingest import BagWriteError, bag_info, dynarm_log_to_bag, format_info
from dynarm_cli.log.records import LogData, StepRecord
from dynarm_cli.metrics.analysis import analyze
from dynarm_cli.metrics.compare import compare_runs
from dynarm_cli.metrics.log_view import log_view as dataset_to_log
from dynarm_cli.metrics.summary import RunSummary, summarize
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.runs.export import export_dataset
from dynarm_cli.runs.load import load_dataset

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def sim() -> tuple[LogData, list[StepRecord]]:
    """Paper Fig. 5 case C in closed loop (1 s at 1 kHz)."""
    from dynarm_cli.pipeline.simulate import run_simulation
    from dynarm_cli.scenario import load_scenario

    records: list[StepRecord] = []
    outcome = run_simulation(load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml"), records.append)
    return LogData.from_records(outcome.meta, records), records


@pytest.fixture(scope="module")
def converted(
    sim: tuple[LogData, list[StepRecord]], tmp_path_factory: pytest.TempPathFactory
) -> dict[str, Path]:
    log = sim[0]
    root = tmp_path_factory.mktemp("converted")
    return {
        "ros1": dynarm_log_to_bag(log, root / "sim.bag", 1),
        "ros2": dynarm_log_to_bag(log, root / "sim_ros2", 2, storage="mcap"),
        "ros2_fk": dynarm_log_to_bag(
            log, root / "sim_fk", 2, ground_truth=False, embed_definitions=False
        ),
    }


@pytest.fixture(scope="module")
def loaded(converted: dict[str, Path]) -> dict[str, Any]:
    return {name: load_dataset([path]) for name, path in converted.items()}


@pytest.fixture(scope="module")
def results(loaded: dict[str, Any], dynarm3: RobotModel) -> dict[str, RunSummary]:
    return {name: analyze(ds, dynarm3) for name, ds in loaded.items()}


@pytest.mark.parametrize("kind", ["ros1", "ros2", "ros2_fk"])
def test_converted_simulation_round_trips(
    sim: tuple[LogData, list[StepRecord]],
    loaded: dict[str, Any],
    results: dict[str, RunSummary],
    kind: str,
) -> None:
    log = sim[0]
    ds = loaded[kind]
    names, rotors = log.meta.joint_names, log.meta.rotor_names
    assert ds.n_steps == log.n_steps
    np.testing.assert_allclose(ds.t, log.t, atol=1e-9)
    np.testing.assert_array_equal(ds.get("tau", names), log.tau)
    np.testing.assert_array_equal(ds.get("qdd", names), log.qdd)
    np.testing.assert_array_equal(ds.get("rnea", names), log.rnea)
    for r, rotor in enumerate(rotors):
        raw = ds.raw[f"thrust_requested.{rotor}"]
        np.testing.assert_array_equal(raw.values, log.thrust[r :: len(rotors), r])
    res = results[kind]
    expected = summarize(log).to_json()
    # End-effector error: ground truth (ros1, ros2) or FK of joint_states (ros2_fk).
    assert res.analysis.ee.source == ("fk" if kind == "ros2_fk" else "ground_truth")
    ee = res.analysis.ee.pos_error.norm
    assert ee.max == pytest.approx(expected["tracking"]["ee_pos_error_max"], rel=1e-9, abs=1e-12)
    assert ee.rms == pytest.approx(expected["tracking"]["ee_pos_error_rms"], rel=1e-9, abs=1e-12)
    # Solve times (Float32 µs on the wire).
    for key in ("median", "p95", "max"):
        assert getattr(res.analysis.solve_time_us, key) == pytest.approx(
            expected["totals"]["solve_time_us"][key], rel=1e-6
        )
    # The ID check re-solves dynarm's QP on the logged targets and finds the logged τ and λ.
    check = res.analysis.id_check
    assert check.steps_checked == log.n_steps
    assert check.settings.case == "C"
    assert check.consistent is True
    assert check.tau_diff_max < 1e-9
    assert check.thrust_diff_max < 1e-5  # float32 thrust of four_axes/command
    assert check.rnea_diff_max < 1e-9
    assert check.flagged_steps == 0
    # dynarm's own summary of the bag matches the simulation's.
    summary = res
    for joint in names:
        assert summary.joints[joint].peak_abs_tau == pytest.approx(
            expected["joints"][joint]["peak_abs_tau"], rel=1e-12
        )
    assert summary.rotors["thrust2"].max_thrust == pytest.approx(
        expected["rotors"]["thrust2"]["max_thrust"], rel=1e-6
    )
    assert res.analysis.rotor_totals.max_thrust == pytest.approx(
        float(np.max(log.thrust)), rel=1e-6
    )


def test_id_check_detects_other_weights(loaded: dict[str, Any], dynarm3: RobotModel) -> None:
    check = analyze(loaded["ros1"], dynarm3, id_case="A", id_max_steps=50).analysis.id_check
    assert check.settings.case == "A"
    assert check.consistent is False
    assert check.tau_diff_max > 1.0


def test_decimated_joint_states(
    sim: tuple[LogData, list[StepRecord]], tmp_path: Path, dynarm3: RobotModel
) -> None:
    log = sim[0]
    path = dynarm_log_to_bag(
        log, tmp_path / "js50.bag", 1, joint_states_hz=50.0, ground_truth=False
    )
    ds = load_dataset([path])
    assert ds.topics["/dynarm/joint_states"].count == 51
    res = analyze(ds, dynarm3, id_check=False)
    expected = summarize(log).to_json()["tracking"]["ee_pos_error_max"]
    # 50 Hz joint states, interpolated: the estimate carries ~0.03-0.05 mm of interpolation error
    # (0.826 mm against 0.792 mm before the closed loop's targets were planned ahead, 0.779 mm
    # after), an absolute amount rather than a share of the error
    assert res.analysis.ee.pos_error.norm.max == pytest.approx(expected, abs=6e-5)


def test_dynarm_mcap_log_input(
    sim: tuple[LogData, list[StepRecord]],
    tmp_path: Path,
    results: dict[str, RunSummary],
    dynarm3: RobotModel,
) -> None:
    from dynarm_cli.log import write_log

    log, records = sim
    path = tmp_path / "sim.mcap"
    write_log(path, log.meta, records)
    ds = load_dataset([path])
    assert ds.source_format == "dynarm"
    assert ds.log is not None
    assert dataset_to_log(ds, dynarm3) is ds.log
    res = analyze(ds, dynarm3)
    assert res.analysis.id_check.consistent is True
    assert res.analysis.id_check.thrust_diff_max < 1e-9  # float64 thrust in dynarm logs
    assert res.analysis.ee.pos_error.norm.max == pytest.approx(
        results["ros1"].analysis.ee.pos_error.norm.max, rel=1e-9
    )
    # The summary part is the dynarm log's own summary (same code after the adapter).
    assert dataclasses.replace(res, analysis=None) == summarize(log)
    # Multi-run table: two bags and the log.
    rows = [
        r.flat() for r in compare_runs([results["ros1"], results["ros2"], res, results["ros1"]])
    ]
    assert [r["run"] for r in rows] == ["sim", "sim_ros2", "sim#2", "sim#3"]
    for row in rows:
        assert row["id_consistent"] is True
        assert row["ee_pos_error_max"] == pytest.approx(rows[0]["ee_pos_error_max"], rel=1e-9)
        assert row["solve_time_median_us"] == pytest.approx(
            rows[0]["solve_time_median_us"], rel=1e-6
        )
        assert set(row) >= {"run", "files", "duration", "max_thrust", "id_tau_diff_max", "skipped"}


def test_export_csv_and_parquet(
    loaded: dict[str, Any], sim: tuple[LogData, list[StepRecord]], tmp_path: Path
) -> None:
    log = sim[0]
    ds = loaded["ros1"]
    out_csv = export_dataset(ds, tmp_path / "run.csv", "csv")
    with open(out_csv, encoding="utf-8") as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert header[0] == "t"
    assert "q_meas.joint1_yaw" in header and "tau.gimbal3_pitch" in header
    assert "thrust.thrust2" in header and "thrust_requested.thrust3" in header
    assert "solve_time" in header and "is_transforming" in header and "ee_pos_target.z" in header
    assert len(rows) == log.n_steps + 1
    col = header.index("tau.joint1_pitch")
    np.testing.assert_array_equal([float(r[col]) for r in rows[1:]], log.tau[:, 1])
    table = pq.read_table(tmp_path / export_dataset(ds, tmp_path / "run.parquet", "parquet").name)
    assert table.column_names == header
    np.testing.assert_array_equal(table.column("tau.joint1_pitch").to_numpy(), log.tau[:, 1])
    meta = json.loads(table.schema.metadata[b"dynarm"])
    assert meta["units"]["tau.joint1_pitch"] == "N·m"
    assert "id_debug/torque" in meta["provenance"]["grid"]


def test_info_is_fast_and_complete(
    converted: dict[str, Path], sim: tuple[LogData, list[StepRecord]], tmp_path: Path
) -> None:
    from dynarm_cli.log import write_log

    start = time.perf_counter()
    info = bag_info([converted["ros1"]])
    assert time.perf_counter() - start < 2.0
    topics = {t.topic: t for t in info.topics}
    assert info.format == "ros1"
    assert info.duration == pytest.approx(1.0)
    assert topics["/dynarm/rotor_wrench"].count == 1001
    assert topics["/dynarm/is_transforming"].count == 101
    assert topics["/dynarm/joint_states"].rate_hz == pytest.approx(1000.0)
    assert topics["/dynarm/four_axes/command"].msgtype == "spinal/msg/FourAxisCommand"
    text = format_info(info)
    assert "/dynarm/debug/id_debug/solve_time" in text and "std_msgs/msg/Float32" in text
    info2 = bag_info([converted["ros2_fk"]])
    assert "sqlite3" in info2.storage
    assert all(t.has_definition is False for t in info2.topics)
    assert "no definition in bag" in format_info(info2)
    path = tmp_path / "sim.mcap"
    log, records = sim
    write_log(path, log.meta, records)
    info3 = bag_info([path])
    assert info3.format == "dynarm" and info3.details["robot_name"] == "dynarm3"
    assert {t.topic: t.count for t in info3.topics}["/dynarm/joints"] == 1001


def test_converter_refuses_to_overwrite(
    converted: dict[str, Path], sim: tuple[LogData, list[StepRecord]]
) -> None:
    with pytest.raises(BagWriteError, match="exists"):
        dynarm_log_to_bag(sim[0], converted["ros1"], 1)
    with pytest.raises(BagWriteError, match="sqlite3"):
        dynarm_log_to_bag(sim[0], converted["ros1"].with_name("x.bag"), 1, embed_definitions=False)


@pytest.fixture(scope="module")
def weights_plan(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """A plan of Fig. 5's swing at 200 Hz with explicit ``id.weights`` {1.0, 0.03}, loaded."""
    import yaml

    from dynarm_cli.pipeline.runs import plan_to_files
    from dynarm_cli.scenario import parse_scenario

    data = yaml.safe_load((ROOT / "scenarios" / "fig5_case_C.yaml").read_text())
    data["rate_hz"] = 200
    data["id"] = {**data["id"], "case": None, "weights": {"torque": 1.0, "thrust": 0.03}}
    s = parse_scenario(data, "weights.yaml", ROOT / "scenarios")
    files = plan_to_files(s, tmp_path_factory.mktemp("weights") / "plan")
    return load_dataset([files.log])


def test_id_check_uses_the_weights_of_the_logs_own_scenario(
    weights_plan: Any, dynarm3: RobotModel
) -> None:
    """Issue #11 §4: explicit ``id.weights`` of the logged scenario, not a Table III case."""
    ds = weights_plan
    check = analyze(ds, dynarm3).analysis.id_check
    assert check.settings is not None
    assert check.settings.weights == (1.0, 0.03)
    assert check.settings.case is None
    assert check.consistent is True
    assert check.thrust_diff_max is not None and check.thrust_diff_max < 1e-9
    assert check.tau_diff_max is not None and check.tau_diff_max < 1e-9
    # --id-case still overrides: case C's W2 = 0.1 gives another thrust split.
    other = analyze(ds, dynarm3, id_case="C").analysis.id_check
    assert other.settings is not None and other.settings.case == "C"
    assert other.consistent is False
    assert other.thrust_diff_max is not None and other.thrust_diff_max > 1.0


@pytest.mark.parametrize(
    ("id_section", "reason"),
    [
        ("id: {form: sideways}\n", r"the scenario embedded in the log has an invalid id section"),
        ("id: [1, 2]\n", r"the scenario embedded in the log has an invalid id section"),
        (
            "id: {weights: {thrust: {thrust9: 0.1}}}\n",
            r"the log's scenario: id.weights.thrust: unknown names thrust9 \(allowed: thrust1, ",
        ),
        (
            "id: {weights: {torque: [1.0, 2.0]}}\n",
            r"the log's scenario: id.weights.torque: 2 entries for 12 names",
        ),
    ],
)
def test_id_check_skips_a_log_whose_scenario_it_cannot_use(
    weights_plan: Any, dynarm3: RobotModel, id_section: str, reason: str
) -> None:
    from dynarm_cli.metrics.id_check import id_consistency

    ds = dataclasses.replace(weights_plan, scenario_yaml=id_section)
    check = id_consistency(ds, dynarm3, max_steps=5)
    assert check.skipped is not None
    assert re.match(reason, check.skipped), check.skipped
    assert check.consistent is False


def test_id_check_unknown_case_and_compare_without_analysis(
    weights_plan: Any, dynarm3: RobotModel
) -> None:
    from dynarm_cli.metrics.id_check import id_consistency

    check = id_consistency(weights_plan, dynarm3, case="E", max_steps=5)
    assert check.skipped == "unknown weight case 'E' (allowed: A, B, C, D)"
    plain = dataclasses.replace(analyze(weights_plan, dynarm3, id_check=False), analysis=None)
    with pytest.raises(ValueError, match=r"run 1 has no analysis section"):
        compare_runs([plain])


def test_export_refuses_an_unknown_format(tmp_path: Path) -> None:
    from dynarm_cli.errors import LogFormatError
    from dynarm_cli.runs.export import write_table

    with pytest.raises(
        LogFormatError, match=r"export format 'xlsx' unknown \(allowed: csv, parquet\)"
    ):
        write_table(["t"], np.zeros((1, 1)), tmp_path / "x.xlsx", "xlsx", {})
    assert not (tmp_path / "x.xlsx").exists()
