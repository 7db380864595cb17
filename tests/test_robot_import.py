"""`dynarm robot import` as a library: the jsk_aerial_robot convention, its errors, the engines.

The robots are tests/data/rotor_arm/rotor_arm.urdf.xacro (one macro per link module, included
from a second file) with 2, 3 and 4 links; the error branches use a small URDF edited per case.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.errors import RobotModelError
from dynarm_cli.model.dynamics import compute_dynamics_terms
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.model.robot_import import DEFAULT_MOMENT_RATIO, RobotImport, import_robot
from dynarm_cli.model.robot_spec import load_robot_spec
from dynarm_cli.model.robot_yaml import render_robot_yaml
from dynarm_cli.sim.dart_sim import DartArm
from tests.conftest import ONE_LINK_URDF, ONE_LINK_YAML, ROBOT_FILES, ROOT

ARM_XACRO = ROOT / "tests" / "data" / "rotor_arm" / "rotor_arm.urdf.xacro"


def imported(tmp_path: Path, n_links: int, **kwargs: object) -> tuple[RobotImport, RobotModel]:
    """Import the n-link test arm, write its robot file, load it back."""
    out = tmp_path / f"arm{n_links}" / "robot.yaml"
    args = {"n_links": str(n_links), **kwargs.pop("args", {})}  # type: ignore[dict-item]
    result = import_robot(ARM_XACRO, out, xacro_args=args, **kwargs)  # type: ignore[arg-type]
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render_robot_yaml(result))
    return result, RobotModel.from_file(out)


@pytest.fixture(scope="module", params=[2, 3, 4])
def arm(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> RobotModel:
    return imported(tmp_path_factory.mktemp("arm"), request.param)[1]


# -- the convention, on the 2-, 3- and 4-link arms ---------------------------------------------


@pytest.mark.parametrize("n", [2, 3, 4])
def test_import_finds_rotors_vectoring_and_skeleton_joints(tmp_path: Path, n: int) -> None:
    result, robot = imported(tmp_path, n)
    spec = result.spec
    assert [j.name for j in spec.skeleton_joints] == [
        f"joint{i}_{axis}" for i in range(1, n + 1) for axis in ("yaw", "pitch")
    ]
    assert [r.name for r in spec.rotors] == [f"thrust{i}" for i in range(1, n + 1)]
    assert spec.locked_joints == tuple(f"rotor{i}" for i in range(1, n + 1))
    for i, rotor in enumerate(spec.rotors, start=1):
        assert [j.name for j in rotor.vectoring_joints] == [f"gimbal{i}_roll", f"gimbal{i}_pitch"]
        assert (rotor.thrust_min, rotor.thrust_max) == (0.0, 30.0)
        # odd rotors: axis +z (counter-clockwise from above), drag torque about -z
        assert rotor.sigma == pytest.approx(
            -DEFAULT_MOMENT_RATIO if i % 2 else DEFAULT_MOMENT_RATIO
        )
        assert [j.peak_torque for j in rotor.vectoring_joints] == [3.0, 3.0]
    assert all(j.rated_torque == j.peak_torque == 60.0 for j in spec.skeleton_joints)
    assert all(j.velocity == 10.0 for j in spec.skeleton_joints)
    assert spec.end_effector_frame == "ee"
    assert "fixed to the tip link" in result.end_effector_reason
    assert spec.xacro_args == {"n_links": str(n)}
    # the propellers are no degrees of freedom: 2 skeleton + 2 gimbal joints per link
    assert robot.nq == 4 * n and not any(name.startswith("rotor") for name in robot.joint_names)
    assert robot.rotor_names == tuple(f"thrust{i}" for i in range(1, n + 1))


def test_written_robot_file_reads_back_as_the_imported_spec(tmp_path: Path) -> None:
    result, _ = imported(tmp_path, 3)
    path = tmp_path / "arm3" / "robot.yaml"
    assert load_robot_spec(path) == result.spec
    text = path.read_text()
    comments = " ".join(line[2:] for line in text.splitlines() if line.startswith("# "))
    assert "rated_torque = peak_torque = effort [N·m]" in comments
    assert "end effector: link ee: fixed to the tip link link3" in comments
    assert "# rotor2: axis -z (clockwise seen from above), on link2" in text
    assert (path.parent / result.spec.urdf).resolve() == ARM_XACRO


def test_xacro_args_reach_the_model(tmp_path: Path) -> None:
    """link_length:=0.4 puts the end effector of the straight 3-link arm at 1.2 m."""
    for length in (0.5, 0.4):
        _, robot = imported(tmp_path / str(length), 3, args={"link_length": str(length)})
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, robot.neutral())
        np.testing.assert_allclose(
            data.oMf[robot.ee_frame_id].translation, [3 * length, 0, 0], atol=1e-12
        )


def test_rotor_frame_is_the_welded_thrust_link(arm: RobotModel) -> None:
    """thrust<N> sits 0.03 m above the gimbal axes, thrust along its +z."""
    data = arm.model.createData()
    pin.framesForwardKinematics(arm.model, data, arm.neutral())
    for rotor in arm.rotors:
        gimbal = arm.model.frames[rotor.frame_id].parentJoint
        offset = data.oMf[rotor.frame_id].translation - data.oMi[gimbal].translation
        np.testing.assert_allclose(offset, [0, 0, 0.03], atol=1e-12)


def test_moment_ratio_option_sets_sigma_magnitude(tmp_path: Path) -> None:
    result, _ = imported(tmp_path, 2, moment_ratio=0.02)
    assert [r.sigma for r in result.spec.rotors] == [-0.02, 0.02]
    assert "m = 0.02 m" in result.sigma_rule


def _variant(tmp_path: Path, text: str, name: str = "robot.urdf") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_jsk_m_f_rate_is_used_unless_a_moment_ratio_is_given(tmp_path: Path) -> None:
    src = _variant(
        tmp_path,
        BASE.replace('<robot name="mini">', '<robot name="mini">\n<m_f_rate value="-0.0172"/>'),
    )
    out = tmp_path / "robot.yaml"
    assert import_robot(src, out).spec.rotors[0].sigma == pytest.approx(-0.0172)
    assert "m_f_rate" in import_robot(src, out).sigma_rule
    assert import_robot(src, out, moment_ratio=0.01).spec.rotors[0].sigma == pytest.approx(-0.01)
    zero = _variant(
        tmp_path, BASE.replace('<robot name="mini">', '<robot name="mini"><m_f_rate value="0"/>')
    )
    assert math.copysign(1.0, import_robot(zero, out).spec.rotors[0].sigma) == 1.0


# -- engines: Pinocchio and DART load the same expanded, locked robot -------------------------


def test_dart_and_pinocchio_agree_on_the_imported_robot(arm: RobotModel) -> None:
    dart_arm = DartArm(arm, 1000.0)
    assert dart_arm.skeleton.getNumDofs() == arm.nq
    data = arm.model.createData()
    rng = np.random.default_rng(21)
    for _ in range(3):
        q = rng.uniform(0.8 * arm.q_lower, 0.8 * arm.q_upper)
        qd = rng.normal(size=arm.nq)
        dart_arm.set_state(q, qd)
        M = pin.crba(arm.model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        np.testing.assert_allclose(dart_arm.mass_matrix(), M, atol=1e-6)
        np.testing.assert_allclose(
            dart_arm.bias_forces(), pin.nonLinearEffects(arm.model, data, q, qd), atol=1e-6
        )
        lam = rng.uniform(0.0, arm.thrust_max)
        dart_arm.apply(np.zeros(arm.nq), lam)
        B = compute_dynamics_terms(arm, data, q, qd, np.zeros(arm.nq)).thrust_map
        np.testing.assert_allclose(dart_arm.external_generalized_forces(), B @ lam, atol=1e-6)


def test_model_reuses_the_expanded_description(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    result, _ = imported(tmp_path, 2)
    import dynarm_cli.model.robot as robot_module

    def no_second_run(*_: object, **__: object) -> None:
        raise AssertionError("xacro ran twice")

    monkeypatch.setattr(robot_module, "load_robot_description", no_second_run)
    robot = RobotModel(result.spec, tmp_path / "arm2" / "robot.yaml", result.description)
    assert robot.nq == 8
    assert DartArm(robot, 1000.0).skeleton.getNumDofs() == 8


def test_unlocked_rotor_joint_is_named(tmp_path: Path) -> None:
    """The issue's first try: a continuous rotor joint left in the dynamics."""
    result, _ = imported(tmp_path, 2)
    spec = result.spec.model_copy(update={"locked_joints": ("rotor1",)})
    with pytest.raises(
        RobotModelError,
        match=r"joint rotor2 \(JointModelRevoluteUnbounded\w*\) is not a 1-DoF revolute joint .*locked_joints",
    ):
        RobotModel(spec, tmp_path / "arm2" / "robot.yaml")


# -- a small URDF in the convention, edited once per error branch -----------------------------

_INERTIA = '<inertial><mass value="0.1"/><inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial>'
_LIM = '<limit lower="-1.5" upper="1.5" effort="5" velocity="4"/>'


def _l(name: str) -> str:
    return f'<link name="{name}">{_INERTIA}</link>'


def _j(
    name: str, jtype: str, parent: str, child: str, axis: str = "0 1 0", limit: str = _LIM
) -> str:
    return (
        f'<joint name="{name}" type="{jtype}"><parent link="{parent}"/><child link="{child}"/>'
        f'<origin xyz="0 0 0"/><axis xyz="{axis}"/>{limit}</joint>'
    )


ROTOR_LIMIT = '<limit lower="0" upper="20" effort="1" velocity="100"/>'
BASE = "\n".join(
    [
        '<robot name="mini">',
        _l("root"),
        _l("link1"),
        _l("g1"),
        _l("g1p"),
        _l("thrust1"),
        _l("ee"),
        _j("joint1_pitch", "revolute", "root", "link1"),
        _j("gimbal1_roll", "revolute", "link1", "g1", "1 0 0"),
        _j("gimbal1_pitch", "revolute", "g1", "g1p", "0 1 0"),
        _j("rotor1", "continuous", "g1p", "thrust1", "0 0 1", ROTOR_LIMIT),
        '<joint name="ee_mount" type="fixed"><parent link="link1"/><child link="ee"/>'
        '<origin xyz="0.5 0 0"/></joint>',
        "</robot>",
    ]
)


def test_the_small_robot_imports(tmp_path: Path) -> None:
    result = import_robot(_variant(tmp_path, BASE), tmp_path / "robot.yaml")
    assert [j.name for j in result.spec.skeleton_joints] == ["joint1_pitch"]
    assert result.spec.name == "mini"


def test_a_rotor_without_gimbal_sits_on_its_link(tmp_path: Path) -> None:
    """HYDRUS-style: rotor1 mounted on link1 directly, no vectoring joint; both engines agree."""
    rotor = _j("rotor1", "continuous", "g1p", "thrust1", "0 0 1", ROTOR_LIMIT)
    on_link = rotor.replace('"g1p"', '"link1"').replace('xyz="0 0 0"', 'xyz="0.3 0 0.05"')
    lines = [line for line in BASE.splitlines() if "gimbal1" not in line and 'name="g1' not in line]
    text = "\n".join(lines).replace(rotor, on_link)
    out = tmp_path / "robot.yaml"
    result = import_robot(_variant(tmp_path, text), out)
    assert result.spec.rotors[0].vectoring_joints == ()
    out.write_text(render_robot_yaml(result))
    robot = RobotModel.from_file(out)
    assert robot.nq == 1
    arm = DartArm(robot, 1000.0)
    data = robot.model.createData()
    q, qd, lam = np.array([0.4]), np.array([0.3]), np.array([7.0])
    arm.set_state(q, qd)
    arm.apply(np.zeros(1), lam)
    B = compute_dynamics_terms(robot, data, q, qd, np.zeros(1)).thrust_map
    # thrust 7 N at 0.3 m along the link, pitch about +y: moment -0.3 * 7 N·m
    np.testing.assert_allclose(B @ lam, [-2.1], atol=1e-12)
    np.testing.assert_allclose(arm.external_generalized_forces(), B @ lam, atol=1e-9)


def test_no_fixed_link_at_the_tip_picks_the_tip_link(tmp_path: Path) -> None:
    text = BASE.replace(_l("ee"), "").split('<joint name="ee_mount"')[0] + "</robot>"
    result = import_robot(_variant(tmp_path, text), tmp_path / "robot.yaml")
    assert result.spec.end_effector_frame == "link1"
    assert "no link is fixed to it" in result.end_effector_reason


def test_several_fixed_links_at_the_tip_are_named(tmp_path: Path) -> None:
    extra = (
        _l("camera")
        + '<joint name="camera_mount" type="fixed"><parent link="link1"/><child link="camera"/></joint>'
    )
    text = BASE.replace("</robot>", extra + "</robot>")
    result = import_robot(_variant(tmp_path, text), tmp_path / "robot.yaml")
    assert result.spec.end_effector_frame == "ee"
    assert "other fixed links: camera" in result.end_effector_reason


def test_ee_option_and_name_option(tmp_path: Path) -> None:
    result = import_robot(
        _variant(tmp_path, BASE), tmp_path / "robot.yaml", end_effector="link1", name="my_arm"
    )
    assert result.spec.end_effector_frame == "link1" and result.spec.name == "my_arm"
    assert "chosen by the user" in result.end_effector_reason


def test_robot_name_falls_back_to_the_file_stem(tmp_path: Path) -> None:
    src = _variant(tmp_path, BASE.replace('name="mini"', 'name="mini-arm"'), "arm-v2.urdf.xacro")
    assert import_robot(src, tmp_path / "robot.yaml").spec.name == "arm_v2"


_FREE = _l("box") + _j("free", "floating", "root", "box")
_CASES = {
    "floating": (
        BASE.replace("</robot>", _FREE + "</robot>"),
        r"joint free: type floating not supported",
    ),
    "planar": (
        BASE.replace("</robot>", _FREE.replace("floating", "planar") + "</robot>"),
        r"joint free: type planar not supported",
    ),
    "prismatic": (
        BASE.replace("</robot>", _FREE.replace("floating", "prismatic") + "</robot>"),
        r"joint free: type prismatic not supported",
    ),
    "continuous_not_rotor": (
        BASE.replace('"rotor1"', '"spinner1"'),
        r"joint spinner1: a continuous joint not named rotor<N>",
    ),
    "rotor_not_continuous": (
        BASE.replace('name="rotor1" type="continuous"', 'name="rotor1" type="revolute"'),
        r"joint rotor1: named like a rotor but of type revolute",
    ),
    "rotor_child": (
        BASE.replace('"thrust1"', '"propeller1"'),
        r"joint rotor1: child link is propeller1, not thrust1",
    ),
    "tilted_axis": (
        BASE.replace('axis xyz="0 0 1"', 'axis xyz="0 0.6 0.8"'),
        r"joint rotor1: axis \(0 0.6 0.8\) is not along ±z of thrust1",
    ),
    "zero_axis": (
        BASE.replace('axis xyz="0 0 1"', 'axis xyz="0 0 0"'),
        r"joint rotor1: axis \(0 0 0\) is not along ±z",
    ),
    "no_thrust_limit": (
        BASE.replace(ROTOR_LIMIT, ""),
        r"joint rotor1: no <limit lower=… upper=…> \(the convention: the rotor's thrust range",
    ),
    "negative_thrust": (
        BASE.replace('lower="0" upper="20"', 'lower="-5" upper="20"'),
        r"joint rotor1: thrust range <limit lower=-5 upper=20> \(allowed: 0 <= lower < upper",
    ),
    "empty_thrust_range": (
        BASE.replace('lower="0" upper="20"', 'lower="20" upper="20"'),
        r"joint rotor1: thrust range <limit lower=20 upper=20>",
    ),
    "joint_below_propeller": (
        BASE.replace(
            "</robot>", _l("blade") + _j("blade1", "revolute", "thrust1", "blade") + "</robot>"
        ),
        r"joint blade1: moves with propeller rotor1",
    ),
    "no_skeleton_link_name": (
        BASE.replace('"link1"', '"arm1"'),
        r"joint rotor1: no ancestor link named link<k>",
    ),
    "vectoring_moves_more": (
        BASE.replace("</robot>", _l("aux") + _j("aux_joint", "revolute", "g1", "aux") + "</robot>"),
        r"joint gimbal1_roll: between link1 and rotor1, it also moves joint aux_joint",
    ),
    "vectoring_axis": (
        BASE.replace(
            _j("gimbal1_roll", "revolute", "link1", "g1", "1 0 0"),
            _j("gimbal1_roll", "revolute", "link1", "g1", "-1 0 0"),
        ),
        r"joint gimbal1_roll: vectoring axis \(-1 0 0\) is not 1 0 0 \(roll\) or 0 1 0",
    ),
    "gimbal_order": (
        BASE.replace(
            _j("gimbal1_roll", "revolute", "link1", "g1", "1 0 0"),
            _j("gimbal1_roll", "revolute", "link1", "g1", "0 1 0"),
        ).replace(
            _j("gimbal1_pitch", "revolute", "g1", "g1p", "0 1 0"),
            _j("gimbal1_pitch", "revolute", "g1", "g1p", "1 0 0"),
        ),
        r"joints gimbal1_roll, gimbal1_pitch: gimbal axes y-x of rotor1 not supported",
    ),
    "duplicate_rotor_index": (
        BASE.replace(
            "</robot>",
            _l("thrust01")
            + _j("rotor01", "continuous", "link1", "thrust01", "0 0 1", ROTOR_LIMIT)
            + "</robot>",
        ),
        r"joints rotor1 and rotor01: two rotors with index 1|joints rotor01 and rotor1: two rotors",
    ),
    "rotor_on_rotor": (
        BASE.replace(
            '<parent link="g1p"/><child link="thrust1"/>',
            '<parent link="thrust2"/><child link="thrust1"/>',
        ).replace(
            "</robot>",
            _l("thrust2")
            + _j("rotor2", "continuous", "g1p", "thrust2", "0 0 1", ROTOR_LIMIT)
            + "</robot>",
        ),
        r"joint rotor2: a continuous joint between link1 and rotor1 \(only revolute vectoring",
    ),
    "no_skeleton_joint": (
        BASE.replace('name="joint1_pitch" type="revolute"', 'name="joint1_pitch" type="fixed"'),
        r"no skeleton joint: every revolute joint is a vectoring joint",
    ),
    "skeleton_branches": (
        BASE.replace(
            "</robot>", _l("link9") + _j("joint9_pitch", "revolute", "root", "link9") + "</robot>"
        ),
        r"the skeleton chain branches \(tip links link1, link9\): choose the end-effector frame",
    ),
    "no_effort": (
        BASE.replace(
            _j("joint1_pitch", "revolute", "root", "link1"),
            _j(
                "joint1_pitch",
                "revolute",
                "root",
                "link1",
                limit='<limit lower="-1" upper="1" velocity="4"/>',
            ),
        ),
        r"joint joint1_pitch \(skeleton\): <limit effort> missing \(allowed: > 0 N·m",
    ),
    "zero_velocity": (
        BASE.replace(
            _j("gimbal1_roll", "revolute", "link1", "g1", "1 0 0"),
            _j(
                "gimbal1_roll",
                "revolute",
                "link1",
                "g1",
                "1 0 0",
                '<limit lower="-1" upper="1" effort="2" velocity="0"/>',
            ),
        ),
        r"joint gimbal1_roll \(vectoring\): <limit velocity> 0 \(allowed: > 0 rad/s",
    ),
    "joint_name": (
        BASE.replace('"joint1_pitch"', '"joint-1"'),
        r"joint 'joint-1': name is not an identifier",
    ),
    "not_in_convention": (
        (ROBOT_FILES["dynarm3"].parent / "dynarm3.urdf").read_text(),
        r"no rotor: no continuous joint rotor<N> with child link thrust<N>",
    ),
}


@pytest.mark.parametrize("case", sorted(_CASES))
def test_unknown_or_mixed_conventions_are_one_line_errors(tmp_path: Path, case: str) -> None:
    text, pattern = _CASES[case]
    src = _variant(tmp_path, text)
    with pytest.raises(RobotModelError, match=pattern) as info:
        import_robot(src, tmp_path / "robot.yaml")
    assert str(info.value).startswith(f"{src}: ") and "\n" not in str(info.value)


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"end_effector": "nope"}, r"end-effector frame nope: no such link in the file"),
        (
            {"end_effector": "g1p"},
            r"end-effector frame g1p: moved by gimbal1_pitch, not a skeleton",
        ),
        ({"moment_ratio": -0.01}, r"moment ratio -0.01: allowed > 0 m"),
        ({"moment_ratio": float("nan")}, r"moment ratio nan: allowed > 0 m"),
        ({"name": "my-arm"}, r"robot name 'my-arm': not an identifier"),
    ],
)
def test_bad_options_are_errors(tmp_path: Path, kwargs: dict[str, object], pattern: str) -> None:
    with pytest.raises(RobotModelError, match=pattern):
        import_robot(_variant(tmp_path, BASE), tmp_path / "robot.yaml", **kwargs)  # type: ignore[arg-type]


def test_a_robot_that_does_not_load_is_not_imported(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import dynarm_cli.model.robot as robot_module

    def refuse(*_: object, **__: object) -> None:
        raise RobotModelError("x: refused")

    monkeypatch.setattr(robot_module.RobotModel, "__init__", refuse)
    with pytest.raises(
        RobotModelError, match=r"robot.urdf: the imported robot does not load: x: refused"
    ):
        import_robot(_variant(tmp_path, BASE), tmp_path / "robot.yaml")


def test_dart_refuses_a_rotor_frame_that_is_no_link(tmp_path: Path) -> None:
    (tmp_path / "onelink.urdf").write_text(ONE_LINK_URDF)
    path = tmp_path / "robot.yaml"
    path.write_text(ONE_LINK_YAML.replace("frame: rotor", "frame: pitch"))
    robot = RobotModel.from_file(path)
    with pytest.raises(
        RobotModelError, match=r"onelink.urdf: rotor frame pitch must be a URDF link in DART"
    ):
        DartArm(robot, 1000.0)
