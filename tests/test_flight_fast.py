"""The flight ID's fast path (control/flight_kernels.py, daqp's own API) against its reference
path: the numpy assembly the kernels replace, and qpsolvers' daqp, at seeded random states."""

from __future__ import annotations

import numpy as np
import pytest

from dynarm_cli.control.flight_kernels import basis_into, consistent_result
from dynarm_cli.control.flight_polytope import perpendicular_basis
from dynarm_cli.control.flight_qp import FlightID
from dynarm_cli.control.flight_types import FlightLimits, FlightTargets, FlightWeights
from dynarm_cli.model.floating import FlightModel, FlightTerms
from dynarm_cli.model.robot import RobotModel
from tests.conftest import ROBOT_FILES

HOVER_POSTURE = {"joint1_pitch": 0.2, "joint2_yaw": 2.0, "joint3_yaw": 2.0}


def _states(fm: FlightModel, count: int, seed: int) -> list[tuple[FlightTerms, FlightTargets]]:
    rng = np.random.default_rng(seed)
    robot, out = fm.robot, []
    names = set(robot.joint_names)
    ref = robot.posture({k: v for k, v in HOVER_POSTURE.items() if k in names})
    for _ in range(count):
        qj = ref + rng.uniform(-0.1, 0.1, fm.n_joints)
        qj[robot.vectoring_idx] = rng.uniform(-0.3, 0.3, len(robot.vectoring_idx))
        quat = np.concatenate([rng.normal(0, 0.05, 3), [1.0]])
        q = fm.configuration(qj, rng.normal(0, 0.1, 3), quat)
        v = rng.normal(0, 0.2, fm.nv)
        targets = FlightTargets(
            base=rng.normal(0, 0.5, 6),
            ee=rng.normal(0, 0.5, 3),
            joints=rng.normal(0, 0.5, fm.n_joints),
        )
        out.append((fm.compute(q, v), targets))
    return out


def _reference_thrust_rows(ident: FlightID, terms: FlightTerms) -> np.ndarray:
    """The numpy assembly of the thrust rows that fill_thrust_rows replaced (verbatim)."""
    A, m, lay = ident._A.copy(), ident.model, ident.layout
    r = lay.blocks["dir_eq"]
    for i, count in enumerate(lay.dir_eq):
        cols = lay.rotor_cols(i)
        if count == 1:
            A[r, cols] = terms.roll_axis_world[i]
        elif count == 2:
            basis = perpendicular_basis(terms.rotor_axis_world[i])
            A[r : r + 2, cols] = basis[:, :2].T
        r += count
    r = lay.blocks["thrust"]
    for i, count in enumerate(lay.thrust_rows):
        cols, n_i = lay.rotor_cols(i), terms.nominal_axis_world[i]
        A[r, cols] = -n_i
        poly = lay.polytopes[i]
        if ident.form == "polyhedral":
            if poly is None:
                A[r + 1, cols] = n_i
            else:
                basis = perpendicular_basis(n_i, terms.roll_axis_world[i])
                A[r + 1 : r + count, cols] = poly[0] @ basis.T
        r += count
    r = ident.n_eq + ident.n_ineq
    for i, kind in lay.soc:
        if kind == "direction":
            cols = lay.rotor_cols(i)
            A[r, cols] = -terms.nominal_axis_world[i] / np.cos(m.rotors[i].gimbal_range)
        r += 4
    return A


def test_basis_kernel_is_perpendicular_basis() -> None:
    rng = np.random.default_rng(11)
    out = np.empty((3, 3))
    axes = [rng.normal(size=3) for _ in range(50)] + [np.eye(3)[k] for k in range(3)]
    for axis in axes:
        for hint in (None, rng.normal(size=3), np.zeros(3), 2.0 * axis):
            basis_into(axis, np.zeros(3) if hint is None else hint, hint is not None, out)
            np.testing.assert_allclose(out, perpendicular_basis(axis, hint), atol=1e-12)


@pytest.mark.parametrize("robot_name", ["dynarm3", "dynarm4x2"])
@pytest.mark.parametrize("form", ["cone", "polyhedral"])
def test_thrust_rows_kernel_equals_the_numpy_assembly(robot_name: str, form: str) -> None:
    fm = FlightModel(RobotModel.from_file(ROBOT_FILES[robot_name]))
    solver = "clarabel" if form == "cone" else "daqp"
    ident = FlightID(
        fm,
        FlightWeights.uniform(fm),
        FlightLimits.of(fm),
        form=form,
        solver=solver,  # type: ignore[arg-type]
    )
    for terms, targets in _states(fm, 10, seed=5):
        ident._fill(terms, targets)
        np.testing.assert_allclose(ident._A, _reference_thrust_rows(ident, terms), atol=1e-12)


def test_consistency_kernel_equals_the_numpy_step() -> None:
    fm = FlightModel(RobotModel.from_file(ROBOT_FILES["dynarm3"]))
    rng = np.random.default_rng(2)
    nv, n, nr = fm.nv, fm.n_joints, fm.nr
    for terms, _ in _states(fm, 5, seed=9):
        for vector in (True, False):
            B = terms.thrust_map_vector if vector else terms.thrust_map_axis
            x = rng.normal(size=nv + n + B.shape[1])
            qdd, tau = np.empty(nv), np.empty(n)
            thrust, mag, along = np.empty((nr, 3)), np.empty(nr), np.empty(nr)
            got = consistent_result(
                terms.mass_matrix, terms.bias, B, x, 6, nv, nv + n, vector,
                terms.rotor_axis_world, terms.nominal_axis_world, qdd, tau, thrust, mag, along,
            )  # fmt: skip
            # the numpy reference: correct the base block, τ from the joint rows
            M, h, u = terms.mass_matrix, terms.bias, x[nv + n :]
            raw = M @ x[:nv] + h - B @ u
            raw[6:] -= x[nv : nv + n]
            delta = np.linalg.solve(M[:6, :6], -(M[:6] @ x[:nv] + h[:6] - (B @ u)[:6]))
            qdd_ref = x[:nv].copy()
            qdd_ref[:6] += delta
            rhs = M @ qdd_ref + h - B @ u
            thrust_ref = u.reshape(nr, 3) if vector else u[:, None] * terms.rotor_axis_world
            np.testing.assert_allclose(qdd, qdd_ref, atol=1e-12)
            np.testing.assert_allclose(tau, rhs[6:], atol=1e-10)
            np.testing.assert_allclose(thrust, thrust_ref, atol=1e-15)
            np.testing.assert_allclose(mag, np.linalg.norm(thrust_ref, axis=1), atol=1e-12)
            want_along = (
                np.einsum("ij,ij->i", thrust_ref, terms.nominal_axis_world) if vector else u
            )
            np.testing.assert_allclose(along, want_along, atol=1e-12)
            assert got[0] == pytest.approx(np.abs(delta).max(), abs=1e-12)
            assert got[1] == pytest.approx(np.abs(rhs[:6]).max(), abs=1e-10)
            assert got[2] == pytest.approx(np.abs(raw).max(), abs=1e-10)


@pytest.mark.parametrize("robot_name", ["dynarm3", "dynarm4x2"])
@pytest.mark.parametrize("thrust_model", ["vector", "axis"])
def test_daqp_own_api_equals_qpsolvers_daqp(robot_name: str, thrust_model: str) -> None:
    """Tight limits so torque, thrust and gimbal limits bind at some states."""
    fm = FlightModel(RobotModel.from_file(ROBOT_FILES[robot_name]))
    full = FlightLimits.of(fm)
    lim = FlightLimits(
        tau_min=0.1 * full.tau_min,
        tau_max=0.1 * full.tau_max,
        thrust_min=full.thrust_min,
        thrust_max=0.5 * full.thrust_max,  # below hover: the magnitude facets bind
    )
    args = (fm, FlightWeights.uniform(fm), lim, thrust_model, "polyhedral", "daqp")
    fast, ref = FlightID(*args, hard_tasks=()), FlightID(*args, hard_tasks=())  # type: ignore[arg-type]
    ref.direct_api = False
    assert fast.direct_api
    bound = 0
    for terms, targets in _states(fm, 12, seed=7):
        a, b = fast.solve(terms, targets), ref.solve(terms, targets)
        for name in ("qdd", "tau", "thrust", "thrust_magnitude"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9)
        assert a.active_limits == b.active_limits
        assert a.status == b.status
        assert a.residual <= 1e-9
        bound += bool(a.active_limits)
    assert bound > 0  # some limit binds: the comparison covers the active set


def test_cone_fast_path_equals_the_reference_settings() -> None:
    """Clarabel without iterative refinement (the fast setting) against it with refinement, on
    dynarm3: the same point to 1e-9."""
    fm = FlightModel(RobotModel.from_file(ROBOT_FILES["dynarm3"]))
    w, lim = FlightWeights.uniform(fm), FlightLimits.of(fm)
    fast = FlightID(fm, w, lim, hard_tasks=("base",))
    ref = FlightID(fm, w, lim, hard_tasks=("base",), options={"iterative_refinement_enable": True})
    assert fast._options["iterative_refinement_enable"] is False
    for terms, targets in _states(fm, 8, seed=4):
        a, b = fast.solve(terms, targets), ref.solve(terms, targets)
        for name in ("qdd", "tau", "thrust"):
            np.testing.assert_allclose(getattr(a, name), getattr(b, name), atol=1e-9)
        assert a.active_limits == b.active_limits


def test_cone_fast_path_is_as_accurate_as_the_reference_on_dynarm4x2() -> None:
    """dynarm4x2's optimum is flat along some directions: at Clarabel's 1e-10 gap both settings
    land within ~1e-6 of a tightly solved point (1e-12), the fast one no farther than the
    reference, and with the same cost to 1e-8."""
    fm = FlightModel(RobotModel.from_file(ROBOT_FILES["dynarm4x2"]))
    w, lim = FlightWeights.uniform(fm), FlightLimits.of(fm)
    on = {"iterative_refinement_enable": True}
    fast = FlightID(fm, w, lim, hard_tasks=("base",))
    ref = FlightID(fm, w, lim, hard_tasks=("base",), options=on)
    tight = FlightID(
        fm, w, lim, hard_tasks=("base",),
        options=dict(on, tol_gap_abs=1e-12, tol_gap_rel=1e-12, tol_feas=1e-12),
    )  # fmt: skip
    for terms, targets in _states(fm, 8, seed=4):
        a, b, c = (i.solve(terms, targets) for i in (fast, ref, tight))
        assert np.abs(a.qdd - c.qdd).max() <= max(1e-6, 2.0 * np.abs(b.qdd - c.qdd).max())
        assert np.abs(a.thrust - c.thrust).max() <= max(
            1e-6, 2.0 * np.abs(b.thrust - c.thrust).max()
        )
        assert a.objective == pytest.approx(c.objective, abs=1e-8)
        assert a.residual <= 1e-9


@pytest.mark.parametrize("base", ["floating", "fixed"])
@pytest.mark.parametrize("robot_name", ["dynarm3", "dynarm4x2"])
def test_compiled_rotor_terms_equal_the_numpy_formulas(robot_name: str, base: str) -> None:
    """FlightModel.compute's compiled terms (model/flight_kernels.py: frame placements, both
    rotor maps from the world-frame joint Jacobians, the end-effector Jacobian and drift from
    a_gf) against Pinocchio's own frame Jacobians, placements and classical acceleration at the
    same state, computed on a separate Data."""
    import pinocchio as pin

    fm = FlightModel(RobotModel.from_file(ROBOT_FILES[robot_name]), base)  # type: ignore[arg-type]
    rng = np.random.default_rng(13)
    data = fm.model.createData()
    local, aligned = pin.ReferenceFrame.LOCAL, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(5):
        qj = rng.uniform(-0.5, 0.5, fm.n_joints)
        q = (
            fm.configuration(qj, rng.normal(size=3), np.concatenate([rng.normal(0, 0.3, 3), [1.0]]))
            if base == "floating"
            else fm.configuration(qj)
        )
        v = rng.normal(size=fm.nv)
        t = fm.compute(q, v)
        M = pin.crba(fm.model, data, q)
        np.testing.assert_allclose(t.mass_matrix, np.triu(M) + np.triu(M, 1).T, atol=1e-12)
        np.testing.assert_allclose(
            t.bias, pin.rnea(fm.model, data, q, v, np.zeros(fm.nv)), atol=1e-12
        )
        pin.forwardKinematics(fm.model, data, q, v, np.zeros(fm.nv))
        pin.computeJointJacobians(fm.model, data, q)
        pin.updateFramePlacements(fm.model, data)
        for i, rotor in enumerate(fm.rotors):
            J = pin.getFrameJacobian(fm.model, data, rotor.frame_id, local).reshape(6, fm.nv)
            R_wr = data.oMf[rotor.frame_id].rotation
            R_wp = data.oMf[rotor.parent_frame_id].rotation
            B_i = (J[:3] + rotor.sigma * J[3:]).T @ R_wr.T
            np.testing.assert_allclose(t.thrust_map_vector[:, 3 * i : 3 * i + 3], B_i, atol=1e-12)
            np.testing.assert_allclose(
                t.thrust_map_axis[:, i], J[2] + rotor.sigma * J[5], atol=1e-12
            )
            np.testing.assert_allclose(t.rotor_axis_world[i], R_wr[:, 2], atol=1e-15)
            np.testing.assert_allclose(
                t.nominal_axis_world[i], R_wp @ rotor.nominal_axis_parent, atol=1e-12
            )
            np.testing.assert_allclose(
                t.roll_axis_world[i], R_wp @ rotor.roll_axis_parent, atol=1e-12
            )
            np.testing.assert_allclose(
                t.rotor_pos_world[i], data.oMf[rotor.frame_id].translation, atol=1e-14
            )
        ee = fm.ee_frame_id
        np.testing.assert_allclose(t.ee_pos_world, data.oMf[ee].translation, atol=1e-14)
        J_ee = pin.getFrameJacobian(fm.model, data, ee, aligned).reshape(6, fm.nv)[:3]
        np.testing.assert_allclose(t.ee_jacobian_world, J_ee, atol=1e-12)
        drift = pin.getFrameClassicalAcceleration(fm.model, data, ee, aligned).linear
        np.testing.assert_allclose(t.ee_drift_world, drift, atol=1e-12)


# -- Clarabel's screened torque rows (control/flight_qp.py) --------------------------------------


def _screened_pair(
    fm: FlightModel, lim: FlightLimits, thrust_model: str
) -> tuple[FlightID, FlightID]:
    """The controller's stage (joints hard) through Clarabel, with and without screening."""
    w = FlightWeights.uniform(fm)
    args = (fm, w, lim, thrust_model, "cone", "clarabel")
    screened = FlightID(*args, hard_tasks=("joints",))  # type: ignore[arg-type]
    plain = FlightID(*args, hard_tasks=("joints",))  # type: ignore[arg-type]
    plain.screen_torque_rows = False
    assert screened.screen_torque_rows and screened._screen is not None
    return screened, plain


@pytest.mark.parametrize("thrust_model", ["vector", "axis"])
@pytest.mark.parametrize("robot_name", ["dynarm3", "dynarm4x2"])
def test_screened_torque_rows_give_the_same_optimum(robot_name: str, thrust_model: str) -> None:
    """Torques free of their limits: the QP without the torque rows is accepted at every state,
    and it is the optimum of the QP with them (same cost to 1e-8, points to Clarabel's 1e-3)."""
    fm = FlightModel(RobotModel.from_file(ROBOT_FILES[robot_name]))
    screened, plain = _screened_pair(fm, FlightLimits.of(fm), thrust_model)
    states = _states(fm, 8, seed=8)
    for terms, targets in states:
        a, b = screened.solve(terms, targets), plain.solve(terms, targets)
        assert not any(label.startswith("tau.") for label in a.active_limits)
        assert a.objective == pytest.approx(b.objective, rel=1e-8, abs=1e-8)
        np.testing.assert_allclose(a.thrust, b.thrust, atol=1e-3)
        assert a.residual <= 1e-9 and a.status in ("optimal", "AlmostSolved")
    assert screened.screen_fallbacks == 0  # every step was solved without the torque rows
    assert plain.screen_fallbacks == 0 and plain._clarabel_screened is None


@pytest.mark.parametrize("thrust_model", ["vector", "axis"])
def test_screened_solve_outside_a_torque_limit_is_solved_again(thrust_model: str) -> None:
    """Torque limits at 5 %: where the QP without the torque rows leaves a limit, the step is
    solved again with them — the very result of the unscreened QP, within every limit."""
    fm = FlightModel(RobotModel.from_file(ROBOT_FILES["dynarm3"]))
    full = FlightLimits.of(fm)
    lim = FlightLimits(0.05 * full.tau_min, 0.05 * full.tau_max, full.thrust_min, full.thrust_max)
    screened, plain = _screened_pair(fm, lim, thrust_model)
    left = 0
    for terms, targets in _states(fm, 8, seed=8):
        before = screened.screen_fallbacks
        a, b = screened.solve(terms, targets), plain.solve(terms, targets)
        if screened.screen_fallbacks > before:
            left += 1
            for name in ("qdd", "tau", "thrust"):
                np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert np.all(a.tau <= lim.tau_max + 1e-6) and np.all(a.tau >= lim.tau_min - 1e-6)
        assert a.objective == pytest.approx(b.objective, rel=1e-8, abs=1e-8)
    assert left > 0
