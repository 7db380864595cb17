"""Whole-body flight ID (control/flight_qp.py): hover, forms, backends, limits, the fixed-base
special case against today's ID, and its errors."""

from __future__ import annotations

from functools import cache
from pathlib import Path

import numpy as np
import pytest
import qpsolvers

from dynarm_cli.control.flight_qp import FlightID
from dynarm_cli.control.flight_types import FlightLimits, FlightTargets, FlightWeights
from dynarm_cli.errors import FlightInfeasibleError, SolverNotAvailableError
from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.floating import FlightModel, FlightTerms
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import id_limits, id_weights, load_robot
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.scenario import Scenario, load_scenario
from tests.conftest import ROBOT_FILES, ROOT

#: A deformed dynarm3 posture whose centre of mass lies between its three rotors (links 2 and 3
#: folded back by 2 rad of yaw): it can hover within 38 N per rotor.
HOVER_POSTURE = {"joint1_pitch": 0.2, "joint2_yaw": 2.0, "joint3_yaw": 2.0}
POLY_BACKENDS = [
    s for s in ("clarabel", "daqp", "quadprog", "proxqp") if s in qpsolvers.available_solvers
]


@pytest.fixture(scope="module")
def flyer() -> FlightModel:
    return FlightModel(RobotModel.from_file(ROBOT_FILES["dynarm3"]))


def hover_terms(fm: FlightModel, posture: dict[str, float] = HOVER_POSTURE) -> FlightTerms:
    q = fm.configuration(fm.robot.posture(posture), np.array([0.0, 0.0, 1.5]))
    return fm.compute(q, np.zeros(fm.nv))


def still(fm: FlightModel) -> FlightTargets:
    return FlightTargets(base=np.zeros(6), ee=np.zeros(3), joints=np.zeros(fm.n_joints))


@pytest.mark.parametrize(("form", "solver"), [("cone", "clarabel"), ("polyhedral", "daqp")])
def test_hover_holds_still_with_total_thrust_mg(flyer: FlightModel, form: str, solver: str) -> None:
    ident = FlightID(
        flyer,
        FlightWeights.uniform(flyer),
        FlightLimits.of(flyer),
        form=form,  # type: ignore[arg-type]
        solver=solver,
        hard_tasks=("base", "joints"),
    )
    terms = hover_terms(flyer)
    res = ident.solve(terms, still(flyer))
    assert res.status == "optimal"
    assert np.abs(res.qdd).max() <= 1e-9
    assert res.residual <= 1e-9
    assert res.solver_residual <= 1e-6
    np.testing.assert_allclose(res.thrust.sum(axis=0), [0.0, 0.0, flyer.hover_thrust()], atol=1e-6)
    assert np.all(res.thrust_magnitude <= 38.0 + 1e-9)
    # the dynamics hold on every row, recomputed here from the returned (q̈, τ, f)
    rows = terms.mass_matrix @ res.qdd + terms.bias - terms.thrust_map_vector @ res.thrust.ravel()
    rows[6:] -= res.tau
    assert np.abs(rows).max() <= 1e-9


def _soft_targets(fm: FlightModel) -> FlightTargets:
    rng = np.random.default_rng(3)
    return FlightTargets(
        base=rng.normal(scale=0.3, size=6),
        ee=rng.normal(scale=0.5, size=3),
        joints=rng.normal(scale=0.3, size=fm.n_joints),
    )


def test_cone_and_polyhedral_agree_when_no_limit_binds(flyer: FlightModel) -> None:
    terms, targets = hover_terms(flyer), _soft_targets(flyer)
    w, lim = FlightWeights.uniform(flyer), FlightLimits.of(flyer)
    cone = FlightID(flyer, w, lim, form="cone", hard_tasks=()).solve(terms, targets)
    poly = FlightID(flyer, w, lim, form="polyhedral", solver="daqp", hard_tasks=()).solve(
        terms, targets
    )
    assert cone.active_limits == () and poly.active_limits == ()
    np.testing.assert_allclose(cone.qdd, poly.qdd, atol=1e-6)
    np.testing.assert_allclose(cone.tau, poly.tau, atol=1e-6)
    np.testing.assert_allclose(cone.thrust, poly.thrust, atol=1e-6)
    assert cone.residual <= 1e-9 and poly.residual <= 1e-9


@pytest.mark.parametrize("solver", POLY_BACKENDS)
def test_backends_agree_on_the_polyhedral_form(flyer: FlightModel, solver: str) -> None:
    """With a binding thrust limit (λ_max lowered to 30 N), so active constraints matter."""
    terms = hover_terms(flyer)
    lim = FlightLimits.of(flyer)
    lim = FlightLimits(lim.tau_min, lim.tau_max, lim.thrust_min, np.full(3, 30.0))
    w = FlightWeights.uniform(flyer)
    ref = FlightID(flyer, w, lim, form="polyhedral", solver="daqp", hard_tasks=("base",))
    ref_res = ref.solve(terms, still(flyer))
    assert any(a.startswith("thrust.") for a in ref_res.active_limits)
    res = FlightID(flyer, w, lim, form="polyhedral", solver=solver, hard_tasks=("base",)).solve(
        terms, still(flyer)
    )
    np.testing.assert_allclose(res.thrust, ref_res.thrust, atol=1e-5)
    np.testing.assert_allclose(res.tau, ref_res.tau, atol=1e-5)
    np.testing.assert_allclose(res.qdd, ref_res.qdd, atol=1e-5)


def test_thrust_magnitude_limit_is_a_cone(flyer: FlightModel) -> None:
    terms = hover_terms(flyer)
    base = FlightLimits.of(flyer)
    lim = FlightLimits(base.tau_min, base.tau_max, base.thrust_min, np.full(3, 30.0))
    w = FlightWeights.uniform(flyer)
    res = FlightID(flyer, w, lim, hard_tasks=("base",)).solve(terms, still(flyer))
    assert np.all(res.thrust_magnitude <= 30.0 + 1e-7)
    assert "thrust.thrust3:max" in res.active_limits
    # the inner polytope is more conservative: its optimum costs at least the cone's
    poly = FlightID(flyer, w, lim, form="polyhedral", solver="daqp", hard_tasks=("base",))
    assert poly.solve(terms, still(flyer)).objective >= res.objective - 1e-6


def test_gimbal_range_bounds_the_direction(tmp_path: Path) -> None:
    """Gimbals limited to ±0.3 rad: every thrust stays within 0.3 rad of its nominal axis."""
    src = ROBOT_FILES["dynarm3"].parent
    urdf = (src / "dynarm3.urdf").read_text()
    for k in (1, 2, 3):
        for axis in ("roll", "pitch"):
            start = urdf.index(f'<joint name="gimbal{k}_{axis}"')
            head, tail = urdf[:start], urdf[start:]
            tail = tail.replace('lower="-1.5708" upper="1.5708"', 'lower="-0.3" upper="0.3"', 1)
            urdf = head + tail
    (tmp_path / "dynarm3.urdf").write_text(urdf)
    (tmp_path / "robot.yaml").write_text((src / "robot.yaml").read_text())
    fm = FlightModel(RobotModel.from_file(tmp_path / "robot.yaml"))
    assert all(r.gimbal_range == pytest.approx(0.3) for r in fm.rotors)
    terms = hover_terms(fm)
    # accelerate sideways at 2.5 m/s² without tilting: 18.7 N of lateral thrust on 73 N of
    # weight needs thrust tilted by ≥ 0.25 rad, close to the 0.3 rad range
    targets = FlightTargets(base=np.array([2.5, 0, 0, 0, 0, 0.0]), joints=np.zeros(fm.n_joints))
    w, lim = FlightWeights.uniform(fm), FlightLimits.of(fm)
    for form, solver in (("cone", "clarabel"), ("polyhedral", "daqp")):
        ident = FlightID(fm, w, lim, form=form, solver=solver, hard_tasks=("base", "joints"))  # type: ignore[arg-type]
        res = ident.solve(terms, targets)
        np.testing.assert_allclose(res.qdd[:6], targets.base, atol=1e-9)
        cosines = np.einsum("ij,ij->i", res.thrust, terms.nominal_axis_world) / res.thrust_magnitude
        assert np.all(cosines >= np.cos(0.3) - 1e-7)
        assert any(a.startswith("gimbal.") for a in res.active_limits)


def test_roll_only_gimbal_keeps_thrust_in_its_plane(dynarm4x2: RobotModel) -> None:
    fm = FlightModel(dynarm4x2)
    q = fm.configuration(np.zeros(fm.n_joints), np.array([0.0, 0.0, 1.0]))
    terms = fm.compute(q, np.zeros(fm.nv))
    res = FlightID(
        fm, FlightWeights.uniform(fm), FlightLimits.of(fm), hard_tasks=("base", "joints")
    ).solve(terms, still(fm))
    np.testing.assert_allclose(
        np.einsum("ij,ij->i", res.thrust, terms.roll_axis_world), 0.0, atol=1e-7
    )
    np.testing.assert_allclose(res.thrust.sum(axis=0)[2], fm.hover_thrust(), atol=1e-6)


def test_structure_is_built_once(flyer: FlightModel) -> None:
    ident = FlightID(flyer, FlightWeights.uniform(flyer), FlightLimits.of(flyer))
    ident.solve(hover_terms(flyer), still(flyer))
    solver, rows = ident._clarabel, ident.layout.csc_rows
    other = hover_terms(flyer, {"joint1_pitch": 0.1, "joint2_yaw": 1.9, "joint3_yaw": 2.1})
    res = ident.solve(other, still(flyer))
    assert ident._clarabel is solver and ident.layout.csc_rows is rows
    # the updated solver gives what a fresh one gives
    fresh = FlightID(flyer, FlightWeights.uniform(flyer), FlightLimits.of(flyer)).solve(
        other, still(flyer)
    )
    np.testing.assert_allclose(res.thrust, fresh.thrust, atol=1e-7)


def test_infeasible_hover_is_a_clear_error(flyer: FlightModel) -> None:
    """3 × 20 N cannot carry 73 N."""
    terms = hover_terms(flyer)
    base = FlightLimits.of(flyer)
    weak = FlightLimits(base.tau_min, base.tau_max, base.thrust_min, np.full(3, 20.0))
    for form, solver in (("cone", "clarabel"), ("polyhedral", "daqp")):
        ident = FlightID(
            flyer,
            FlightWeights.uniform(flyer),
            weak,
            form=form,  # type: ignore[arg-type]
            solver=solver,
            hard_tasks=("base", "joints"),
        )
        with pytest.raises(FlightInfeasibleError, match=r"^t=0\.2500 s: flight ID infeasible \("):
            ident.solve(terms, still(flyer), t=0.25)


def test_bad_configuration_errors(flyer: FlightModel) -> None:
    w, lim = FlightWeights.uniform(flyer), FlightLimits.of(flyer)
    with pytest.raises(SolverNotAvailableError, match=r"'daqp' has no second-order cones"):
        FlightID(flyer, w, lim, form="cone", solver="daqp")
    with pytest.raises(SolverNotAvailableError, match=r"'nosuch' is not installed"):
        FlightID(flyer, w, lim, form="polyhedral", solver="nosuch")
    with pytest.raises(ValueError, match=r"unknown task 'arm'"):
        FlightID(flyer, w, lim, hard_tasks=("arm",))  # type: ignore[arg-type]
    ident = FlightID(flyer, w, lim, hard_tasks=("base",))
    with pytest.raises(ValueError, match=r"hard task 'base' needs a target"):
        ident.solve(hover_terms(flyer), FlightTargets())


# -- the fixed-base, vertical-thrust special case reproduces today's ID -------------------------


@cache
def _paper_plan(case: str) -> tuple[Scenario, tuple[StepRecord, ...]]:
    s = load_scenario(ROOT / "scenarios" / f"fig5_case_{case}.yaml")
    s = s.model_copy(update={"rate_hz": 100.0})
    records: list[StepRecord] = []
    run_plan(s, records.append)
    return s, tuple(records)


@pytest.mark.parametrize("case", ["A", "D"])
@pytest.mark.parametrize("solver", ["daqp", "clarabel"])
def test_fixed_base_reproduces_the_paper_id(case: str, solver: str) -> None:
    """Base fixed, thrust along the rotor axes, q̈ given (hard joint task): the same (τ, λ) as
    control/id_qp.py at every planned step of Fig. 5 (case D saturates rotor 2)."""
    s, records = _paper_plan(case)
    robot = load_robot(s)
    fm = FlightModel(robot, "fixed")
    w1, w2 = id_weights(s, robot), id_limits(s, robot)
    n = fm.n_joints
    weights = FlightWeights(
        torque=w1.torque,
        thrust=w1.thrust,
        base=np.zeros(6),
        ee=np.zeros(3),
        joints=np.zeros(n),
        acceleration=0.0,
    )
    limits = FlightLimits(w2.tau_min, w2.tau_max, w2.thrust_min, w2.thrust_max)
    ident = FlightID(
        fm, weights, limits, thrust_model="axis", solver=solver, hard_tasks=("joints",)
    )
    tol = 1e-9 if solver == "daqp" else 1e-5
    saturated = 0
    for rec in records:
        res = ident.solve(fm.compute(rec.q, rec.qd), FlightTargets(joints=rec.qdd), rec.t)
        np.testing.assert_allclose(res.qdd, rec.qdd, atol=1e-12)
        np.testing.assert_allclose(res.thrust_magnitude, rec.thrust, atol=tol)
        np.testing.assert_allclose(res.tau, rec.tau, atol=tol)
        assert res.residual <= 1e-9
        saturated += "thrust.thrust2:max" in res.active_limits
    if case == "D":
        assert saturated > 0


# -- task accelerations --------------------------------------------------------------------------


def test_base_acceleration_target_is_the_free_flyer_acceleration(flyer: FlightModel) -> None:
    """Zero pose error: q̈_base from the target gives the desired world-frame (p̈, ω̇) of the base."""
    import pinocchio as pin

    from dynarm_cli.control.flight_tasks import BaseTarget, PoseGains, base_acceleration_target

    rng = np.random.default_rng(5)
    q = flyer.configuration(rng.normal(size=12) * 0.3, rng.normal(size=3), rng.normal(size=4))
    v = rng.normal(size=flyer.nv)
    p, R = flyer.base_pose(q)
    target = BaseTarget(
        pos_world=p,
        rot_world=R,
        lin_vel_world=R @ v[:3],
        ang_vel_world=R @ v[3:6],
        lin_acc_world=rng.normal(size=3),
        ang_acc_world=rng.normal(size=3),
    )
    a_base = base_acceleration_target(p, R, v[:6], target, PoseGains())
    a = np.zeros(flyer.nv)
    a[:6] = a_base
    data = flyer.model.createData()
    pin.forwardKinematics(flyer.model, data, q, v, a)
    base_joint = 1
    acc = pin.getClassicalAcceleration(flyer.model, data, base_joint, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(acc.linear, target.lin_acc_world, atol=1e-12)
    np.testing.assert_allclose(acc.angular, target.ang_acc_world, atol=1e-12)


def test_base_pd_pulls_towards_the_target() -> None:
    import pinocchio as pin

    from dynarm_cli.control.flight_tasks import (
        BaseTarget,
        PoseGains,
        base_acceleration_target,
        ee_acceleration_target,
    )

    gains = PoseGains(kp_pos=4.0, kd_pos=2.0, kp_rot=9.0, kd_rot=3.0)
    yaw = pin.exp3(np.array([0.0, 0.0, 0.5]))
    target = BaseTarget.hold(np.array([1.0, 0.0, 2.0]), pin.exp3(np.array([0.0, 0.0, 0.6])))
    a = base_acceleration_target(np.array([0.0, 0.0, 2.0]), yaw, np.zeros(6), target, gains)
    np.testing.assert_allclose(yaw @ a[:3], [4.0, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(yaw @ a[3:], [0.0, 0.0, 0.9], atol=1e-12)
    a_ee = ee_acceleration_target(
        np.zeros(3), np.ones(3), np.ones(3), np.zeros(3), np.zeros(3), 4.0, 2.0
    )
    np.testing.assert_allclose(a_ee, [2.0, 2.0, 2.0])
