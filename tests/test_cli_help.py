"""Help text and usage errors as a user sees them: every command's ``--help`` at 80 columns."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest
import typer

from dynarm_cli.cli.main import app, main

#: A short scenario (0.2 s, a 10 cm move) on the built-in robot: quick to plan and simulate.
SHORT_SCENARIO = """name: short_move
robot: dynarm3
rate_hz: 500
task: {type: min_jerk, start: [1.5, 0.0, -0.5], goal: [1.5, 0.0, -0.4], duration: 0.2}
planner:
  initial_posture: {joint1_pitch: 1.19, joint2_pitch: -1.19, joint3_pitch: 0.0}
"""


def _commands() -> dict[str, object]:
    group = typer.main.get_command(app)
    return dict(group.commands)  # type: ignore[attr-defined]


COMMANDS = sorted(_commands())


def _help(
    args: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> str:
    monkeypatch.setenv("COLUMNS", "80")
    assert main([*args, "--help"]) == 0
    return capsys.readouterr().out


def _squeeze(text: str) -> str:
    return "".join(text.split())


def test_every_command_is_checked() -> None:
    assert {
        "plan",
        "simulate",
        "run",
        "export",
        "info",
        "analyze",
        "report",
        "sweep",
        "size",
    } <= set(COMMANDS)


@pytest.mark.parametrize(
    "command", [[], *([c] for c in COMMANDS)], ids=lambda c: " ".join(c) or "dynarm"
)
def test_help_renders_every_help_string_at_80_columns(
    command: list[str], capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    text = _help(command, capsys, monkeypatch)
    assert all(len(line) <= 80 for line in text.splitlines()), text
    assert "<bool>" not in text  # flags take no value
    assert "``" not in text  # no raw reST
    cmd = typer.main.get_command(app)
    if command:
        cmd = _commands()[command[0]]  # type: ignore[assignment]
    for param in cmd.params:
        helptext = getattr(param, "help", None)
        if helptext:  # shown whole: nothing eaten as markup (e.g. "[default: ...]")
            assert _squeeze(helptext) in _squeeze(text), (param.name, text)


@pytest.mark.parametrize(
    ("command", "default"),
    [
        ("plan", "[default: out/<scenario name>/plan]"),
        ("simulate", "[default: out/<scenario name>/sim]"),
        ("tune", "[default: out/<scenario name>/tune]"),
        ("size", "[default: out/<scenario name>/size]"),
        ("run", "[default: reports/<name>]"),
        ("sweep", "[default: out/<name>]"),
    ],
)
def test_output_defaults_are_printed(
    command: str, default: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    text = " ".join(_help([command], capsys, monkeypatch).split())
    assert default in text
    assert "Output directory ." not in text


@pytest.mark.parametrize("command", COMMANDS)
def test_choices_are_printed_whole(
    command: str, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    text = _help([command], capsys, monkeypatch)
    for param in _commands()[command].params:  # type: ignore[attr-defined]
        descriptor = getattr(param, "type_descriptor", None)
        for choice in getattr(descriptor, "choices", None) or ():
            value = getattr(choice, "value", choice)
            assert re.search(rf"(?<![\w-]){re.escape(str(value))}(?![\w-])", text), (value, text)


@pytest.mark.parametrize(
    ("args", "option", "value", "allowed"),
    [
        (["plan", "--case", "E"], "'--case'", "'E'", "'A', 'B', 'C', 'D'"),
        (["simulate", "--controller", "pid"], "'--controller'", "'pid'", "'quasi_static'"),
        (
            ["export", "x.mcap", "--format", "docx"],
            "'--format'",
            "'docx'",
            "'csv', 'parquet', 'rosbag1', 'rosbag2'",
        ),
        (["tune", "--mode", "fly"], "'--mode'", "'fly'", "'plan', 'simulate'"),
    ],
)
def test_bad_choice_is_one_line(
    args: list[str], option: str, value: str, allowed: str, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(args) == 2
    err = capsys.readouterr().err
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1, err
    line = lines[0]
    assert line.startswith("dynarm: error: Invalid value for ")
    assert option in line and value in line and allowed in line, line
    assert "Value error" not in line and f"{args[0]} --help" in line


def test_missing_argument_is_one_line(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["report"]) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("dynarm: error: Missing argument 'logs'")


def test_bare_dynarm_prints_the_help(capsys: pytest.CaptureFixture[str]) -> None:
    main([])
    out = capsys.readouterr()
    text = out.out + out.err
    assert "Usage:" in text and "simulate" in text and "dynarm: error" not in out.err


@pytest.fixture
def short_scenario(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.chdir(tmp_path)
    path = tmp_path / "short.yaml"
    path.write_text(SHORT_SCENARIO)
    return path


def test_plan_table_columns_have_units(
    short_scenario: Path, capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "120")
    assert main(["plan", str(short_scenario), "-o", "p"]) == 0
    lines = capsys.readouterr().out.splitlines()

    def cells(label: str) -> list[str]:
        row = next(ln for ln in lines if label in ln)
        return [c.strip() for c in re.split(r"[│┃]", row)[1:-1]]

    assert cells("quantity") == ["quantity", "unit", "peak", "at [s]", "limit", "steps at limit"]
    tau, thrust = cells("|tau| joint1_pitch"), cells("thrust thrust1")
    assert tau[1] == "N·m" and thrust[1] == "N"
    for row in (tau, thrust):  # peak, time, limit: bare numbers under the unit column
        for cell in row[2:5]:
            float(cell)


def test_plan_and_simulate_keep_their_own_outputs(
    short_scenario: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["plan", str(short_scenario)]) == 0
    assert main(["simulate", str(short_scenario)]) == 0
    plan_dir, sim_dir = Path("out/short_move/plan"), Path("out/short_move/sim")
    assert sorted(p.name for p in plan_dir.iterdir()) == ["plan.mcap", "summary.json"]
    assert sorted(p.name for p in sim_dir.iterdir()) == ["sim.mcap", "summary.json"]
    plan_summary = json.loads((plan_dir / "summary.json").read_text())
    sim_summary = json.loads((sim_dir / "summary.json").read_text())
    assert (plan_summary["kind"], sim_summary["kind"]) == ("plan", "sim")
    out = capsys.readouterr().out
    assert "out/short_move/plan/summary.json" in out and "out/short_move/sim/summary.json" in out


def test_readme_usage_names_real_commands_and_the_sample() -> None:
    readme = (Path(__file__).resolve().parents[1] / "README.md").read_text()
    usage = readme[readme.index("## Usage") :]
    usage = usage[: usage.index("```", usage.index("```") + 3)]
    used = re.findall(r"^dynarm (\w+)", usage, flags=re.MULTILINE)
    assert set(used) <= set(COMMANDS), set(used) - set(COMMANDS)
    assert {"sweep", "tune", "robots", "init", "info", "analyze"} <= set(used)
    assert "samples/robot_run.bag" in usage and "robot_run.bag --robot" in usage
