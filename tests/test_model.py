"""Robot model: files, joint/rotor bookkeeping, RNEA and the thrust map B(q)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.errors import RobotModelError
from dynarm_cli.model.dynamics import compute_dynamics_terms
from dynarm_cli.model.robot import RobotModel
from tests.conftest import ROBOT_FILES, ROOT


def _random_q(robot: RobotModel, rng: np.random.Generator) -> np.ndarray:
    return rng.uniform(0.8 * robot.q_lower, 0.8 * robot.q_upper)


def test_generated_robot_files_are_up_to_date() -> None:
    spec = importlib.util.spec_from_file_location("gen", ROOT / "robots" / "generate.py")
    assert spec is not None and spec.loader is not None
    gen = importlib.util.module_from_spec(spec)
    sys.modules["gen"] = gen
    spec.loader.exec_module(gen)
    for params in gen.ROBOTS:
        urdf, yaml_text = gen.build(params)
        folder = ROOT / "robots" / params.name
        assert (folder / f"{params.name}.urdf").read_text() == urdf
        assert (folder / "robot.yaml").read_text() == yaml_text


def test_paper_robot_matches_table_ii(dynarm3: RobotModel) -> None:
    r = dynarm3
    assert (r.nq, r.nr) == (12, 3)
    assert r.rotor_names == ("thrust1", "thrust2", "thrust3")
    assert len(r.skeleton_joints) == 6 and len(r.vectoring_joints) == 6
    # straight arm along +x is 1.9 m long
    data = r.model.createData()
    pin.forwardKinematics(r.model, data, r.neutral())
    ee = pin.updateFramePlacement(r.model, data, r.ee_frame_id).translation
    np.testing.assert_allclose(ee, [1.9, 0.0, 0.0], atol=1e-12)
    # moving mass: root module's yaw output 1.0 + 2 link modules 0.78 + 3 × (1.1 link + 0.2 gimbal)
    assert pin.computeTotalMass(r.model) == pytest.approx(1.0 + 2 * 0.78 + 3 * 1.3, abs=1e-5)
    assert r.torque_peak[r.index["joint1_pitch"]] == 60.0
    assert r.torque_peak[r.index["joint2_pitch"]] == 56.0
    assert r.torque_rated[r.index["joint3_yaw"]] == 20.0
    np.testing.assert_array_equal(r.thrust_max, [38.0, 38.0, 38.0])
    assert list(np.sign(r.sigma)) == [1.0, -1.0, 1.0]
    assert r.rotors[1].gimbal_axes == ("x", "y")


def test_second_robot_is_general(dynarm4x2: RobotModel) -> None:
    r = dynarm4x2
    assert (r.nq, r.nr) == (16, 8)
    assert r.rotor_names == tuple(f"thrust{i}" for i in range(1, 9))
    assert all(rotor.gimbal_axes == ("x",) for rotor in r.rotors)
    parents = [r.model.frames[rotor.parent_frame_id].name for rotor in r.rotors]
    assert parents == ["link1", "link1", "link2", "link2", "link3", "link3", "link4", "link4"]


def test_rotor_order_is_as_written_not_sorted(tmp_path: Path) -> None:
    src = ROBOT_FILES["dynarm3"].parent
    text = (src / "robot.yaml").read_text()
    blocks = text.split("  - name: ")
    head, rotors = blocks[0], blocks[1:]
    reordered = head + "".join("  - name: " + b for b in [rotors[2], rotors[0], rotors[1]])
    (tmp_path / "robot.yaml").write_text(
        reordered.replace("urdf: dynarm3.urdf", f"urdf: {src}/dynarm3.urdf")
    )
    r = RobotModel.from_file(tmp_path / "robot.yaml")
    assert r.rotor_names == ("thrust3", "thrust1", "thrust2")
    assert list(np.sign(r.sigma)) == [1.0, 1.0, -1.0]


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        (lambda t: t.replace("urdf: dynarm3.urdf", "urdf: missing.urdf"), "urdf: file not found"),
        (lambda t: t.replace("end_effector_frame: ee", "end_effector_frame: nope"), "frame 'nope'"),
        (
            lambda t: t.replace("end_effector_frame: ee", "end_effector_frame: thrust1"),
            "moved by the thrust-vectoring joint gimbal1_roll",
        ),
        (lambda t: t.replace("name: joint3_pitch", "name: joint9_pitch"), "joint9_pitch"),
        (
            lambda t: t.replace("thrust_min: 0.0", "thrust_min: 50.0", 1),
            "thrust_min 50.0 > thrust_max",
        ),
        (lambda t: t.replace("sigma: 0.0156", "sigmaa: 0.0156", 1), "unknown key"),
        (
            lambda t: t.replace(
                "rated_torque: 20, peak_torque: 60", "rated_torque: 70, peak_torque: 60", 1
            ),
            "rated_torque 70",
        ),
        (
            lambda t: (
                t
                + "  - name: thrust1\n    frame: thrust1\n    thrust_min: 0\n    thrust_max: 1\n    sigma: 0\n"
            ),
            "rotor listed more than once",
        ),
        (lambda t: "[1, 2", "not valid YAML"),
        (lambda t: t + "name: again\n", r"not valid YAML: .*found duplicate key 'name'"),
    ],
)
def test_bad_robot_files(tmp_path: Path, edit: object, match: str) -> None:
    src = ROBOT_FILES["dynarm3"].parent
    (tmp_path / "dynarm3.urdf").write_text((src / "dynarm3.urdf").read_text())
    assert callable(edit)
    (tmp_path / "robot.yaml").write_text(edit((src / "robot.yaml").read_text()))
    with pytest.raises(RobotModelError, match=match):
        RobotModel.from_file(tmp_path / "robot.yaml")


def test_missing_robot_file(tmp_path: Path) -> None:
    with pytest.raises(
        RobotModelError, match=r"nope\.yaml: file not found \(allowed: path to a robot YAML"
    ):
        RobotModel.from_file(tmp_path / "nope.yaml")


def test_rnea_matches_crba_and_nonlinear_effects(robot: RobotModel) -> None:
    rng = np.random.default_rng(1)
    data = robot.model.createData()
    for _ in range(5):
        q = _random_q(robot, rng)
        qd, qdd = rng.normal(size=robot.nq), rng.normal(size=robot.nq)
        terms = compute_dynamics_terms(robot, data, q, qd, qdd)
        M = pin.crba(robot.model, robot.model.createData(), q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(robot.model, robot.model.createData(), q, qd)
        np.testing.assert_allclose(terms.rnea, M @ qdd + h, atol=1e-10)


def test_thrust_map_matches_finite_differences(robot: RobotModel) -> None:
    """B[:, i] = ∂p_i/∂q · z_i + σ_i ∂θ_i/∂q · z_i, by central differences of rotor poses."""
    rng = np.random.default_rng(2)
    model, data = robot.model, robot.model.createData()
    eps = 1e-6
    for _ in range(3):
        q = _random_q(robot, rng)
        B = compute_dynamics_terms(
            robot, data, q, np.zeros(robot.nq), np.zeros(robot.nq)
        ).thrust_map
        B_fd = np.zeros_like(B)
        pin.framesForwardKinematics(model, data, q)
        poses = [data.oMf[r.frame_id].copy() for r in robot.rotors]
        for j in range(robot.nq):
            dq = np.zeros(robot.nq)
            dq[j] = eps
            pin.framesForwardKinematics(model, data, q + dq)
            plus = [data.oMf[r.frame_id].copy() for r in robot.rotors]
            pin.framesForwardKinematics(model, data, q - dq)
            minus = [data.oMf[r.frame_id].copy() for r in robot.rotors]
            for i, rotor in enumerate(robot.rotors):
                z = poses[i].rotation[:, 2]
                dp = (plus[i].translation - minus[i].translation) / (2 * eps)
                dtheta = pin.log3(minus[i].rotation.T @ plus[i].rotation) / (2 * eps)
                B_fd[j, i] = dp @ z + rotor.sigma * (poses[i].rotation @ dtheta) @ z
        np.testing.assert_allclose(B, B_fd, atol=1e-7)


def test_posture_rejects_unknown_joint_and_limits(dynarm3: RobotModel) -> None:
    with pytest.raises(RobotModelError, match="unknown joint"):
        dynarm3.posture({"elbow": 0.1})
    with pytest.raises(RobotModelError, match="outside the joint limits"):
        dynarm3.posture({"joint1_pitch": 3.0})
