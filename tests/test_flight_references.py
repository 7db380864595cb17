"""The flight's joint references planned ahead in one compiled call per block (issue 15) equal the
planner stepped cycle by cycle (``JointPlanner.step``, open loop): on the shipped flight scenarios,
on a seeded random target path, across block boundaries, with held gimbals, and through a cycle the
kernel hands back to the planner (the IK's bounded step at the joint limits).

Exact on the shipped flights (equal values, so their logged numbers are unchanged; the hover's
bit for bit, the swing's pitch-joint q̇_des of 0 are −0.0 where the planner gives +0.0, the
chain's Jacobian carrying other zero signs than Pinocchio's); 1e-12 elsewhere: the kernel's
end-effector Jacobian (the chain's J + ω × p) rounds differently from Pinocchio's
``computeFrameJacobian`` in general postures (~1e-16; exact at the shipped ones, whose link pitches
are 0 while the end effector moves), and the IK and q̇_des follow (measured ≤ 1e-15).
"""

from __future__ import annotations

from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.errors import UnreachableTargetError
from dynarm_cli.model.chain import forward_kinematics, revolute_chain
from dynarm_cli.model.dynamics import as_6xn
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.flight_setup import FlightSetup, JointReferencePlan, flight_setup
from dynarm_cli.planning.ik import PositionIK
from dynarm_cli.planning.joint_planner import JointPlanner
from dynarm_cli.planning.reference_kernels import jacobian_derivative_pinocchio_order
from dynarm_cli.planning.references import OpenLoopReferences, open_loop_references_supported
from dynarm_cli.scenario import load_scenario
from dynarm_cli.scenario.edit import with_edits
from dynarm_cli.trajectory import EEReference
from tests.conftest import ROOT

SCENARIOS = ROOT / "scenarios"
#: The hover's end-effector target, world frame [m].
HOVER_TARGET = np.array([0.44751659, 1.11198927, 1.25932266])


def _setup(name: str, **edits: Any) -> FlightSetup:
    s = load_scenario(SCENARIOS / f"{name}.yaml")
    if edits:
        s = with_edits(s, edits, label="")
    return flight_setup(s, "sim")


def _stepped(
    planner: JointPlanner, base: np.ndarray, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray,
    times: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """(N, 3, Nq): q_des, q̇_des, q̈_ff of the planner stepped in every cycle (the reference),
    after its step at t = 0 that the run starts from (as ``run_flight_simulation``)."""
    out = np.empty((len(times), 3, planner.robot.nq))
    planner.step(EEReference(pos[0] - base, vel[0], acc[0]), 0.0)
    for k, t in enumerate(times):
        jr = planner.step(EEReference(pos[k] - base, vel[k], acc[k]), float(t))
        out[k] = jr.q_des, jr.qd_des, jr.qdd_ff
    return out


def _planned(plan: JointReferencePlan, n: int) -> np.ndarray:
    return np.array([np.stack(plan.at(k)) for k in range(n)])


def _compare(
    name: str, pos: np.ndarray, vel: np.ndarray, acc: np.ndarray, times: np.ndarray,
    block_size: int = 500, **edits: Any,
) -> tuple[np.ndarray, np.ndarray, JointReferencePlan]:  # fmt: skip
    """(planned ahead, stepped, the plan) of the same targets, fresh planners."""
    a, b = _setup(name, **edits), _setup(name, **edits)
    plan = JointReferencePlan(
        a.planner, a.base_position, pos, vel, acc, times, block_size=block_size
    )
    planned = _planned(plan, len(times))
    stepped = _stepped(b.planner, b.base_position, pos, vel, acc, times)
    return planned, stepped, plan


def _assert_same(planned: np.ndarray, stepped: np.ndarray, atol: float = 1e-12) -> None:
    for row, label in enumerate(("q_des", "qd_des", "qdd_ff")):
        np.testing.assert_allclose(
            planned[:, row], stepped[:, row], rtol=0.0, atol=atol, err_msg=label
        )


@pytest.mark.parametrize("name", ["flight_hover", "flight_swing"])
def test_the_compiled_plan_is_the_stepped_planner_on_the_shipped_flights(name: str) -> None:
    setup = _setup(name)
    pos, vel, acc = setup.trajectory.sample_many(setup.times)
    planned, stepped, plan = _compare(name, pos, vel, acc, setup.times)
    _assert_same(planned, stepped, atol=0.0)  # equal values (module docstring)
    if name == "flight_hover":  # to the bit, zeros' signs included
        np.testing.assert_array_equal(planned.view(np.uint64), stepped.view(np.uint64))
    assert plan.references.chain is not None and plan.references.python_cycles == 0
    if name == "flight_swing":  # the references move
        sk = setup.robot.skeleton_idx
        assert np.ptp(planned[:, 0, sk], axis=0).max() > 0.1


def test_the_compiled_plan_is_the_stepped_planner_on_a_random_target_path() -> None:
    """A seeded random walk of the target (1 mm steps) with random velocities and accelerations,
    planned in blocks of 37 (the warm start carried across blocks)."""
    rng = np.random.default_rng(15)
    n = 400
    pos = HOVER_TARGET + np.cumsum(rng.normal(scale=1e-3, size=(n, 3)), axis=0)
    vel = rng.normal(scale=0.3, size=(n, 3))
    acc = rng.normal(scale=2.0, size=(n, 3))
    times = np.arange(n) * 1e-3
    planned, stepped, plan = _compare("flight_hover", pos, vel, acc, times, block_size=37)
    _assert_same(planned, stepped)
    assert plan.references.python_cycles == 0
    vi = _setup("flight_hover").robot.vectoring_idx
    assert np.abs(planned[:, 2]).max() > 1.0  # q̈_ff is exercised, gimbals included
    assert np.ptp(planned[:, 0, vi], axis=0).max() > 0.01
    assert np.abs(planned[:, 2, vi]).max() > 0.1


def test_held_gimbals_are_compiled_too() -> None:
    setup = _setup("flight_swing", **{"planner.vectoring": "hold"})
    times = setup.times[:300]
    pos, vel, acc = setup.trajectory.sample_many(times)
    planned, stepped, plan = _compare(
        "flight_swing", pos, vel, acc, times, **{"planner.vectoring": "hold"}
    )
    _assert_same(planned, stepped)
    assert plan.references.python_cycles == 0
    vi = setup.robot.vectoring_idx
    np.testing.assert_array_equal(planned[:, 1:, vi], 0.0)


def test_a_bounded_ik_step_hands_the_cycle_to_the_planner(monkeypatch: pytest.MonkeyPatch) -> None:
    """A target jump whose plain IK step leaves the joint limits: the kernel stops at that cycle,
    the planner (scipy's bounded step) plans it, the kernel resumes from its warm start."""
    bounded = []
    original = PositionIK._bounded_step

    def counted(self: PositionIK, *args: Any) -> None:
        bounded.append(1)
        original(self, *args)

    monkeypatch.setattr(PositionIK, "_bounded_step", counted)
    n = 30
    pos = np.repeat(HOVER_TARGET[None], n, axis=0)
    pos[10:] = [0.041, 0.225, 1.522]
    pos[11:] += np.arange(1, n - 10)[:, None] * np.array([1e-4, 0.0, 0.0])
    vel, acc = np.zeros((n, 3)), np.zeros((n, 3))
    vel[11:, 0] = 0.1
    times = np.arange(n) * 1e-3
    planned, stepped, plan = _compare("flight_hover", pos, vel, acc, times, block_size=8)
    _assert_same(planned, stepped)
    assert plan.references.python_cycles == 1  # cycle 10 only
    assert bounded  # the bounded step did run
    assert np.abs(planned[10:, 0] - planned[10, 0]).max() < 0.01  # the new posture
    assert np.abs(planned[10, 0] - planned[9, 0]).max() > 0.5


def test_an_unreachable_target_raises_the_planners_error() -> None:
    setup = _setup("flight_hover")
    n = 5
    pos = np.repeat(HOVER_TARGET[None], n, axis=0)
    pos[3] = [5.0, 0.0, 1.5]
    plan = JointReferencePlan(
        setup.planner, setup.base_position, pos, np.zeros((n, 3)), np.zeros((n, 3)),
        np.arange(n) * 1e-3,
    )  # fmt: skip
    with pytest.raises(UnreachableTargetError, match=r"t=0\.0030 s.*\[5, 0, 0\] m not reached"):
        plan.at(0)
    assert plan.references.python_cycles == 0  # the kernel stopped at cycle 3, the planner raised


def test_other_options_step_the_planner() -> None:
    """``acceleration: consistent`` is not compiled: every cycle through the planner."""
    setup = _setup("flight_swing", **{"planner.acceleration": "consistent"})
    assert not open_loop_references_supported(setup.robot, setup.planner.settings)
    assert open_loop_references_supported(setup.robot, _setup("flight_swing").planner.settings)
    times = setup.times[:50]
    pos, vel, acc = setup.trajectory.sample_many(times)
    planned, stepped, plan = _compare(
        "flight_swing", pos, vel, acc, times, **{"planner.acceleration": "consistent"}
    )
    np.testing.assert_array_equal(planned, stepped)
    assert plan.references.chain is None and plan.references.python_cycles == 50


def test_a_planner_that_never_stepped_plans_its_first_cycle_itself() -> None:
    setup = _setup("flight_swing")
    refs = OpenLoopReferences(setup.planner)
    times = setup.times[:20]
    pos, vel, acc = setup.trajectory.sample_many(times)
    planned = refs.block(pos - setup.base_position, vel, acc, times)
    reference = _setup("flight_swing").planner
    stepped = np.empty_like(planned)
    for k, t in enumerate(times):
        jr = reference.step(EEReference(pos[k] - setup.base_position, vel[k], acc[k]), float(t))
        stepped[k] = jr.q_des, jr.qd_des, jr.qdd_ff
    _assert_same(planned, stepped)
    assert refs.python_cycles == 1
    # the planner carries on where the block stopped
    t = float(setup.times[20])
    p, v, a = setup.trajectory.sample_many(setup.times[20:21])
    after = setup.planner.step(EEReference(p[0] - setup.base_position, v[0], a[0]), t)
    expected = reference.step(EEReference(p[0] - setup.base_position, v[0], a[0]), t)
    np.testing.assert_allclose(after.q_des, expected.q_des, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize("name", ["dragon4", "dynarm3", "dynarm4x2"])
def test_the_jacobian_derivative_is_pinocchios(name: str) -> None:
    """The kernel's J̇ against Pinocchio's ``computeJointJacobiansTimeVariation`` at seeded random
    states inside the joint limits: 1e-12 on every robot, bit for bit on dragon4 (the flights)."""
    robot = RobotModel.from_file(ROOT / "robots" / name / "robot.yaml")
    model, data = robot.model, robot.model.createData()
    chain = revolute_chain(model)
    assert chain is not None
    rng = np.random.default_rng(7)
    exact = 0
    for _ in range(200):
        q = rng.uniform(robot.q_lower, robot.q_upper)
        qd = rng.normal(scale=2.0, size=robot.nq)
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        oMi, J, _ = forward_kinematics(chain, q, qd)
        dJ = np.empty((6, robot.nq))
        jacobian_derivative_pinocchio_order(
            chain.parents, chain.placements_parent, chain.axes_local, q, qd, oMi, J, dJ,
            np.empty((len(chain.parents), 6)),
        )  # fmt: skip
        reference = as_6xn(data.dJ)
        np.testing.assert_allclose(dJ, reference, rtol=0.0, atol=1e-12)
        exact += int(np.array_equal(dJ, reference))
    if name == "dragon4":
        assert exact == 200


def test_compiled_false_is_the_per_cycle_planner() -> None:
    setup = _setup("flight_swing")
    times = setup.times[:40]
    pos, vel, acc = setup.trajectory.sample_many(times)
    plan = JointReferencePlan(
        setup.planner, setup.base_position, pos, vel, acc, times, compiled=False
    )
    planned = _planned(plan, len(times))
    stepped = _stepped(_setup("flight_swing").planner, setup.base_position, pos, vel, acc, times)
    np.testing.assert_array_equal(planned, stepped)
    assert plan.references.chain is None and plan.references.python_cycles == 40
