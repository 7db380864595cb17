"""``dynarm robots`` (joints, rotors, limits, mass, thrust-to-weight) and ``dynarm init``."""

from __future__ import annotations

import json
import re
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import pytest
import yaml

from dynarm_cli.cli.main import main
from dynarm_cli.errors import OutputExistsError, OutputWriteError
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.model.robot_spec import load_robot_spec
from dynarm_cli.model.summary import summarize_robot
from dynarm_cli.pipeline.starter import starter_files, write_starter_set
from dynarm_cli.resources import builtin_robot_file, builtin_robot_names, scenarios_dir
from tests.conftest import ROBOT_FILES

G = 9.81


def _link_masses(urdf: Path) -> dict[str, float]:
    root = ET.parse(urdf).getroot()
    return {
        link.attrib["name"]: float(link.find("inertial/mass").attrib["value"])  # type: ignore[union-attr]
        for link in root.iter("link")
    }


@pytest.mark.parametrize(
    ("name", "skeleton", "vectoring", "rotors", "thrust_max"),
    [("dynarm3", 6, 6, 3, 38.0), ("dynarm4x2", 8, 8, 8, 20.0)],
)
def test_summary_counts_limits_mass_and_thrust_to_weight(
    name: str, skeleton: int, vectoring: int, rotors: int, thrust_max: float
) -> None:
    robot = RobotModel.from_file(ROBOT_FILES[name])
    s = summarize_robot(robot)
    assert (len(s.skeleton_joints), len(s.vectoring_joints), len(s.rotors)) == (
        skeleton,
        vectoring,
        rotors,
    )
    assert s.skeleton_joints == tuple(j.name for j in robot.spec.skeleton_joints)
    # mass: every URDF link but the fixed root (summed here from the XML, independently of Pinocchio)
    masses = _link_masses(robot.urdf_path)
    assert s.fixed_base_mass == pytest.approx(masses["root_module"], rel=1e-12)
    assert s.moving_mass == pytest.approx(sum(masses.values()) - masses["root_module"], rel=1e-12)
    assert s.gravity == pytest.approx(G)
    assert s.thrust_max_total == pytest.approx(rotors * thrust_max)
    assert s.thrust_to_weight == pytest.approx(rotors * thrust_max / (s.moving_mass * G))
    spec_limits = {j.name: j for j in robot.spec.skeleton_joints} | {
        j.name: j for r in robot.spec.rotors for j in r.vectoring_joints
    }
    for j in s.joints:
        entry = spec_limits[j.name]
        assert (j.rated_torque, j.peak_torque, j.velocity) == (
            entry.rated_torque,
            entry.peak_torque,
            entry.velocity,
        )
        assert j.position_min < 0 < j.position_max
        assert (j.kind == "vectoring") == (j.rotor is not None)
    assert all(r.thrust_min == 0.0 and r.thrust_max == thrust_max for r in s.rotors)


def test_dynarm3_is_the_papers_robot() -> None:
    """Table II of the paper: 2.0 + 2 x 0.78 + 3 x 1.1 kg plus the gimbals; 3 x 38 N."""
    s = summarize_robot(RobotModel.from_file(ROBOT_FILES["dynarm3"]))
    assert s.moving_mass + s.fixed_base_mass == pytest.approx(7.46, abs=1e-3)
    assert s.thrust_to_weight == pytest.approx(114.0 / (6.460001 * G), rel=1e-6)


def test_robots_json_lists_every_builtin(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    assert (
        [r["name"] for r in doc["robots"]]
        == builtin_robot_names()
        == ["dragon4", "dynarm3", "dynarm4x2"]
    )
    assert doc["units"]["moving_mass"] == "kg" and doc["units"]["thrust_max"] == "N"
    d3 = doc["robots"][1]
    ref = summarize_robot(RobotModel.from_file(ROBOT_FILES["dynarm3"]))
    assert d3["thrust_to_weight"] == pytest.approx(ref.thrust_to_weight)
    assert d3["skeleton_joints"] == list(ref.skeleton_joints)
    assert [r["name"] for r in d3["rotors"]] == ["thrust1", "thrust2", "thrust3"]


def test_robots_table_fits_80_columns(
    capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("COLUMNS", "80")
    assert main(["robots"]) == 0
    out = capsys.readouterr().out
    assert all(len(line) <= 80 for line in out.splitlines())
    overview = next(ln for ln in out.splitlines() if ln.strip().startswith("dynarm3 "))
    assert overview.split() == ["dynarm3", "6", "+", "6", "3", "0", "…", "38", "6.460", "1.80"]
    for text in ("thrust/weight", "mass [kg]", "rated [N·m]", "velocity [rad/s]", "σ [m]"):
        assert text in out
    assert "gimbal2_pitch" in out and "tilts thrust2" in out and "-0.0156" in out


def test_robots_of_a_file_and_an_unknown_name(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["robots", str(ROBOT_FILES["dynarm4x2"].parent), "--json"]) == 0
    assert [r["name"] for r in json.loads(capsys.readouterr().out)["robots"]] == ["dynarm4x2"]
    assert main(["robots", "nosuch"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1
    assert err[0].startswith("dynarm: error: nosuch: no such robot file or built-in robot")
    assert "dragon4, dynarm3, dynarm4x2" in err[0]


# -- dynarm init ---------------------------------------------------------------------------------

EXPECTED_FILES = {
    "README.txt",
    "my_robot_swing.yaml",
    "robots/my_robot/robot.yaml",
    "robots/my_robot/my_robot.urdf",
    "samples/robot_run.bag",
    "scenarios/fig5_case_A.yaml",
    "scenarios/fig5_case_B.yaml",
    "scenarios/fig5_case_C.yaml",
    "scenarios/fig5_case_D.yaml",
    "scenarios/fig8_figure_eight.yaml",
    "scenarios/fig8_realism.yaml",
    "scenarios/dynarm4x2_swing.yaml",
    "scenarios/flight_hover.yaml",
    "scenarios/flight_swing.yaml",
    "scenarios/sweeps/ci_gate.yaml",
    "scenarios/sweeps/ci_sweep.yaml",
    "scenarios/sweeps/flight_mismatch_sweep.yaml",
    "scenarios/sweeps/paper_weight_sweep.yaml",
    "scenarios/sweeps/speed_sweep.yaml",
}


def _files(folder: Path) -> dict[str, bytes]:
    return {
        p.relative_to(folder).as_posix(): p.read_bytes() for p in folder.rglob("*") if p.is_file()
    }


@pytest.fixture
def starter_dir(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> Path:
    target = tmp_path / "mine"
    assert main(["init", str(target)]) == 0
    out = capsys.readouterr().out
    assert f"19 files in {target}" in out
    return target


def test_init_writes_the_starter_set(starter_dir: Path) -> None:
    files = _files(starter_dir)
    assert set(files) == EXPECTED_FILES
    for rel, content in files.items():
        if rel.startswith("scenarios/"):
            assert content == (scenarios_dir() / rel.removeprefix("scenarios/")).read_bytes()
    readme = files["README.txt"].decode()
    for command in (
        "dynarm plan my_robot_swing.yaml",
        "dynarm sweep",
        "dynarm tune",
        "dynarm info",
    ):
        assert command in readme
    assert "{version}" not in readme


def test_robot_template_is_dynarm3_with_every_key_explained(starter_dir: Path) -> None:
    robot_dir = starter_dir / "robots" / "my_robot"
    spec = load_robot_spec(robot_dir / "robot.yaml")
    builtin = load_robot_spec(builtin_robot_file("dynarm3"))  # type: ignore[arg-type]
    assert (spec.name, spec.urdf) == ("my_robot", "my_robot.urdf")
    assert spec.model_copy(update={"name": "dynarm3", "urdf": "dynarm3.urdf"}) == builtin
    text = (robot_dir / "robot.yaml").read_text()
    lines = text.splitlines()

    def keys(node: Any) -> set[str]:
        if isinstance(node, dict):
            return set(node) | {k for v in node.values() for k in keys(v)}
        if isinstance(node, list):
            return {k for v in node for k in keys(v)}
        return set()

    for key in keys(yaml.safe_load(text)):
        i = next(i for i, ln in enumerate(lines) if re.search(rf"(^|[\s{{,-]){key}:", ln))
        explained = "#" in lines[i] or lines[i - 1].lstrip().startswith("#")
        assert explained, f"robot.yaml key {key} (line {i + 1}) has no comment"
    urdf = (robot_dir / "my_robot.urdf").read_text()
    assert '<robot name="my_robot">' in urdf and "do not edit" not in urdf


def test_init_scenario_on_the_template_plans_out_of_the_box(
    starter_dir: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(starter_dir)
    assert "robot: robots/my_robot" in Path("my_robot_swing.yaml").read_text()
    assert main(["plan", "my_robot_swing.yaml"]) == 0
    summary = json.loads(Path("out/my_robot_swing/plan/summary.json").read_text())
    # the template is dynarm3: the Fig. 5/6 task with case C weights gives the paper suite's peaks
    assert summary["robot_name"] == "my_robot"
    assert summary["rotors"]["thrust3"]["max_thrust"] == pytest.approx(27.7, abs=0.05)
    assert main(["robots", "robots/my_robot", "--json"]) == 0
    capsys.readouterr()


def test_init_never_overwrites(starter_dir: Path, capsys: pytest.CaptureFixture[str]) -> None:
    edited = starter_dir / "robots" / "my_robot" / "robot.yaml"
    edited.write_text("name: edited\n")
    before = _files(starter_dir)
    assert main(["init", str(starter_dir)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "already exists; dynarm init never overwrites (use --force" in err[0]
    assert str(starter_dir / "scenarios") in err[0]
    assert _files(starter_dir) == before
    assert main(["init", str(starter_dir), "--force"]) == 0
    assert edited.read_text().startswith("# A dynarm robot file")


def test_init_refuses_a_file_in_the_way(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    target = tmp_path / "mine"
    target.mkdir()
    (target / "robots").write_text("not a folder")
    assert main(["init", str(target), "--force"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"{target / 'robots'}: exists and is not a directory" in err[0]
    assert sorted(p.name for p in target.iterdir()) == ["robots"]  # nothing written
    as_file = tmp_path / "file"
    as_file.write_text("x")
    with pytest.raises(OutputExistsError, match="exists and is not a directory"):
        write_starter_set(as_file)


def test_init_leaves_no_half_written_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = {"n": 0}
    real = Path.write_bytes

    def failing_write(self: Path, data: bytes) -> int:
        calls["n"] += 1
        if calls["n"] == 5:
            real(self, data[: len(data) // 2])
            raise OSError(28, "No space left on device")
        return real(self, data)

    monkeypatch.setattr(Path, "write_bytes", failing_write)
    target = tmp_path / "mine"
    # a full disk is one line naming the file (issue 12), not a bare OSError
    with pytest.raises(
        OutputWriteError,
        match=r"mine/\S+: cannot be written: No space left on device \(ENOSPC\); "
        r"nothing was written to it$",
    ):
        write_starter_set(target)
    expected = {f.path.as_posix(): f.content for f in starter_files()}
    written = _files(target)
    assert len(written) == 4  # the four before the failure, each whole; no temporary file left
    assert all(expected[rel] == content for rel, content in written.items())
