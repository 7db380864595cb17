"""The floating-base model (model/floating.py): sizes, conventions and the rotor wrench maps."""

from __future__ import annotations

import copy
import pickle
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.errors import RobotModelError, ScenarioError
from dynarm_cli.model.dynamics import thrust_map_at
from dynarm_cli.model.floating import FlightModel
from dynarm_cli.model.robot import RobotModel
from tests.conftest import ONE_LINK_D, ONE_LINK_L, ONE_LINK_M, ROBOT_FILES

G = 9.81


def random_state(fm: FlightModel, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """A random configuration inside the joint limits and a random velocity."""
    rng = np.random.default_rng(seed)
    r = fm.robot
    lo, hi = np.maximum(r.q_lower, -2.0), np.minimum(r.q_upper, 2.0)
    qj = rng.uniform(lo, hi)
    if fm.base == "fixed":
        return fm.configuration(qj), rng.normal(size=fm.nv)
    q = fm.configuration(qj, rng.normal(size=3), rng.normal(size=4))
    return q, rng.normal(size=fm.nv)


def test_free_flyer_sizes_and_mass(dynarm3: RobotModel) -> None:
    fm = FlightModel(dynarm3)
    assert (fm.nq_config, fm.nv, fm.n_base, fm.n_joints) == (19, 18, 6, 12)
    assert fm.mass == pytest.approx(7.46, abs=1e-5)
    assert fm.hover_thrust() == pytest.approx(7.46 * G, abs=1e-4)
    fixed = FlightModel(dynarm3, "fixed")
    assert (fixed.nq_config, fixed.nv, fixed.n_base) == (12, 12, 0)


def test_fixed_base_reproduces_todays_b_exactly(robot: RobotModel) -> None:
    fm = FlightModel(robot, "fixed")
    for seed in range(5):
        q, v = random_state(fm, seed)
        terms = fm.compute(q, v)
        expected = thrust_map_at(robot, robot.model.createData(), q)
        assert np.array_equal(terms.thrust_map_axis, expected)
        rnea = pin.rnea(robot.model, robot.model.createData(), q, v, np.zeros(robot.nq))
        np.testing.assert_allclose(terms.bias, rnea, atol=1e-12)


def test_floating_joint_rows_equal_fixed_b(robot: RobotModel) -> None:
    """The rotor Jacobians in the rotor frame do not depend on the base pose."""
    fm, fixed = FlightModel(robot), FlightModel(robot, "fixed")
    for seed in range(5):
        q, v = random_state(fm, seed)
        terms = fm.compute(q, v)
        ref = fixed.compute(fm.joints(q), v[6:]).thrust_map_axis
        np.testing.assert_allclose(terms.thrust_map_axis[6:], ref, atol=1e-12)


def test_vector_map_along_the_rotor_axis_is_the_axis_map(robot: RobotModel) -> None:
    fm = FlightModel(robot)
    q, v = random_state(fm, 3)
    t = fm.compute(q, v)
    for i in range(fm.nr):
        col = t.thrust_map_vector[:, 3 * i : 3 * i + 3] @ t.rotor_axis_world[i]
        np.testing.assert_allclose(col, t.thrust_map_axis[:, i], atol=1e-12)


def test_vector_map_is_the_virtual_work_of_the_wrench(robot: RobotModel) -> None:
    """Column block i = ∂(f·p_i + σ f·θ_i)/∂v by central differences of the rotor poses."""
    fm = FlightModel(robot)
    q, v = random_state(fm, 4)
    t = fm.compute(q, v)
    data, eps = fm.model.createData(), 1e-6
    fd = np.zeros((fm.nv, 3 * fm.nr))
    for k in range(fm.nv):
        dv = np.zeros(fm.nv)
        dv[k] = eps
        poses = []
        for sign in (1.0, -1.0):
            pin.framesForwardKinematics(fm.model, data, pin.integrate(fm.model, q, sign * dv))
            poses.append([data.oMf[r.frame_id].copy() for r in fm.rotors])
        for i, rotor in enumerate(fm.rotors):
            lin = (poses[0][i].translation - poses[1][i].translation) / (2 * eps)
            rot = poses[1][i].rotation.T @ poses[0][i].rotation
            ang_world = poses[1][i].rotation @ pin.log3(rot) / (2 * eps)
            fd[k, 3 * i : 3 * i + 3] = lin + rotor.sigma * ang_world
    np.testing.assert_allclose(t.thrust_map_vector, fd, atol=1e-7)


def test_base_rows_are_the_newton_euler_wrench(robot: RobotModel) -> None:
    """Base rows of B f = [R_WBᵀ Σ f_i; R_WBᵀ Σ (σ_i f_i + (p_i − p_B) × f_i)]."""
    fm = FlightModel(robot)
    rng = np.random.default_rng(7)
    q, v = random_state(fm, 5)
    t = fm.compute(q, v)
    f = rng.normal(size=(fm.nr, 3))
    p_base, R_wb = fm.base_pose(q)
    force = f.sum(axis=0)
    moment = sum(
        r.sigma * f[i] + np.cross(t.rotor_pos_world[i] - p_base, f[i])
        for i, r in enumerate(fm.rotors)
    )
    gen = t.thrust_map_vector @ f.ravel()
    np.testing.assert_allclose(gen[:3], R_wb.T @ force, atol=1e-12)
    np.testing.assert_allclose(gen[3:6], R_wb.T @ moment, atol=1e-12)


def test_one_link_free_body_hover(one_link: RobotModel) -> None:
    """One link on a free base, at rest: base force rows of h = R_WBᵀ m g ẑ; the composite
    inertia of the base block has mass m; the rotor moment about the base origin is L × f."""
    fm = FlightModel(one_link)
    m_total = 1.0 + ONE_LINK_M + 2e-9
    assert fm.mass == pytest.approx(m_total)
    q = fm.configuration(np.array([0.0]))
    t = fm.compute(q, np.zeros(fm.nv))
    np.testing.assert_allclose(t.bias[:3], [0.0, 0.0, m_total * G], atol=1e-9)
    np.testing.assert_allclose(t.mass_matrix[:3, :3], m_total * np.eye(3), atol=1e-9)
    # hover: thrust m g straight up balances the base force rows; its moment about the base
    # origin is L × (m g ẑ) = −L m g ŷ, against the weight's moment D M g ŷ (h's moment rows).
    f = np.array([0.0, 0.0, m_total * G])
    gen = t.thrust_map_vector @ f
    np.testing.assert_allclose(gen[:3], t.bias[:3], atol=1e-9)
    assert gen[4] == pytest.approx(-ONE_LINK_L * m_total * G)
    assert t.bias[4] == pytest.approx(-ONE_LINK_D * ONE_LINK_M * G, rel=1e-6)


def test_ee_task_terms_match_finite_differences(dynarm3: RobotModel) -> None:
    fm = FlightModel(dynarm3)
    q, v = random_state(fm, 6)
    t = fm.compute(q, v)
    eps = 1e-6
    data = fm.model.createData()

    def ee(qq: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(fm.model, data, qq)
        return np.array(data.oMf[fm.ee_frame_id].translation)

    def ee_vel(qq: np.ndarray) -> np.ndarray:
        return np.asarray(FlightModel(dynarm3).compute(qq, v).ee_jacobian_world @ v)

    vel_fd = ee(pin.integrate(fm.model, q, eps * v)) - ee(pin.integrate(fm.model, q, -eps * v))
    np.testing.assert_allclose(t.ee_jacobian_world @ v, vel_fd / (2 * eps), atol=1e-7)
    acc_fd = ee_vel(pin.integrate(fm.model, q, eps * v)) - ee_vel(
        pin.integrate(fm.model, q, -eps * v)
    )
    np.testing.assert_allclose(t.ee_drift_world, acc_fd / (2 * eps), atol=1e-5)


def test_rotor_axes_and_ranges(dynarm3: RobotModel, dynarm4x2: RobotModel) -> None:
    fm = FlightModel(dynarm3)
    assert all(r.gimbal_dofs == 2 and r.gimbal_range == pytest.approx(np.pi / 2) for r in fm.rotors)
    q = fm.configuration(np.zeros(12))
    t = fm.compute(q, np.zeros(fm.nv))
    np.testing.assert_allclose(t.nominal_axis_world, t.rotor_axis_world, atol=1e-12)
    fm2 = FlightModel(dynarm4x2)
    assert {r.gimbal_dofs for r in fm2.rotors} == {1}
    q, v = random_state(fm2, 1)
    t2 = fm2.compute(q, v)
    # a roll-only gimbal keeps the thrust axis perpendicular to the roll axis
    np.testing.assert_allclose(
        np.einsum("ij,ij->i", t2.roll_axis_world, t2.rotor_axis_world), 0.0, atol=1e-12
    )


def test_terms_of_one_state_survive_the_next_compute(robot: RobotModel) -> None:
    """compute() reuses its rotation buffers: what it returned for one state stays as it was."""
    fm = FlightModel(robot)
    rng = np.random.default_rng(17)
    states = [
        (fm.configuration(rng.uniform(-0.4, 0.4, fm.n_joints), rng.normal(size=3),
                          np.concatenate([rng.normal(0, 0.3, 3), [1.0]])), rng.normal(size=fm.nv))
        for _ in range(2)
    ]  # fmt: skip
    first = fm.compute(*states[0])
    kept = {name: np.array(getattr(first, name)) for name in first.__slots__}
    fm.compute(*states[1])
    again = fm.compute(*states[0])
    for name, value in kept.items():
        np.testing.assert_array_equal(getattr(first, name), value, err_msg=name)
        np.testing.assert_array_equal(getattr(again, name), value, err_msg=name)


def test_copied_and_unpickled_models_compute_their_own_terms(robot: RobotModel) -> None:
    """compute() reads views into its Pinocchio data: a deep copy or an unpickled model must
    take views into its own data, not keep stale copies of the original's."""
    fm = FlightModel(robot)
    rng = np.random.default_rng(23)
    states = [
        (fm.configuration(rng.uniform(-0.4, 0.4, fm.n_joints), rng.normal(size=3),
                          np.concatenate([rng.normal(0, 0.3, 3), [1.0]])), rng.normal(size=fm.nv))
        for _ in range(2)
    ]  # fmt: skip
    fm.compute(*states[0])
    expected = FlightModel(robot).compute(*states[1])
    for other in (copy.deepcopy(fm), pickle.loads(pickle.dumps(fm))):
        got = other.compute(*states[1])
        for name in expected.__slots__:
            np.testing.assert_array_equal(getattr(got, name), getattr(expected, name), name)


def test_bad_base_and_arguments(dynarm3: RobotModel) -> None:
    with pytest.raises(RobotModelError, match=r"base: 'flying' \(allowed: fixed, floating\)"):
        FlightModel(dynarm3, "flying")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="fixed-base model has no base pose"):
        FlightModel(dynarm3, "fixed").configuration(np.zeros(12), np.zeros(3))
    with pytest.raises(ValueError, match="quaternion must be non-zero"):
        FlightModel(dynarm3).configuration(np.zeros(12), None, np.zeros(4))


def _copy_robot(
    tmp_path: Path, name: str, edit_yaml: str = "", edit_urdf: tuple[str, str] = ("", "")
) -> Path:
    src = ROBOT_FILES[name].parent
    urdf = (src / f"{name}.urdf").read_text()
    if edit_urdf[0]:
        urdf = urdf.replace(edit_urdf[0], edit_urdf[1], 1)
    (tmp_path / f"{name}.urdf").write_text(urdf)
    (tmp_path / "robot.yaml").write_text((src / "robot.yaml").read_text() + edit_yaml)
    return tmp_path / "robot.yaml"


def test_gimbal_range_must_contain_zero(tmp_path: Path) -> None:
    # gimbal1_roll's limit is the first one after its <joint> line
    text = ROBOT_FILES["dynarm3"].with_name("dynarm3.urdf").read_text()
    start = text.index('<joint name="gimbal1_roll"')
    old = text[start:].split("<limit", 1)[1].split("/>", 1)[0]
    path = _copy_robot(
        tmp_path,
        "dynarm3",
        edit_urdf=("<limit" + old, "<limit" + old.replace('lower="-1.5708"', 'lower="0.1"')),
    )
    with pytest.raises(
        RobotModelError, match=r"rotors.thrust1: gimbal joint limits must contain 0"
    ):
        FlightModel(RobotModel.from_file(path))


def test_robot_file_base_key(tmp_path: Path) -> None:
    path = _copy_robot(tmp_path, "dynarm3", "base: floating\n")
    assert RobotModel.from_file(path).spec.base == "floating"
    bad = _copy_robot(tmp_path, "dynarm3", "base: flying\n")
    with pytest.raises(RobotModelError, match=r"base"):
        RobotModel.from_file(bad)


def test_floating_scenario_is_rejected_by_plan(tmp_path: Path) -> None:
    from dynarm_cli.pipeline.build import load_robot
    from dynarm_cli.scenario import load_scenario

    text = (Path(__file__).resolve().parents[1] / "scenarios" / "fig5_case_C.yaml").read_text()
    (tmp_path / "s.yaml").write_text(text + "base: floating\n")
    s = load_scenario(tmp_path / "s.yaml")
    assert s.base == "floating"
    with pytest.raises(
        ScenarioError, match=r"s\.yaml: base: 'floating': the fixed-base pipeline does not fly"
    ):
        load_robot(s)
    (tmp_path / "t.yaml").write_text(text + "base: flying\n")
    with pytest.raises(ScenarioError, match=r"base"):
        load_scenario(tmp_path / "t.yaml")
