"""The condensed flight ID (control/flight_condense.py, FlightID(condensed=True), the default)
against the full formulation over (q̈, τ, u) at seeded random states: the same solution per
solver to a stated tolerance, the dynamics on every row, and its kernels against numpy."""

from __future__ import annotations

import numpy as np
import pytest

from dynarm_cli.control.flight_condense import (
    condense_dynamics,
    shift_to_unconstrained,
)
from dynarm_cli.control.flight_qp import FlightID
from dynarm_cli.control.flight_types import FlightLimits, FlightTargets, FlightWeights, TaskName
from dynarm_cli.errors import FlightInfeasibleError
from dynarm_cli.model.floating import FlightModel, FlightTerms
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.numerics import cholesky_solve_inplace
from tests.conftest import ROBOT_FILES, ROOT

ROBOTS = {**ROBOT_FILES, "dragon4": ROOT / "robots" / "dragon4" / "robot.yaml"}
#: Deformed postures inside each robot's joint limits (dynarm3: the hover posture).
POSTURES = {
    "dynarm3": {"joint1_pitch": 0.2, "joint2_yaw": 2.0, "joint3_yaw": 2.0},
    "dynarm4x2": {},
    "dragon4": {"joint2_yaw": 0.6, "joint3_yaw": 0.6, "joint4_yaw": 0.6},
}
#: Per solver: max |Δ| of q̈, τ, f between the two formulations, and of the cost (relative).
#: daqp is an active-set method: the same vertex to round-off (the cost, up to 1e7 here with
#: infeasible-looking soft targets, then moves by its gradient times that). Clarabel stops at a
#: 1e-10 relative gap, and where a thrust limit binds the optimum is flat to ~1e-4 N along the
#: constraint (dynarm4x2, docs/performance.md): the points agree to 1e-3, the costs to 1e-8.
#: daqp's points to 5e-8: the two formulations round differently, and the same terms changed at
#: their rounding (1e-15 relative) move them apart by up to 9.4e-9 on dynarm3 (30 draws).
TOLERANCE = {"daqp": (5e-8, 1e-8), "clarabel": (1e-3, 1e-8)}
HARD: list[tuple[TaskName, ...]] = [(), ("base",), ("joints",), ("ee",), ("base", "joints")]


def _states(
    fm: FlightModel, name: str, count: int, seed: int
) -> list[tuple[FlightTerms, FlightTargets]]:
    rng = np.random.default_rng(seed)
    ref = fm.robot.posture(POSTURES[name])
    gi = fm.robot.vectoring_idx
    out = []
    for _ in range(count):
        qj = ref + rng.uniform(-0.1, 0.1, fm.n_joints)
        qj[gi] = rng.uniform(-0.3, 0.3, len(gi))
        quat = np.concatenate([rng.normal(0, 0.05, 3), [1.0]])
        q = fm.configuration(qj, rng.normal(0, 0.1, 3), quat)
        targets = FlightTargets(
            base=rng.normal(0, 0.5, 6),
            ee=rng.normal(0, 0.5, 3),
            joints=rng.normal(0, 0.5, fm.n_joints),
        )
        out.append((fm.compute(q, rng.normal(0, 0.2, fm.nv)), targets))
    return out


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def case(request: pytest.FixtureRequest) -> tuple[str, FlightModel, FlightLimits]:
    fm = FlightModel(RobotModel.from_file(ROBOTS[request.param]))
    full = FlightLimits.of(fm)
    # torque limits at 5 %: torque rows bind at some states, the thrust limits at others
    lim = FlightLimits(0.05 * full.tau_min, 0.05 * full.tau_max, full.thrust_min, full.thrust_max)
    return request.param, fm, lim


@pytest.mark.parametrize(
    ("thrust_model", "form", "solver"),
    [("vector", "cone", "clarabel"), ("vector", "polyhedral", "daqp"), ("axis", "polyhedral", "daqp"),
     ("axis", "polyhedral", "clarabel")],
)  # fmt: skip
def test_condensed_equals_the_full_formulation(
    case: tuple[str, FlightModel, FlightLimits], thrust_model: str, form: str, solver: str
) -> None:
    name, fm, lim = case
    tol, obj_tol = TOLERANCE[solver]
    states = _states(fm, name, 8, seed=21)
    solved = bound = 0
    for hard in HARD:
        args = (fm, FlightWeights.uniform(fm), lim, thrust_model, form, solver)
        fast = FlightID(*args, hard_tasks=hard)  # type: ignore[arg-type]
        ref = FlightID(*args, hard_tasks=hard, condensed=False)  # type: ignore[arg-type]
        assert fast.condensed and not ref.condensed
        assert fast.nx < ref.nx
        for terms, targets in states:
            try:
                b = ref.solve(terms, targets)
            except FlightInfeasibleError:
                with pytest.raises(FlightInfeasibleError, match=r"flight ID infeasible"):
                    fast.solve(terms, targets)
                continue
            a = fast.solve(terms, targets)
            for field in ("qdd", "tau", "thrust"):
                np.testing.assert_allclose(getattr(a, field), getattr(b, field), atol=tol)
            assert a.objective == pytest.approx(b.objective, rel=obj_tol, abs=obj_tol)
            if solver == "daqp":
                assert a.active_limits == b.active_limits
            # the dynamics on all rows, base rows included, recomputed from (q̈, τ, f)
            B = terms.thrust_map_vector if thrust_model == "vector" else terms.thrust_map_axis
            u = a.thrust.ravel() if thrust_model == "vector" else a.thrust_magnitude
            rows = terms.mass_matrix @ a.qdd + terms.bias - B @ u
            rows[fm.n_base :] -= a.tau
            assert np.abs(rows).max() <= 1e-9
            assert a.residual <= 1e-9 and a.solver_residual <= 1e-9
            assert np.all(a.tau <= lim.tau_max + 1e-6) and np.all(a.tau >= lim.tau_min - 1e-6)
            assert np.all(a.thrust_magnitude <= lim.thrust_max + 1e-6)
            if "joints" in hard:
                np.testing.assert_allclose(a.qdd[fm.n_base :], targets.joints, atol=1e-12)
            solved += 1
            bound += any(lbl.startswith("tau.") for lbl in a.active_limits)
    assert solved >= len(HARD) * len(states) // 2
    assert bound > 0  # the torque rows in z bind somewhere: they are checked, not idle


def test_fixed_base_condensed_is_the_reduced_paper_problem(dynarm3: RobotModel) -> None:
    """Base fixed, joints hard: z = λ alone (the paper's reduced problem), τ = M q̈ + h − B λ."""
    fm = FlightModel(dynarm3, "fixed")
    ident = FlightID(
        fm, FlightWeights.uniform(fm), FlightLimits.of(fm), "axis", solver="daqp",
        hard_tasks=("joints",),
    )  # fmt: skip
    assert ident.nx == fm.nr and ident.n_eq == 0
    rng = np.random.default_rng(4)
    q = dynarm3.posture({}) + rng.uniform(-0.3, 0.3, fm.n_joints)
    terms = fm.compute(q, rng.normal(0, 0.2, fm.nv))
    qdd = rng.normal(0, 0.5, fm.n_joints)
    res = ident.solve(terms, FlightTargets(joints=qdd))
    np.testing.assert_allclose(res.qdd, qdd, atol=1e-15)
    want = terms.mass_matrix @ qdd + terms.bias - terms.thrust_map_axis @ res.thrust_magnitude
    np.testing.assert_allclose(res.tau, want, atol=1e-10)


def test_condense_dynamics_kernel_equals_numpy(dynarm3: RobotModel) -> None:
    fm = FlightModel(dynarm3)
    (terms, targets), *_ = _states(fm, "dynarm3", 1, seed=8)
    M, h, B = terms.mass_matrix, terms.bias, terms.thrust_map_vector
    nv, n, nu = fm.nv, fm.n_joints, B.shape[1]
    for joints_hard in (False, True):
        col_u = 0 if joints_hard else n
        nz = col_u + nu
        Q, q0, T, t0 = np.empty((nv, nz)), np.empty(nv), np.empty((n, nz)), np.empty(n)
        a_j = np.asarray(targets.joints)
        condense_dynamics(M, h, B, 6, col_u, joints_hard, a_j, Q, q0, T, t0)
        rng = np.random.default_rng(1)
        z = rng.normal(size=nz)
        qdd = q0 + Q @ z
        u = z[col_u:]
        if joints_hard:
            np.testing.assert_allclose(qdd[6:], a_j, atol=1e-15)
        else:
            np.testing.assert_allclose(qdd[6:], z[:n], atol=1e-15)
        rows = M @ qdd + h - B @ u
        np.testing.assert_allclose(rows[:6], 0.0, atol=1e-10)  # base rows hold for any z
        np.testing.assert_allclose(t0 + T @ z, rows[6:], atol=1e-10)  # τ from the joint rows


def test_cholesky_and_shift_kernels() -> None:
    rng = np.random.default_rng(6)
    G = rng.normal(size=(7, 7))
    A = G @ G.T + 0.1 * np.eye(7)
    X = rng.normal(size=(7, 3))
    want = np.linalg.solve(A, X)
    factor = A.copy()
    ok = cholesky_solve_inplace(factor, X)  # the factor the flight kernels use
    assert ok
    np.testing.assert_allclose(np.tril(factor), np.linalg.cholesky(A), atol=1e-12)
    np.testing.assert_allclose(X, want, atol=1e-10)
    ok = cholesky_solve_inplace(np.diag([1.0, 0.0, 1.0]), np.ones((3, 1)))
    assert not ok
    # the shift: ẑ = −P⁻¹p, b − A ẑ, p = 0; a singular P leaves everything as it was
    p, rows = rng.normal(size=7), rng.normal(size=(4, 7))
    b = rng.normal(size=4)
    p2, b2, z_hat = p.copy(), b.copy(), np.empty(7)
    assert shift_to_unconstrained(A, p2, rows, b2, z_hat)
    np.testing.assert_allclose(z_hat, -np.linalg.solve(A, p), atol=1e-10)
    np.testing.assert_allclose(b2, b - rows @ z_hat, atol=1e-12)
    assert not p2.any()
    p3, b3 = p.copy(), b.copy()
    assert not shift_to_unconstrained(np.zeros((7, 7)), p3, rows, b3, z_hat)
    assert not z_hat.any() and np.array_equal(p3, p) and np.array_equal(b3, b)


def test_structure_sizes(dynarm3: RobotModel) -> None:
    """The direction stage of the flight controller (joints hard) is a QP over the 9 thrust
    components; with every task soft, over (q̈_j, f)."""
    fm = FlightModel(dynarm3)
    w, lim = FlightWeights.uniform(fm), FlightLimits.of(fm)
    hard_sets: list[tuple[TaskName, ...]] = [("joints",), ()]
    for hard in hard_sets:
        ident = FlightID(fm, w, lim, hard_tasks=hard)
        assert ident.nx == 3 * fm.nr + (0 if hard else fm.n_joints)
        assert ident.n_eq == 0  # no hard base / ee task, 2-DoF gimbals: no equality rows


def test_clarabel_falls_back_to_equilibration_when_the_fast_settings_stall() -> None:
    """dynarm4x2 with a hard end-effector task far beyond its 5 % torque limits: without
    equilibration Clarabel stalls (AlmostSolved after 80 iterations, a torque limit left); the
    second try with equilibration ends Solved on the full formulation's point."""
    fm = FlightModel(RobotModel.from_file(ROBOTS["dynarm4x2"]))
    full = FlightLimits.of(fm)
    lim = FlightLimits(0.05 * full.tau_min, 0.05 * full.tau_max, full.thrust_min, full.thrust_max)
    terms, targets = _states(fm, "dynarm4x2", 8, seed=21)[5]
    args = (fm, FlightWeights.uniform(fm), lim, "vector", "cone", "clarabel")
    ident = FlightID(*args, hard_tasks=("ee",))  # type: ignore[arg-type]
    assert ident._fallback_options is not None
    assert ident._fallback_options["equilibrate_enable"] is True
    res = ident.solve(terms, targets)
    assert str(ident._clarabel.solve().status) != "Solved"  # the fast settings alone stall
    ref = FlightID(*args, hard_tasks=("ee",), condensed=False).solve(terms, targets)  # type: ignore[arg-type]
    assert res.status == ref.status == "optimal"
    assert res.objective == pytest.approx(ref.objective, rel=1e-8)
    np.testing.assert_allclose(res.tau, ref.tau, atol=1e-3)
    # options naming equilibration switch the second try off: the caller's settings rule
    on = FlightID(*args, options={"equilibrate_enable": True})  # type: ignore[arg-type]
    assert on._fallback_options is None
