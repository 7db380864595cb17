"""The ``dynarm`` command: plan, export, the error boundary, no half-written output."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

from dynarm_cli.cli.main import main
from tests.conftest import ROOT


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def test_help_is_fast_and_light() -> None:
    """`dynarm --help` must not import the heavy libraries."""
    code = (
        "import sys; from dynarm_cli.cli.main import main; main(['--help']); "
        "heavy = [m for m in ('pinocchio', 'qpsolvers', 'dartpy', 'matplotlib', 'numba') if m in sys.modules]; "
        "print('HEAVY', heavy)"
    )
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert "HEAVY []" in res.stdout
    assert "plan" in res.stdout and "export" in res.stdout


def test_version(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["--version"], capsys)
    assert code == 0 and out.startswith("dynarm ")


@pytest.fixture(scope="module")
def default_plan(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("plan")
    assert main(["plan", "-o", str(out)]) == 0
    return out


def test_plan_default_writes_log_and_summary(default_plan: Path) -> None:
    assert sorted(p.name for p in default_plan.iterdir()) == ["plan.mcap", "summary.json"]
    summary = json.loads((default_plan / "summary.json").read_text())
    assert summary["scenario_name"] == "fig5_default"
    assert summary["totals"]["steps"] == 1001
    assert summary["totals"]["max_residual"] <= 1e-6
    assert summary["totals"]["peak_ee_speed"] == pytest.approx(2.4375, abs=2e-3)
    assert set(summary["rotors"]) == {"thrust1", "thrust2", "thrust3"}


def test_export_csv_columns(default_plan: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = default_plan.parent / "plan.csv"
    code, _, err = run(
        ["export", str(default_plan / "plan.mcap"), "--format", "csv", "-o", str(target)], capsys
    )
    assert code == 0, err
    with target.open() as f:
        rows = list(csv.reader(f))
    header = rows[0]
    assert header[0] == "t" and len(rows) == 1002
    for col in (
        "q.joint1_pitch",
        "qd.gimbal2_roll",
        "qdd.joint3_pitch",
        "tau.joint1_yaw",
        "tau_by_thrust.joint2_pitch",
        "thrust.thrust2",
        "ee_pos.z",
        "ee_pos_target.x",
        "ee_vel.y",
        "ee_vel_target.z",
    ):
        assert col in header
    z = header.index("ee_pos_target.z")
    assert float(rows[1][z]) == pytest.approx(-0.5) and float(rows[-1][z]) == pytest.approx(0.8)


def test_plan_case_override(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(["plan", "--case", "D", "-o", str(tmp_path)], capsys)
    assert code == 0, err
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["rotors"]["thrust2"]["max_thrust"] == pytest.approx(38.0)
    assert summary["rotors"]["thrust2"]["steps_at_max"] > 0
    assert "thrust thrust2" in out


def _assert_clean_failure(code: int, err: str, out_dir: Path, match: str) -> None:
    assert code != 0
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    assert len(lines) == 1, err
    assert lines[0].startswith("dynarm: error: ") and match in lines[0], lines[0]
    assert "Traceback" not in err
    assert not out_dir.exists() or not any(out_dir.iterdir())


@pytest.mark.parametrize(
    ("content", "match"),
    [
        (
            "robot: dynarm3\ntask: {type: min_jerk, start: [0,0,0], goal: [1,0,0], duration: -1}\n",
            "task.duration",
        ),
        (
            "robot: dynarm3\nbogus: 1\ntask: {type: min_jerk, start: [0,0,0], goal: [1,0,0], duration: 1}\n",
            "bogus",
        ),
        (
            "robot: nosuchrobot\ntask: {type: min_jerk, start: [0,0,0], goal: [1,0,0], duration: 1}\n",
            "robot",
        ),
        ("robot: dynarm3\n  task: [\n", "YAML"),
    ],
)
def test_bad_scenarios_fail_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: str, match: str
) -> None:
    scen = tmp_path / "bad.yaml"
    scen.write_text(content)
    out_dir = tmp_path / "out"
    code, _, err = run(["plan", str(scen), "-o", str(out_dir)], capsys)
    _assert_clean_failure(code, err, out_dir, match)
    assert "bad.yaml" in err


def _scenario_variant(tmp_path: Path, replace: dict[str, str]) -> Path:
    text = (ROOT / "scenarios" / "fig5_case_C.yaml").read_text()
    for old, new in replace.items():
        assert old in text
        text = text.replace(old, new)
    path = tmp_path / "variant.yaml"
    path.write_text(text.replace("robot: dynarm3", f"robot: {ROOT / 'robots/dynarm3/robot.yaml'}"))
    return path


def test_unknown_solver_fails_cleanly(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "out"
    code, _, err = run(["plan", "--solver", "nosuch", "-o", str(out_dir)], capsys)
    _assert_clean_failure(code, err, out_dir, "'nosuch' is not installed")
    assert "qpsolvers[nosuch]" not in err


def test_unreachable_target_fails_cleanly(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    scen = _scenario_variant(tmp_path, {"start: [1.5, 0.0, -0.5]": "start: [3.0, 0.0, -0.5]"})
    out_dir = tmp_path / "out"
    code, _, err = run(["plan", str(scen), "-o", str(out_dir)], capsys)
    _assert_clean_failure(code, err, out_dir, "not reached by IK")


def test_infeasible_plan_leaves_no_log(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scen = _scenario_variant(
        tmp_path,
        {
            "duration: 1.0": "duration: 0.4",
            "torque_limits: peak": "torque_limits: rated",
            "case: C": "case: A",
        },
    )
    out_dir = tmp_path / "out"
    code, _, err = run(["plan", str(scen), "-o", str(out_dir)], capsys)
    _assert_clean_failure(code, err, out_dir, "binding limits: tau.joint1_pitch")


def test_unknown_joint_in_posture(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scen = _scenario_variant(tmp_path, {"joint3_pitch: 0.0}": "joint9_pitch: 0.0}"})
    out_dir = tmp_path / "out"
    code, _, err = run(["plan", str(scen), "-o", str(out_dir)], capsys)
    _assert_clean_failure(code, err, out_dir, "planner.initial_posture.joint9_pitch: unknown joint")


def test_export_of_a_truncated_log(
    default_plan: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    data = (default_plan / "plan.mcap").read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    code, _, err = run(["export", str(cut), "-o", str(tmp_path / "cut.csv")], capsys)
    assert code != 0 and "cut.mcap" in err and "Traceback" not in err
    assert not (tmp_path / "cut.csv").exists()


@pytest.mark.parametrize(
    ("args", "match"),
    [(["report"], "Missing argument"), (["plan", "--case", "Q"], "Invalid value for '--case'")],
)
def test_usage_errors_have_no_traceback(
    args: list[str], match: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err
    assert match in err and "Traceback" not in err


def test_report_format_is_checked(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report", str(tmp_path / "x.mcap"), "--format", "docx"]) != 0
    err = capsys.readouterr().err
    assert "unknown format docx (allowed: pdf, html" in err


def test_sweep_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sweep"
    assert (
        main(
            [
                "sweep",
                str(ROOT / "scenarios/sweeps/ci_sweep.yaml"),
                "-o",
                str(out),
                "--workers",
                "2",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "8 points — 8 ok, 0 failed" in text
    assert (out / "table.csv").is_file() and (out / "report.html").is_file()
    # a second run resumes: everything reused
    assert (
        main(["sweep", str(ROOT / "scenarios/sweeps/ci_sweep.yaml"), "-o", str(out), "--no-report"])
        == 0
    )
    assert "8 reused" in capsys.readouterr().out


def test_sweep_engine_options_are_exclusive(capsys: pytest.CaptureFixture[str]) -> None:
    code = main(
        [
            "sweep",
            str(ROOT / "scenarios/sweeps/ci_sweep.yaml"),
            "--workers",
            "2",
            "--dask-local",
            "2",
        ]
    )
    assert code != 0 and "Traceback" not in capsys.readouterr().err
