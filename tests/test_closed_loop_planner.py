"""The closed loop's planner: targets planned ahead, the measured-state part per cycle (issue 14).

The reference is :meth:`JointPlanner.step` with a measured state followed by
:func:`compute_dynamics_terms` (``run_simulation(..., per_cycle_planner=True)``).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest
import yaml

from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.dynamics import thrust_map_at
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import (
    build_trajectory,
    initial_posture,
    load_robot,
    planner_settings,
)
from dynarm_cli.pipeline.plan import run_plan, step_times
from dynarm_cli.pipeline.simulate import run_simulation
from dynarm_cli.planning.ik import IKSettings, PositionIK
from dynarm_cli.planning.joint_planner import JointPlanner, PlannerSettings
from dynarm_cli.planning.targets import ClosedLoopPlanner, closed_loop_planner_supported
from dynarm_cli.scenario import Scenario, load_scenario, parse_scenario, scenario_to_yaml
from dynarm_cli.trajectory import EEReference
from tests.conftest import ROOT

SCENARIOS = ROOT / "scenarios"
ARRAYS = (
    "q",
    "qd",
    "qdd",
    "q_des",
    "qd_des",
    "tau",
    "tau_by_thrust",
    "rnea",
    "thrust",
    "ee_pos",
    "ee_vel",
    "q_true",
    "qd_true",
    "ee_pos_meas",
    "ee_vel_meas",
    "tau_cmd",
    "thrust_cmd",
    "tau_applied",
    "thrust_applied",
)


def _scenario(name: str, **changes: Any) -> Scenario:
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    if not changes:
        return s
    data = yaml.safe_load(scenario_to_yaml(s))
    for dotted, value in changes.items():
        node = data
        *head, last = dotted.split("__")
        for key in head:
            node = node[key]
        node[last] = value
    return parse_scenario(data, source=f"{name}-variant.yaml", base_dir=SCENARIOS)


def _both(s: Scenario) -> tuple[list[StepRecord], list[StepRecord]]:
    fast: list[StepRecord] = []
    reference: list[StepRecord] = []
    run_simulation(s, fast.append)
    run_simulation(s, reference.append, per_cycle_planner=True)
    return fast, reference


def _assert_same_log(fast: list[StepRecord], reference: list[StepRecord], tol: float) -> None:
    assert len(fast) == len(reference) > 100
    for name in ARRAYS:
        a = np.array([getattr(r, name) for r in fast])
        b = np.array([getattr(r, name) for r in reference])
        np.testing.assert_allclose(a, b, rtol=0.0, atol=tol, err_msg=name)
    assert [r.status for r in fast] == [r.status for r in reference]
    assert [r.active_limits for r in fast] == [r.active_limits for r in reference]


@pytest.mark.parametrize("task", ["fig5_case_C", "fig8_figure_eight"])
def test_planned_ahead_loop_gives_the_per_cycle_planners_log(task: str) -> None:
    """Both paper tasks: every logged array to 1e-9 (the QP runs on parts of the figure-eight)."""
    fast, reference = _both(_scenario(task))
    _assert_same_log(fast, reference, 1e-9)
    if task == "fig8_figure_eight":
        assert {r.status for r in fast} == {"unconstrained", "optimal"}


@pytest.mark.parametrize(
    "changes",
    [
        {"planner__vectoring": "hold"},
        {"sim__sensor_noise__q": 1e-3, "sim__sensor_noise__qd": 1e-2},
        {"sim__controller": "quasi_static"},
        {"sim__step_hz": 2000.0, "sim__rotor_time_constant": 0.02},
    ],
    ids=["hold", "sensor-noise", "quasi-static", "substeps-lag"],
)
def test_planned_ahead_loop_with_other_options(changes: dict[str, Any]) -> None:
    fast, reference = _both(_scenario("fig5_case_C", **changes))
    _assert_same_log(fast, reference, 1e-9)


def test_planned_ahead_loop_on_the_second_robot() -> None:
    """dynarm4x2: 16 joints, 8 single-axis (roll) gimbals."""
    fast, reference = _both(_scenario("dynarm4x2_swing"))
    _assert_same_log(fast, reference, 1e-9)


def test_closed_loop_targets_are_the_plans() -> None:
    """The IK's q_des of the closed loop is the plan's, whatever the measured state."""
    s = _scenario("fig5_case_C")
    planned: list[StepRecord] = []
    run_plan(s, planned.append)
    simulated: list[StepRecord] = []
    run_simulation(s, simulated.append)
    robot = load_robot(s)
    sk = robot.skeleton_idx
    a = np.array([r.q_des for r in planned])[:, sk]
    b = np.array([r.q_des for r in simulated])[:, sk]
    np.testing.assert_allclose(b, a, rtol=0.0, atol=1e-12)


def test_online_planners_targets_do_not_depend_on_the_measured_state(dynarm3: RobotModel) -> None:
    """The per-cycle planner's IK predictor follows the planned rates, not the measured ones:
    two different measured states give the same q_des sequence (they did not before)."""
    s = _scenario("fig5_case_C")
    traj = build_trajectory(s)
    settings = planner_settings(s, dynarm3)
    seed = initial_posture(s, dynarm3)
    runs = []
    for offset in (0.0, 0.05):
        planner = JointPlanner(dynarm3, settings, seed)
        q_des = []
        for k, t in enumerate(step_times(s, traj)[:200]):
            ref = traj.sample(float(t))
            jr0 = planner.step(ref, float(t), q=seed + offset, qd=np.full(dynarm3.nq, offset))
            q_des.append(jr0.q_des[dynarm3.skeleton_idx].copy())
            if k == 0:
                seed = jr0.q_des.copy()
        runs.append(np.array(q_des))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_cycle_matches_the_planner_and_thrust_map_off_the_path(dynarm3: RobotModel) -> None:
    """One cycle at a measured state far from the target: references, B(q), end-effector state."""
    s = _scenario("fig8_figure_eight")
    settings = planner_settings(s, dynarm3)
    traj = build_trajectory(s)
    times = step_times(s, traj)[:50]
    pos, vel, acc = traj.sample_many(times)
    start = JointPlanner(dynarm3, settings, initial_posture(s, dynarm3)).step(
        EEReference(pos[0], vel[0], acc[0]), 0.0
    )
    reference = JointPlanner(dynarm3, settings, start.q_des)
    fast = ClosedLoopPlanner(dynarm3, settings, start.q_des, pos, vel, acc, times, block_size=7)
    rng = np.random.default_rng(3)
    data = dynarm3.model.createData()
    for k, t in enumerate(times):
        q = start.q_des + rng.normal(0.0, 0.05, dynarm3.nq)
        qd = rng.normal(0.0, 0.5, dynarm3.nq)
        jr = reference.step(EEReference(pos[k], vel[k], acc[k]), float(t), q=q, qd=qd)
        cyc = fast.cycle(k, q, qd)
        np.testing.assert_allclose(cyc.q_des, jr.q_des, rtol=0.0, atol=1e-12)
        np.testing.assert_allclose(cyc.qd_des, jr.qd_des, rtol=0.0, atol=1e-10)
        np.testing.assert_allclose(cyc.qdd_des, jr.qdd_des, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(
            cyc.thrust_map, thrust_map_at(dynarm3, data, q), rtol=0.0, atol=1e-12
        )
    assert fast.plan_time > 0.0
    assert fast.singular_cycles == 0


def test_singular_jacobian_falls_back_to_least_squares(dynarm3: RobotModel) -> None:
    """δ = 0 at the stretched-out arm: J Jᵀ is singular; both planners take least squares."""
    zeros = np.zeros(dynarm3.nq)
    settings = PlannerSettings(kp=zeros, kd=zeros, ik=IKSettings(damping=0.0))
    q0 = dynarm3.neutral()
    ee = PositionIK(dynarm3, settings.ik).ee_position(q0)
    pos = np.tile(ee, (3, 1))
    vel = np.tile([0.0, 0.1, 0.2], (3, 1))
    acc = np.zeros((3, 3))
    times = np.arange(3) * 1e-3
    reference = JointPlanner(dynarm3, settings, q0)
    fast = ClosedLoopPlanner(dynarm3, settings, q0, pos, vel, acc, times)
    for k, t in enumerate(times):
        jr = reference.step(EEReference(pos[k], vel[k], acc[k]), float(t), q=q0, qd=np.zeros(12))
        cyc = fast.cycle(k, q0, np.zeros(12))
        np.testing.assert_allclose(cyc.qd_des, jr.qd_des, rtol=0.0, atol=1e-9)
        np.testing.assert_allclose(cyc.qdd_des, jr.qdd_des, rtol=0.0, atol=1e-9)
    assert fast.singular_cycles == 3


def test_options_the_planned_ahead_loop_does_not_cover(dynarm3: RobotModel) -> None:
    base = PlannerSettings(kp=np.zeros(dynarm3.nq), kd=np.zeros(dynarm3.nq))
    assert closed_loop_planner_supported(dynarm3, base)
    consistent = PlannerSettings(kp=base.kp, kd=base.kd, acceleration="consistent")
    assert not closed_loop_planner_supported(dynarm3, consistent)
    # ... and the simulation then runs the per-cycle planner (the same log, trivially)
    fast, reference = _both(_scenario("fig5_case_C", planner__acceleration="consistent"))
    _assert_same_log(fast, reference, 0.0)
