"""`dynarm info`, `dynarm analyze`, `dynarm export` on dynarm logs and on bags."""

from __future__ import annotations

import json
from pathlib import Path

import pyarrow.parquet as pq
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.metrics.summary import RunSummaries, read_summary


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


def test_analyze_draws_the_report_of_a_bag(sim_log: Path, tmp_path: Path) -> None:
    bag = tmp_path / "s.bag"
    assert main(["export", str(sim_log), "--format", "rosbag1", "-o", str(bag)]) == 0
    out = tmp_path / "a"
    assert main(["analyze", str(bag), "-o", str(out)]) == 0
    html = (out / "report.html").read_text()
    assert '<figure id="fig7"' in html and '<figure id="fig9"' in html
    assert (out / "report.pdf").stat().st_size > 10_000
