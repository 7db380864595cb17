"""The compiled forward kinematics of revolute chains (model/chain.py) against Pinocchio, and the
compiled plan ahead of the closed loop's targets (planning/target_kernels.py) against the
PositionIK + Pinocchio path it replaces."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.errors import UnreachableTargetError
from dynarm_cli.model.chain import forward_kinematics, revolute_chain
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import (
    build_trajectory,
    initial_posture,
    load_robot,
    planner_settings,
)
from dynarm_cli.pipeline.plan import step_times
from dynarm_cli.planning import targets as targets_module
from dynarm_cli.planning.joint_planner import PlannerSettings
from dynarm_cli.planning.targets import (
    ClosedLoopPlanner,
    PlannedTargets,
    TargetPlanner,
    closed_loop_planner_supported,
)
from dynarm_cli.scenario import load_scenario
from tests.conftest import ONE_LINK_URDF, ONE_LINK_YAML, ROOT


def _one_link(tmp_path: Path, joint_type: str, axis: str) -> RobotModel:
    urdf = ONE_LINK_URDF.replace('type="revolute"', f'type="{joint_type}"')
    urdf = urdf.replace('<axis xyz="0 1 0"/>', f'<axis xyz="{axis}"/>')
    (tmp_path / "onelink.urdf").write_text(urdf)
    (tmp_path / "robot.yaml").write_text(ONE_LINK_YAML)
    return RobotModel.from_file(tmp_path / "robot.yaml")


def _assert_pinocchios(model: pin.Model, seed: int) -> None:
    chain = revolute_chain(model)
    assert chain is not None
    data = model.createData()
    rng = np.random.default_rng(seed)
    for _ in range(20):
        q = rng.uniform(-3.0, 3.0, model.nq)
        qd = rng.normal(0.0, 2.0, model.nv)
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        oMi, J, dJ = forward_kinematics(chain, q, qd)
        for i in range(model.njoints):
            np.testing.assert_allclose(oMi[i], data.oMi[i].homogeneous, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(J, data.J.reshape(6, -1), rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(dJ, data.dJ.reshape(6, -1), rtol=0.0, atol=1e-12)


def test_forward_kinematics_is_pinocchios(robot: RobotModel) -> None:
    """Every shipped robot: joint placements, world J and J̇ at random states to 1e-12."""
    _assert_pinocchios(robot.model, 5)


def test_forward_kinematics_of_an_unaligned_axis(tmp_path: Path) -> None:
    """A URDF axis off the principal axes becomes Pinocchio's RevoluteUnaligned joint."""
    robot = _one_link(tmp_path, "revolute", "0 0.6 0.8")
    assert robot.model.joints[1].shortname() == "JointModelRevoluteUnaligned"
    _assert_pinocchios(robot.model, 6)


def test_a_prismatic_joint_keeps_the_pinocchio_path(tmp_path: Path) -> None:
    robot = _one_link(tmp_path, "prismatic", "1 0 0")
    assert revolute_chain(robot.model) is None
    zeros = np.zeros(robot.nq)
    assert not closed_loop_planner_supported(robot, PlannerSettings(kp=zeros, kd=zeros))


def test_closed_loop_planner_refuses_a_chain_it_cannot_compile(
    dynarm3: RobotModel, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setattr(targets_module, "revolute_chain", lambda model: None)
    zeros = np.zeros(dynarm3.nq)
    settings = PlannerSettings(kp=zeros, kd=zeros)
    assert not closed_loop_planner_supported(dynarm3, settings)
    with pytest.raises(ValueError, match="ClosedLoopPlanner needs revolute joints"):
        ClosedLoopPlanner(dynarm3, settings, zeros, *np.zeros((3, 2, 3)), np.zeros(2))


def _reference_block(
    planner: TargetPlanner, pos: np.ndarray, vel: np.ndarray, times: np.ndarray
) -> PlannedTargets:
    planner.chain = None  # every cycle through PositionIK and Pinocchio
    return planner.block(pos, vel, times)


def _assert_same_targets(a: PlannedTargets, b: PlannedTargets, robot: RobotModel) -> None:
    np.testing.assert_allclose(a.q_des, b.q_des, rtol=0.0, atol=1e-12)
    # the reference's axes are the end-effector Jacobian's: zero off the end effector's joints
    ee = robot.support_mask(robot.ee_frame_id) != 0.0
    np.testing.assert_allclose(a.axes_world[:, :, ee], b.axes_world[:, :, ee], atol=1e-12)
    np.testing.assert_allclose(
        a.rotations_parent_world, b.rotations_parent_world, rtol=0.0, atol=1e-12
    )
    np.testing.assert_array_equal(a.ik_iterations, b.ik_iterations)
    np.testing.assert_allclose(a.ik_error, b.ik_error, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["fig8_figure_eight", "dynarm4x2_swing"])
def test_compiled_plan_ahead_is_the_pinocchio_path(name: str) -> None:
    """The same q_des, axes, rotations and IK iterations, block after block, all compiled."""
    s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    robot = load_robot(s)
    settings = planner_settings(s, robot)
    traj = build_trajectory(s)
    times = step_times(s, traj)[:600]
    pos, vel, _ = traj.sample_many(times)
    q0 = initial_posture(s, robot)
    fast, reference = TargetPlanner(robot, settings, q0), TargetPlanner(robot, settings, q0)
    for block in (slice(0, 250), slice(250, 600)):
        a = fast.block(pos[block], vel[block], times[block])
        b = _reference_block(reference, pos[block], vel[block], times[block])
        _assert_same_targets(a, b, robot)
    assert fast.python_cycles == 0
    assert reference.python_cycles == 600


def test_a_bounded_ik_step_goes_through_the_pinocchio_path(dynarm3: RobotModel) -> None:
    """Below and behind the base the plain step leaves the joint limits: that cycle is handed to
    PositionIK (scipy's bounded step), the next ones are compiled again, with the same result."""
    zeros = np.zeros(dynarm3.nq)
    settings = PlannerSettings(kp=zeros, kd=zeros, first_ik_iterations=300)
    q0 = dynarm3.posture({"joint1_pitch": 1.19, "joint2_pitch": -1.19})
    pos = np.array([[1.5, 0.0, -0.5], [-0.2, 0.0, -1.7], [-0.2005, 0.0, -1.7], [-0.201, 0.0, -1.7]])
    vel = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.0], [-0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]])
    times = np.array([0.0, 1e-3, 2e-3, 3e-3])
    fast = TargetPlanner(dynarm3, settings, q0)
    a = fast.block(pos, vel, times)
    b = _reference_block(TargetPlanner(dynarm3, settings, q0), pos, vel, times)
    _assert_same_targets(a, b, dynarm3)
    assert 1 <= fast.python_cycles < 4
    assert np.all(a.q_des >= dynarm3.q_lower - 1e-12) and np.all(a.q_des <= dynarm3.q_upper)


def test_an_unreachable_target_raises_the_iks_error(dynarm3: RobotModel) -> None:
    zeros = np.zeros(dynarm3.nq)
    settings = PlannerSettings(kp=zeros, kd=zeros, first_ik_iterations=50)
    planner = TargetPlanner(dynarm3, settings, dynarm3.neutral())
    pos = np.array([[1.9, 0.0, 0.0], [3.0, 0.0, 0.0]])
    with pytest.raises(UnreachableTargetError, match=r"t=0\.0010 s.*\[3, 0, 0\] m not reached"):
        planner.block(pos, np.zeros((2, 3)), np.array([0.0, 1e-3]))
    assert planner.python_cycles == 1
