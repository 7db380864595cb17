"""Robot description files: xacro expansion, its errors, the URDF tree, locked joints, robot.yaml keys."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from dynarm_cli.errors import RobotModelError
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.model.robot_spec import load_robot_spec
from dynarm_cli.model.urdf_tree import dynamics_urdf, parse_urdf_tree
from dynarm_cli.model.xacro_file import load_robot_description, parse_xacro_args
from tests.conftest import ONE_LINK_URDF, ONE_LINK_YAML, ROBOT_FILES, ROOT

ARM_XACRO = ROOT / "tests" / "data" / "rotor_arm" / "rotor_arm.urdf.xacro"
NS = 'xmlns:xacro="http://www.ros.org/wiki/xacro"'


def _write(tmp_path: Path, name: str, text: str) -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_xacro_file_expands_with_args() -> None:
    desc = load_robot_description(ARM_XACRO, {"n_links": "2", "max_thrust": "25"})
    assert desc.expanded and desc.xacro_args == (("n_links", "2"), ("max_thrust", "25"))
    tree = parse_urdf_tree(desc.urdf_xml, str(ARM_XACRO))
    assert [j.name for j in tree.joints if j.name.startswith("rotor")] == ["rotor1", "rotor2"]
    assert tree.joint("rotor2").upper == 25.0 and tree.joint("rotor2").axis == (0.0, 0.0, -1.0)
    assert tree.root == "root" and desc.warnings == ()


def test_plain_urdf_is_read_as_is() -> None:
    path = ROBOT_FILES["dynarm3"].parent / "dynarm3.urdf"
    desc = load_robot_description(path)
    assert not desc.expanded and desc.urdf_xml == path.read_text()


def test_a_xacro_namespace_marks_a_xacro_file(tmp_path: Path) -> None:
    text = (
        f'<robot {NS} name="r"><xacro:property name="m" value="2"/><link name="l${{m}}"/></robot>'
    )
    desc = load_robot_description(_write(tmp_path, "r.urdf", text))
    assert desc.expanded and 'name="l2"' in desc.urdf_xml


def test_xacro_warnings_are_captured_not_printed(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    text = f'<robot {NS} name="r"><xacro:property name="m" value="2" bogus="1"/><link name="a"/></robot>'
    desc = load_robot_description(_write(tmp_path, "r.xacro", text))
    assert capsys.readouterr().err == ""
    assert any("unknown attribute" in w and "bogus" in w for w in desc.warnings)


def test_parse_xacro_args() -> None:
    assert parse_xacro_args(["n_links:=3", "name:=a:=b", "empty:="]) == {
        "n_links": "3",
        "name": "a:=b",
        "empty": "",
    }


@pytest.mark.parametrize(
    ("items", "pattern"),
    [
        (["n_links=3"], r"--arg n_links=3: not a xacro argument \(allowed: NAME:=VALUE"),
        (["3x:=1"], r"--arg 3x:=1: not a xacro argument"),
        (["a:=1", "a:=2"], r"--arg a:=2: argument a given twice"),
    ],
)
def test_bad_xacro_args(items: list[str], pattern: str) -> None:
    with pytest.raises(RobotModelError, match=pattern):
        parse_xacro_args(items)


_XACRO_ERRORS = {
    "undefined_property": (
        f'<robot {NS} name="r"><link name="l${{foo}}"/></robot>',
        r"r.xacro: xacro: name 'foo' is not defined when evaluating expression 'foo'$",
    ),
    "unset_arg": (
        f'<robot {NS} name="r"><link name="$(arg zz)"/></robot>',
        r"r.xacro: xacro: Undefined substitution argument zz",
    ),
    "missing_include": (
        f'<robot {NS} name="r"><xacro:include filename="nothere.xacro"/></robot>',
        r"r.xacro: xacro: No such file or directory: .*nothere.xacro",
    ),
    "bad_xml": (
        f'<robot {NS} name="r"><link name="a"></robot>',
        r"r.xacro: xacro: not well-formed XML: mismatched tag: line 1",
    ),
    "bad_xml_in_include": (
        f'<robot {NS} name="r"><xacro:include filename="bad.xacro"/></robot>',
        r"r.xacro: xacro: not well-formed XML \(in .*bad.xacro\): mismatched tag",
    ),
    "error_in_macro": (
        f'<robot {NS} name="r"><xacro:macro name="mod" params="i"><link name="l${{i/0}}"/>'
        '</xacro:macro><xacro:mod i="1"/></robot>',
        r"r.xacro: xacro: division by zero .* \(in macro mod\)",
    ),
    "error_in_include": (
        f'<robot {NS} name="r"><xacro:include filename="inc.xacro"/></robot>',
        r"r.xacro: xacro: name 'nope' is not defined .*\(in file .*inc.xacro\)",
    ),
    "ros_find": (
        f'<robot {NS} name="r"><xacro:include filename="$(find dragon)/urdf/x.xacro"/></robot>',
        r"r.xacro: xacro: substitution args not supported",
    ),
}


@pytest.mark.parametrize("case", sorted(_XACRO_ERRORS))
def test_xacro_errors_are_one_line_robot_errors(tmp_path: Path, case: str) -> None:
    text, pattern = _XACRO_ERRORS[case]
    _write(tmp_path, "bad.xacro", '<robot name="b"><link name="x"></robot>')
    _write(tmp_path, "inc.xacro", f'<robot {NS}><link name="${{nope}}"/></robot>')
    path = _write(tmp_path, "r.xacro", text)
    with pytest.raises(RobotModelError, match=pattern) as info:
        load_robot_description(path)
    assert "\n" not in str(info.value) and str(info.value).startswith(str(path))


def test_an_undeclared_xacro_arg_is_an_error() -> None:
    with pytest.raises(
        RobotModelError,
        match=r"rotor_arm.urdf.xacro: xacro argument n_link is not declared by an <xacro:arg> "
        r"of the file \(allowed: link_length, max_thrust, n_links\)",
    ):
        load_robot_description(ARM_XACRO, {"n_link": "3"})


def test_missing_file_directory_and_args_for_plain_urdf(tmp_path: Path) -> None:
    with pytest.raises(RobotModelError, match=r"nothere.xacro: file not found"):
        load_robot_description(tmp_path / "nothere.xacro")
    with pytest.raises(RobotModelError, match=r"is a directory, not a robot description file"):
        load_robot_description(tmp_path)
    plain = ROBOT_FILES["dynarm3"].parent / "dynarm3.urdf"
    with pytest.raises(
        RobotModelError, match=r"xacro arguments n given, but the file is plain URDF"
    ):
        load_robot_description(plain, {"n": "1"})
    binary = tmp_path / "x.urdf"
    binary.write_bytes(b"\xff\xfe<robot/>")
    with pytest.raises(RobotModelError, match=r"x.urdf: cannot read"):
        load_robot_description(binary)


# -- the URDF tree and the URDF the engines load ----------------------------------------------

_J = '<joint name="j" type="revolute"><parent link="a"/><child link="b"/>{}</joint>'
_TREE_ERRORS = {
    "xml": ("<robot><link name='a'></robot>", r"t.urdf: not well-formed XML: mismatched tag"),
    "root_tag": ("<sdf/>", r"top-level element is <sdf>, not <robot>"),
    "no_link": ("<robot/>", r"t.urdf: no <link>"),
    "unnamed": ('<robot><link name="a"/><joint type="fixed"/></robot>', r"a <joint> has no name"),
    "type": (
        '<robot><link name="a"/><link name="b"/><joint name="j" type="ball"><parent link="a"/>'
        '<child link="b"/></joint></robot>',
        r"joint j: type 'ball' unknown \(allowed: revolute, continuous",
    ),
    "no_child": (
        '<robot><link name="a"/><joint name="j" type="fixed"><parent link="a"/></joint></robot>',
        r"joint j: no <child link=…>",
    ),
    "undefined_link": (
        '<robot><link name="a"/>' + _J.format("") + "</robot>",
        r"joint j: link b is not defined",
    ),
    "two_parents": (
        '<robot><link name="a"/><link name="b"/><link name="c"/>'
        + _J.format("")
        + '<joint name="k" type="fixed"><parent link="c"/><child link="b"/></joint></robot>',
        r"joint k: link b has two parents",
    ),
    "two_roots": (
        '<robot><link name="a"/><link name="b"/><link name="c"/>' + _J.format("") + "</robot>",
        r"2 root links \(a, c\); a robot is one tree",
    ),
    "limit_number": (
        '<robot><link name="a"/><link name="b"/>' + _J.format('<limit lower="x"/>') + "</robot>",
        r"joint j: lower='x' is not a number",
    ),
    "limit_finite": (
        '<robot><link name="a"/><link name="b"/>' + _J.format('<limit upper="inf"/>') + "</robot>",
        r"joint j: upper='inf' is not finite",
    ),
    "axis": (
        '<robot><link name="a"/><link name="b"/>' + _J.format('<axis xyz="0 1"/>') + "</robot>",
        r"joint j: <axis xyz='0 1'> is not three numbers",
    ),
    "m_f_rate": (
        '<robot><m_f_rate value="big"/><link name="a"/></robot>',
        r"<m_f_rate>: value='big' is not a number",
    ),
}


@pytest.mark.parametrize("case", sorted(_TREE_ERRORS))
def test_urdf_tree_errors(case: str) -> None:
    text, pattern = _TREE_ERRORS[case]
    with pytest.raises(RobotModelError, match=pattern):
        parse_urdf_tree(text, "t.urdf")


def test_dynamics_urdf_welds_locked_joints_and_drops_geometry() -> None:
    desc = load_robot_description(ARM_XACRO, {"n_links": "2"})
    assert "package://" in desc.urdf_xml
    xml = dynamics_urdf(desc.urdf_xml, ["rotor1", "rotor2"], "arm")
    tree = parse_urdf_tree(xml, "arm")
    assert tree.joint("rotor1").type == tree.joint("rotor2").type == "fixed"
    assert tree.joint("gimbal1_roll").type == "revolute"
    assert "package://" not in xml and "<visual" not in xml


@pytest.mark.parametrize(
    ("locked", "pattern"),
    [
        (["rotor9"], r"arm: locked joint rotor9 is not a joint of the file"),
        (["ee_mount"], r"arm: locked joint ee_mount is of type 'fixed', not a movable joint"),
    ],
)
def test_dynamics_urdf_errors(locked: list[str], pattern: str) -> None:
    desc = load_robot_description(ARM_XACRO, {"n_links": "2"})
    with pytest.raises(RobotModelError, match=pattern):
        dynamics_urdf(desc.urdf_xml, locked, "arm")


# -- robot.yaml: urdf may be xacro, xacro_args, locked_joints ---------------------------------


def _arm_yaml(tmp_path: Path, extra: str = "", args: str = "{n_links: 2}") -> Path:
    folder = tmp_path / "robot"
    folder.mkdir(exist_ok=True)
    text = f"""name: arm
urdf: {os.path.relpath(ARM_XACRO, folder)}
xacro_args: {args}
end_effector_frame: ee
skeleton_joints:
  - {{name: joint1_yaw, rated_torque: 20, peak_torque: 60, velocity: 10}}
  - {{name: joint1_pitch, rated_torque: 20, peak_torque: 60, velocity: 10}}
  - {{name: joint2_yaw, rated_torque: 20, peak_torque: 60, velocity: 10}}
  - {{name: joint2_pitch, rated_torque: 20, peak_torque: 60, velocity: 10}}
locked_joints: [rotor1, rotor2]
rotors:
  - name: thrust1
    frame: thrust1
    thrust_min: 0.0
    thrust_max: 30.0
    sigma: 0.0156
    vectoring_joints:
      - {{name: gimbal1_roll, rated_torque: 3, peak_torque: 3, velocity: 6}}
      - {{name: gimbal1_pitch, rated_torque: 3, peak_torque: 3, velocity: 6}}
  - name: thrust2
    frame: thrust2
    thrust_min: 0.0
    thrust_max: 30.0
    sigma: -0.0156
    vectoring_joints:
      - {{name: gimbal2_roll, rated_torque: 3, peak_torque: 3, velocity: 6}}
      - {{name: gimbal2_pitch, rated_torque: 3, peak_torque: 3, velocity: 6}}
{extra}"""
    path = folder / "robot.yaml"
    path.write_text(text)
    return path


def test_robot_file_names_a_xacro_file(tmp_path: Path) -> None:
    robot = RobotModel.from_file(_arm_yaml(tmp_path))
    assert robot.nq == 8 and robot.description.expanded
    assert robot.urdf_path == ARM_XACRO


def test_xacro_args_in_yaml_are_strings(tmp_path: Path) -> None:
    spec = load_robot_spec(_arm_yaml(tmp_path, args="{n_links: 2, link_length: 0.5, flag: true}"))
    assert spec.xacro_args == {"n_links": "2", "link_length": "0.5", "flag": "true"}


@pytest.mark.parametrize(
    ("args", "extra", "pattern"),
    [
        (
            "{3x: 1}",
            "",
            r"robot.yaml: xacro_args: xacro argument name '3x' is not an identifier$",
        ),
        ("{n_links: [1]}", "", r"robot.yaml: xacro_args.n_links: must be a string, got a list"),
        ("{n_links: 2}", "", None),
    ],
)
def test_bad_xacro_args_in_yaml(tmp_path: Path, args: str, extra: str, pattern: str | None) -> None:
    path = _arm_yaml(tmp_path, extra=extra, args=args)
    if pattern is None:
        assert load_robot_spec(path).xacro_args == {"n_links": "2"}
        return
    with pytest.raises(RobotModelError, match=pattern):
        load_robot_spec(path)


def test_bad_locked_joints(tmp_path: Path) -> None:
    path = _arm_yaml(tmp_path)
    text = path.read_text()
    path.write_text(
        text.replace("locked_joints: [rotor1, rotor2]", "locked_joints: [rotor1, joint1_yaw]")
    )
    with pytest.raises(RobotModelError, match=r"joint listed more than once: joint1_yaw"):
        load_robot_spec(path)
    path.write_text(text.replace("locked_joints: [rotor1, rotor2]", "locked_joints: [rotor-1]"))
    with pytest.raises(
        RobotModelError,
        match=r"robot.yaml: locked_joints: joint name 'rotor-1' is not an identifier$",
    ):
        load_robot_spec(path)
    path.write_text(
        text.replace("locked_joints: [rotor1, rotor2]", "locked_joints: [rotor1, rotor7]")
    )
    with pytest.raises(
        RobotModelError,
        match=r"rotor_arm.urdf.xacro: locked joint rotor7 is not a joint of the file",
    ):
        RobotModel.from_file(path)


def test_robot_file_errors_for_the_urdf_key(tmp_path: Path) -> None:
    (tmp_path / "onelink.urdf").write_text(ONE_LINK_URDF)
    path = tmp_path / "robot.yaml"
    path.write_text(ONE_LINK_YAML.replace("urdf: onelink.urdf", "urdf: ."))
    with pytest.raises(RobotModelError, match=r"robot.yaml: urdf: is a directory: "):
        RobotModel.from_file(path)
    path.write_text(ONE_LINK_YAML + "xacro_args: {n: 1}\n")
    with pytest.raises(
        RobotModelError, match=r"onelink.urdf: xacro arguments n given, but the file is plain URDF"
    ):
        RobotModel.from_file(path)
