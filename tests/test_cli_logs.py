"""`dynarm info`, `dynarm analyze`, `dynarm export`, `dynarm report` on dynarm logs and on bags."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.log import McapLogWriter
from dynarm_cli.metrics.summary import RunSummaries, read_summary
from dynarm_cli.model.robot import RobotModel


@pytest.fixture(scope="module")
def sim_log(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("sim")
    assert main(["simulate", "-o", str(out)]) == 0
    return out / "sim.mcap"


def test_export_parquet_and_rosbag(
    sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert (
        main(["export", str(sim_log), "--format", "parquet", "-o", str(tmp_path / "s.parquet")])
        == 0
    )
    table = pq.read_table(tmp_path / "s.parquet")
    assert table.num_rows == 1001 and table.column_names[0] == "t"
    assert "q_meas.joint1_pitch" in table.column_names
    assert json.loads(table.schema.metadata[b"dynarm"])["kind"] == "sim"
    bag = tmp_path / "s.bag"
    assert main(["export", str(sim_log), "--format", "rosbag1", "-o", str(bag)]) == 0
    capsys.readouterr()
    assert main(["info", str(bag)]) == 0
    out = capsys.readouterr().out
    assert "ros1" in out and "/dynarm/rotor_wrench" in out and "spinal/msg/FourAxisCommand" in out


def test_analyze_bag_and_log_agree(
    sim_log: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    bag = tmp_path / "s.bag"
    assert main(["export", str(sim_log), "--format", "rosbag1", "-o", str(bag)]) == 0
    out = tmp_path / "analysis"
    code = main(["analyze", str(bag), str(sim_log), "-o", str(out), "--no-report"])
    assert code == 0, capsys.readouterr().err
    runs = RunSummaries.from_json(json.loads((out / "summary.json").read_text())).runs
    assert len(runs) == 2
    assert all(r.analysis is not None and r.analysis.id_check.consistent for r in runs)
    rows = json.loads((out / "comparison.json").read_text())
    assert rows[0]["ee_pos_error_max"] == pytest.approx(rows[1]["ee_pos_error_max"], rel=1e-6)
    assert rows[0]["id_consistent"] and rows[1]["id_consistent"]
    assert not [k for k in rows[0] if k.startswith("flight_metrics.") or k == "base"]
    assert "runs compared" in capsys.readouterr().out


def test_export_bag_to_csv(sim_log: Path, tmp_path: Path) -> None:
    bag = tmp_path / "s.bag"
    assert main(["export", str(sim_log), "--format", "rosbag1", "-o", str(bag)]) == 0
    assert main(["export", str(bag), "--format", "csv", "-o", str(tmp_path / "b.csv")]) == 0
    header = (tmp_path / "b.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and any(c.startswith("thrust.") for c in header)


@pytest.mark.parametrize(
    ("args", "match"),
    [
        (["analyze", "/nonexistent/x.bag"], "file not found"),
        (["info", "/nonexistent/x.bag"], "file not found"),
        (["analyze", "--robot", "nosuchrobot", "/nonexistent/x.bag"], "--robot nosuchrobot"),
        (
            ["analyze", "--urdf", "/nonexistent/r.urdf", "/nonexistent/x.bag"],
            "--urdf /nonexistent/r.urdf: file not found",
        ),
        (["report", "/nonexistent/x.bag"], "/nonexistent/x.bag: file not found"),
        (["report", "--robot", "nosuchrobot", "/nonexistent/x.bag"], "--robot nosuchrobot"),
        (
            ["report", "--urdf", "/nonexistent/r.urdf", "/nonexistent/x.bag"],
            "--urdf /nonexistent/r.urdf: needs --robot (the robot file whose URDF it replaces)",
        ),
    ],
)
def test_log_command_errors(
    args: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(args) != 0
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1 and "Traceback" not in err


def test_analyze_with_an_explicit_urdf(sim_log: Path, tmp_path: Path) -> None:
    from tests.conftest import ROOT

    urdf = ROOT / "robots" / "dynarm3" / "dynarm3.urdf"
    out = tmp_path / "a"
    assert main(["analyze", str(sim_log), "--urdf", str(urdf), "-o", str(out), "--no-report"]) == 0
    summary = read_summary(out / "summary.json")
    assert summary.analysis is not None and summary.analysis.robot == "dynarm3"
    assert summary.analysis.base == "fixed" and summary.flight_metrics is None


def test_analyze_draws_the_report_of_a_bag(sim_log: Path, tmp_path: Path) -> None:
    bag = tmp_path / "s.bag"
    assert main(["export", str(sim_log), "--format", "rosbag1", "-o", str(bag)]) == 0
    out = tmp_path / "a"
    assert main(["analyze", str(bag), "-o", str(out)]) == 0
    html = (out / "report.html").read_text()
    assert '<figure id="robot-tracking"' in html and '<figure id="robot-actuators"' in html
    assert (out / "report.pdf").stat().st_size > 10_000


#: Figure keys of a recorded robot run (after ``robot-``).
ROBOT_KEYS = ("tracking", "actuators", "id-check", "solve-time", "topics")


def _figures(html: str) -> dict[str, str]:
    """``<figure id=...>`` blocks of a report page by id."""
    return dict(re.findall(r'<figure id="([^"]+)">(.*?)</figure>', html, flags=re.DOTALL))


def test_report_reads_a_split_bag_and_a_log_with_analyze_options(
    sim_log: Path,
    tmp_path: Path,
    dynarm3: RobotModel,
    capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    """``dynarm report`` takes any run: a bag recorded in two files under another namespace
    (``a.bag,b.bag`` with ``--namespace``) draws the figures of the whole bag, next to a dynarm
    log drawn from itself."""
    from tests.test_ingest import spec_for, write_bag

    monkeypatch.setenv("SOURCE_DATE_EPOCH", "1700000000")
    (tmp_path / "one").mkdir()
    # one name for both runs (a run is named after its first file; titles show it)
    whole = write_bag(tmp_path / "one" / "run_0.bag", spec_for(dynarm3, namespace="/arm2"), 1)
    first = write_bag(tmp_path / "run_0.bag", spec_for(dynarm3, namespace="/arm2", stop=0.5), 1)
    second = write_bag(tmp_path / "run_1.bag", spec_for(dynarm3, namespace="/arm2", start=0.5), 1)
    common = ["--robot", "dynarm3", "--namespace", "arm2", "--format", "html"]
    assert main(["report", str(whole), "-o", str(tmp_path / "whole"), *common]) == 0
    split = f"{first},{second}"
    assert main(["report", split, "-o", str(tmp_path / "split"), *common]) == 0
    assert main(["report", str(sim_log), split, "-o", str(tmp_path / "both"), *common]) == 0
    whole_figures = _figures((tmp_path / "whole" / "report.html").read_text())
    assert set(whole_figures) == {f"robot-{k}" for k in ROBOT_KEYS}
    assert _figures((tmp_path / "split" / "report.html").read_text()) == whole_figures
    both = (tmp_path / "both" / "report.html").read_text()
    # the log's own task (min_jerk: Fig. 5 is of plans, Fig. 7 of sims) and the bag's figures
    assert list(_figures(both)) == ["fig7", *(f"robot-{k}" for k in ROBOT_KEYS)]
    assert "report.html" in capsys.readouterr().out
    # without --namespace the map's own namespace finds none of the bag's topics
    assert main(["report", str(whole), "-o", str(tmp_path / "none")]) != 0
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
    assert not (tmp_path / "none").exists()


def test_report_and_analysis_of_a_log_without_steps(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """A simulation that fails at its first step leaves a log without steps: ``analyze`` summarises
    it (it failed with a traceback, ``cannot reshape array of size 0``), ``report`` says why it
    draws nothing."""
    from tests.test_summary import hand_meta

    path = tmp_path / "empty.mcap"
    with McapLogWriter(path, hand_meta()):
        pass
    assert main(["analyze", str(path), "--no-report", "-o", str(tmp_path / "a")]) == 0
    summary = read_summary(tmp_path / "a" / "summary.json")
    assert summary.totals.steps == 0 and summary.analysis is not None
    assert summary.analysis.steps == 0
    capsys.readouterr()
    assert main(["report", str(path), "-o", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"dynarm: error: no figure can be drawn from the 1 log(s) (all figures: log {path}: "
        "no steps)"
    )
