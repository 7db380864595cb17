"""`dynarm robot import` end to end: import the 2-, 3- and 4-link xacro arms, plan and simulate them."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.metrics.summary import RunSummary, read_summary
from dynarm_cli.model.robot_spec import load_robot_spec
from tests.conftest import ROOT

ARM_XACRO = ROOT / "tests" / "data" / "rotor_arm" / "rotor_arm.urdf.xacro"


def run(args: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    code = main(args)
    out = capsys.readouterr()
    return code, out.out, out.err


def _scenario(folder: Path, n: int) -> Path:
    """A 0.3 m min-jerk rise in 0.4 s in front of the n-link arm (link 1 ~52° down, link 2 level)."""
    x = 0.5 * n - 0.19
    path = folder / "swing.yaml"
    path.write_text(
        f"""name: arm{n}_swing
robot: robot.yaml
rate_hz: 1000
task: {{type: min_jerk, start: [{x}, 0.0, -0.39], goal: [{x}, 0.0, -0.09], duration: 0.4,
        hold_after: 0.05}}
planner:
  initial_posture: {{joint1_pitch: 0.9, joint2_pitch: -0.9}}
  kp: 100.0
  kd: 20.0
id: {{case: C}}
sim: {{step_hz: 1000}}
"""
    )
    return path


def _within_limits(summary: RunSummary) -> None:
    for name, j in summary.joints.items():
        assert j.peak_abs_tau is not None and math.isfinite(j.peak_abs_tau), name
        assert j.limit.tau_peak is not None and j.limit.velocity_max is not None, name
        assert j.peak_abs_tau <= j.limit.tau_peak + 1e-9, name
        assert j.peak_abs_qd is not None and j.peak_abs_qd <= j.limit.velocity_max, name
    for name, r in summary.rotors.items():
        assert r.limit.thrust_min is not None and r.limit.thrust_max is not None, name
        assert r.min_thrust is not None and r.max_thrust is not None, name
        assert r.limit.thrust_min - 1e-9 <= r.min_thrust, name
        assert r.max_thrust <= r.limit.thrust_max + 1e-9, name


@pytest.mark.parametrize("n", [2, 3, 4])
def test_import_then_plan_and_simulate(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], n: int
) -> None:
    robot_file = tmp_path / "robot.yaml"
    code, out, err = run(
        ["robot", "import", str(ARM_XACRO), "--arg", f"n_links:={n}", "-o", str(robot_file)],
        capsys,
    )
    assert code == 0, err
    assert f"{2 * n} skeleton joints, {n} rotors" in out and f"wrote {robot_file}" in out
    assert "end effector: link ee: fixed to the tip link" in out
    assert load_robot_spec(robot_file).xacro_args == {"n_links": str(n)}
    scenario = _scenario(tmp_path, n)

    code, _, err = run(["plan", str(scenario), "-o", str(tmp_path / "plan")], capsys)
    assert code == 0, err
    plan = read_summary(tmp_path / "plan" / "summary.json")
    assert plan.robot_name == "rotor_arm" and plan.totals.steps == 451
    assert plan.totals.max_residual is not None and plan.totals.max_residual <= 1e-9
    assert plan.totals.flagged_steps == 0
    assert plan.totals.max_ee_pos_error is not None and plan.totals.max_ee_pos_error <= 1e-6
    assert set(plan.rotors) == {f"thrust{i}" for i in range(1, n + 1)}
    assert plan.totals.max_thrust is not None and 0 < plan.totals.max_thrust <= 30.0
    _within_limits(plan)

    code, _, err = run(["simulate", str(scenario), "-o", str(tmp_path / "sim")], capsys)
    assert code == 0, err
    sim = read_summary(tmp_path / "sim" / "summary.json")
    assert sim.complete and sim.error == ""
    assert sim.tracking is not None and sim.tracking.ee_pos_error_max is not None
    assert sim.tracking.ee_pos_error_max < 2e-3  # [m]
    assert sim.saturation.torque.command == 0 and sim.saturation.torque.applied == 0
    assert sim.saturation.thrust.command == 0 and sim.saturation.thrust.applied == 0
    _within_limits(sim)


def test_default_output_is_named_after_the_file(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    code, out, err = run(
        ["robot", "import", str(ARM_XACRO), "--arg", "n_links:=2", "--moment-ratio", "0.02"],
        capsys,
    )
    assert code == 0, err
    spec = load_robot_spec(tmp_path / "rotor_arm.robot.yaml")
    assert [r.sigma for r in spec.rotors] == [-0.02, 0.02]
    assert "wrote rotor_arm.robot.yaml" in out


def test_ee_and_name_options(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "r.yaml"
    code, out, err = run(
        ["robot", "import", str(ARM_XACRO), "--ee", "link2", "--name", "arm3", "-o", str(target)],
        capsys,
    )
    assert code == 0, err
    spec = load_robot_spec(target)
    assert (spec.end_effector_frame, spec.name, len(spec.rotors)) == ("link2", "arm3", 3)
    assert "chosen by the user (--ee)" in out


def test_xacro_warnings_go_to_stderr(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = tmp_path / "w.urdf.xacro"
    text = ARM_XACRO.read_text().replace(
        '<xacro:property name="link_mass" value="0.6"/>',
        '<xacro:property name="link_mass" value="0.6" unit="kg"/>',
    )
    src.write_text(text)
    (tmp_path / "rotor_link_module.xacro").write_text(
        (ARM_XACRO.parent / "rotor_link_module.xacro").read_text()
    )
    code, _, err = run(["robot", "import", str(src), "-o", str(tmp_path / "r.yaml")], capsys)
    assert code == 0
    assert "xacro: warning: xacro:property: unknown attribute(s): unit" in err


@pytest.mark.parametrize(
    ("args", "pattern"),
    [
        (["--arg", "n_links=2"], "--arg n_links=2: not a xacro argument (allowed: NAME:=VALUE"),
        (["--arg", "links:=2"], "xacro argument links is not declared by an <xacro:arg>"),
        (
            ["--arg", "n_links:=two"],
            "xacro: '<' not supported between instances of 'int' and 'str' when evaluating "
            "expression 'index < n_links' (in macro rotor_link_module)",
        ),
        (["--ee", "gimbal1_roll_module"], "end-effector frame gimbal1_roll_module: moved by"),
        (["--moment-ratio", "0"], "moment ratio 0: allowed > 0 m"),
    ],
)
def test_bad_input_is_one_line_and_writes_nothing(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str], pattern: str
) -> None:
    target = tmp_path / "robot.yaml"
    code, out, err = run(["robot", "import", str(ARM_XACRO), *args, "-o", str(target)], capsys)
    assert code == 2 and out == ""
    assert err.startswith("dynarm: error: ") and err.count("\n") == 1 and pattern in err
    assert list(tmp_path.iterdir()) == []


def test_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _, err = run(["robot", "import", str(tmp_path / "no.urdf.xacro")], capsys)
    assert code == 2 and "no.urdf.xacro: file not found" in err and "Traceback" not in err


def test_robot_help_lists_import(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(["robot", "--help"], capsys)
    assert code == 0 and "import" in out
