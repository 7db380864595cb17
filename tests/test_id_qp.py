"""ID QP (eqs. 3-6): closed-form cases, form equivalence, backend agreement, limits, infeasibility."""

from __future__ import annotations

import numpy as np
import pytest

from dynarm_cli.control.id_qp import IDLimits, IDWeights, TorqueThrustID
from dynarm_cli.control.solvers import installed_solvers
from dynarm_cli.errors import InfeasibleIDError, SolverNotAvailableError
from dynarm_cli.model.dynamics import compute_dynamics_terms
from dynarm_cli.model.robot import RobotModel
from tests.conftest import ONE_LINK_D, ONE_LINK_L, ONE_LINK_M

G = 9.81
SOLVERS = installed_solvers()
#: λ agreement required between any backend and the reference (daqp) [N]
LAMBDA_TOL = {s: 1e-4 for s in SOLVERS}


def _limits(robot: RobotModel, which: str = "peak") -> IDLimits:
    lo, hi = robot.torque_limits("peak" if which == "peak" else "rated")
    return IDLimits(lo, hi, robot.thrust_min, robot.thrust_max)


def _weights(robot: RobotModel, w1: float, w2: float) -> IDWeights:
    return IDWeights(np.full(robot.nq, w1), np.full(robot.nr, w2))


def _hold_terms(robot: RobotModel) -> object:
    data = robot.model.createData()
    z = np.zeros(robot.nq)
    return compute_dynamics_terms(robot, data, z, z, z)


@pytest.mark.parametrize("solver", SOLVERS)
@pytest.mark.parametrize("form", ["reduced", "full"])
def test_one_link_holding_still_closed_form(one_link: RobotModel, solver: str, form: str) -> None:
    """min w1 τ² + w2 λ² s.t. τ + Bλ = r:  λ* = w1 B r / (w1 B² + w2), τ* = w2 r / (w1 B² + w2)."""
    w1, w2 = 1.0, 0.5
    terms = _hold_terms(one_link)
    r = -ONE_LINK_M * G * ONE_LINK_D  # pitch about +y: gravity pulls the link towards +pitch
    B = -ONE_LINK_L
    assert terms.rnea[0] == pytest.approx(r, rel=1e-6)
    assert terms.thrust_map[0, 0] == pytest.approx(B, rel=1e-12)
    idq = TorqueThrustID(
        one_link,
        _weights(one_link, w1, w2),
        _limits(one_link),
        form,
        solver,
        skip_qp_when_inactive=False,
    )
    out = idq.solve(terms)
    lam = w1 * B * r / (w1 * B * B + w2)
    tau = w2 * r / (w1 * B * B + w2)
    assert out.status == "optimal"
    assert out.thrust[0] == pytest.approx(lam, abs=1e-5)
    assert out.tau[0] == pytest.approx(tau, abs=1e-5)
    assert out.residual <= 1e-6


@pytest.mark.parametrize("solver", SOLVERS)
def test_one_link_thrust_limit_binds(one_link: RobotModel, solver: str) -> None:
    """With λ_max below λ*, λ = λ_max and the joint carries the rest."""
    terms = _hold_terms(one_link)
    lim = _limits(one_link)
    lim = IDLimits(lim.tau_min, lim.tau_max, lim.thrust_min, np.array([2.0]))
    out = TorqueThrustID(one_link, _weights(one_link, 1.0, 0.01), lim, "reduced", solver).solve(
        terms
    )
    assert out.thrust[0] == pytest.approx(2.0, abs=1e-5)
    assert out.tau[0] == pytest.approx(-ONE_LINK_M * G * ONE_LINK_D + ONE_LINK_L * 2.0, abs=1e-5)
    assert "thrust.rotor1:max" in out.active_limits


def test_infeasible_names_limits_and_time(one_link: RobotModel) -> None:
    terms = _hold_terms(one_link)
    lim = IDLimits(np.array([-1.0]), np.array([1.0]), np.array([0.0]), np.array([1.0]))
    idq = TorqueThrustID(one_link, _weights(one_link, 1.0, 1.0), lim, "reduced", "daqp")
    with pytest.raises(InfeasibleIDError, match=r"t=0\.2500 s.*tau\.pitch:min.*thrust\.rotor1:max"):
        idq.solve(terms, t=0.25)


def test_least_violation_policy_flags_and_continues(one_link: RobotModel) -> None:
    terms = _hold_terms(one_link)
    lim = IDLimits(np.array([-1.0]), np.array([1.0]), np.array([0.0]), np.array([1.0]))
    idq = TorqueThrustID(
        one_link, _weights(one_link, 1.0, 1.0), lim, "full", "daqp", on_infeasible="least_violation"
    )
    out = idq.solve(terms)
    assert out.flagged and out.status == "least_violation"
    assert out.tau[0] == pytest.approx(-1.0) and out.thrust[0] == pytest.approx(1.0)
    # the motion is missed by exactly what the limits cannot supply
    assert out.residual == pytest.approx(ONE_LINK_M * G * ONE_LINK_D - 1.0 - ONE_LINK_L, rel=1e-4)


def test_unknown_solver_says_how_to_install(one_link: RobotModel) -> None:
    with pytest.raises(
        SolverNotAvailableError, match=r"'nosuch' is not installed.*not a qpsolvers backend"
    ):
        TorqueThrustID(one_link, _weights(one_link, 1, 1), _limits(one_link), "reduced", "nosuch")


def _random_terms(robot: RobotModel, seed: int, n: int) -> list[object]:
    rng = np.random.default_rng(seed)
    data = robot.model.createData()
    out = []
    for _ in range(n):
        q = rng.uniform(0.6 * robot.q_lower, 0.6 * robot.q_upper)
        qd = rng.normal(scale=1.0, size=robot.nq)
        qdd = rng.normal(scale=3.0, size=robot.nq)
        out.append(compute_dynamics_terms(robot, data, q, qd, qdd))
    return out


@pytest.mark.parametrize("w2", [10.0, 1.0, 0.1, 0.01])
def test_backends_and_forms_agree(robot: RobotModel, w2: float) -> None:
    """Every installed backend, both forms: same λ (1e-4 N), residual ≤ 1e-6, limits honoured."""
    weights, limits = _weights(robot, 1.0, w2), _limits(robot)
    ref_id = TorqueThrustID(
        robot, weights, limits, "reduced", "daqp", on_infeasible="least_violation"
    )
    for terms in _random_terms(robot, seed=int(w2 * 100), n=4):
        ref = ref_id.solve(terms)
        if ref.flagged:
            continue
        for solver in SOLVERS:
            for form in ("reduced", "full"):
                out = TorqueThrustID(
                    robot,
                    weights,
                    limits,
                    form,
                    solver,
                    skip_qp_when_inactive=False,  # type: ignore[arg-type]
                ).solve(terms)
                # HiGHS ends the full form in kSolveError with a correct point (see solvers.py)
                ok = ("optimal", "unverified") if solver == "highs" else ("optimal",)
                assert out.status in ok, (solver, form, out.status)
                np.testing.assert_allclose(
                    out.thrust, ref.thrust, atol=LAMBDA_TOL[solver], err_msg=f"{solver}/{form}"
                )
                assert out.residual <= 1e-6, (solver, form, out.residual)
                assert np.all(out.tau >= limits.tau_min - 1e-6) and np.all(
                    out.tau <= limits.tau_max + 1e-6
                )
                assert np.all(out.thrust >= limits.thrust_min - 1e-6)
                assert np.all(out.thrust <= limits.thrust_max + 1e-6)


def test_duals_reported(dynarm3: RobotModel) -> None:
    terms = _random_terms(dynarm3, 7, 1)[0]
    out = TorqueThrustID(
        dynarm3, _weights(dynarm3, 1, 0.1), _limits(dynarm3), "full", "daqp"
    ).solve(terms)
    assert out.dual_eq is not None and out.dual_eq.shape == (dynarm3.nq,)
    # stationarity of the full form: 2 W x + Aᵀ y + z_box = 0 for the torque block
    assert out.dual_box is not None
    np.testing.assert_allclose(2 * out.tau + out.dual_eq + out.dual_box[: dynarm3.nq], 0, atol=1e-6)


def test_polish_certifies_the_exact_optimum(dynarm3: RobotModel) -> None:
    """A point 1e-4 off the optimum is polished onto it; a wrong active set is not certified."""
    import qpsolvers

    from dynarm_cli.control.id_qp import build_id_problem
    from dynarm_cli.control.polish import polish

    rng = np.random.default_rng(21)
    weights, limits = _weights(dynarm3, 1.0, 0.01), _limits(dynarm3)
    certified = 0
    for terms in _random_terms(dynarm3, seed=22, n=10):
        problem = build_id_problem(terms, weights, limits, "reduced")  # type: ignore[arg-type]
        exact = qpsolvers.solve_problem(problem, solver="daqp").x
        if exact is None:
            continue
        x, ok = polish(problem, exact + rng.normal(scale=1e-4, size=exact.size))
        assert ok
        np.testing.assert_allclose(x, exact, atol=1e-9)
        certified += 1
        # all thrusts forced onto their upper bound: not a KKT point unless it is the optimum
        wrong = limits.thrust_max.copy()
        x_wrong, ok_wrong = polish(problem, wrong, active_tols=(1e-6,))
        if not np.allclose(exact, wrong, atol=1e-6):
            assert not ok_wrong and np.array_equal(x_wrong, wrong)
    assert certified >= 5


@pytest.mark.parametrize("w2", [10.0, 0.01])
def test_fast_paths_match_the_qpsolvers_path(robot: RobotModel, w2: float) -> None:
    """Unconstrained shortcut and daqp's own API give the qpsolvers result, with the same duals."""
    weights, limits = _weights(robot, 1.0, w2), _limits(robot)
    kinds = {"unconstrained": 0, "optimal": 0}
    for terms in _random_terms(robot, seed=31, n=12):
        ref_id = TorqueThrustID(
            robot,
            weights,
            limits,
            "reduced",
            "daqp",
            on_infeasible="least_violation",
            skip_qp_when_inactive=False,
            direct_api=False,
        )
        ref = ref_id.solve(terms)
        if ref.flagged:
            continue
        fast = TorqueThrustID(robot, weights, limits, "reduced", "daqp").solve(terms)
        direct = TorqueThrustID(
            robot, weights, limits, "reduced", "daqp", skip_qp_when_inactive=False
        ).solve(terms)
        kinds[fast.status] += 1
        for out in (fast, direct):
            np.testing.assert_allclose(out.thrust, ref.thrust, atol=1e-9)
            np.testing.assert_allclose(out.tau, ref.tau, atol=1e-9)
        assert direct.dual_box is not None and ref.dual_box is not None
        np.testing.assert_allclose(direct.dual_box, ref.dual_box, atol=1e-7)
        assert direct.dual_ineq is not None and ref.dual_ineq is not None
        np.testing.assert_allclose(direct.dual_ineq, ref.dual_ineq, atol=1e-7)
        if fast.status == "unconstrained":
            assert fast.active_limits == ()
    assert kinds["unconstrained"] > 0 or w2 < 0.1
    assert sum(kinds.values()) >= 4


@pytest.mark.parametrize("form", ["reduced", "full"])
def test_solve_batch_rows_equal_single_step_solves(robot: RobotModel, form: str) -> None:
    """Planning's batched ID gives, row by row, what :meth:`solve` gives (QP steps included)."""
    weights, limits = _weights(robot, 1.0, 0.1), _limits(robot)
    ident = TorqueThrustID(robot, weights, limits, form, "daqp", on_infeasible="least_violation")  # type: ignore[arg-type]
    terms = _random_terms(robot, seed=77, n=30)
    rnea = np.array([t.rnea for t in terms])  # type: ignore[attr-defined]
    thrust_map = np.array([t.thrust_map for t in terms])  # type: ignore[attr-defined]
    batch = ident.solve_batch(rnea, thrust_map, np.arange(30) * 1e-3)
    assert len(batch) == 30
    statuses = set()
    for k, t in enumerate(terms):
        one = ident.solve(t)  # type: ignore[arg-type]
        row = batch.step(k)
        statuses.add(one.status)
        assert row.status == one.status == batch.status[k]
        assert row.active_limits == one.active_limits
        assert row.flagged == one.flagged == bool(batch.flagged[k])
        np.testing.assert_allclose(row.thrust, one.thrust, atol=1e-9)
        np.testing.assert_allclose(batch.tau[k], one.tau, atol=1e-9)
        np.testing.assert_allclose(batch.tau_by_thrust[k], one.tau_by_thrust, atol=1e-9)
        assert batch.residual[k] == pytest.approx(one.residual, abs=1e-9)
        assert batch.objective[k] == pytest.approx(one.objective, rel=1e-9)
        for a, b in (
            (row.dual_eq, one.dual_eq),
            (row.dual_ineq, one.dual_ineq),
            (row.dual_box, one.dual_box),
        ):
            assert (a is None) == (b is None)
            if a is not None and b is not None:
                np.testing.assert_allclose(a, b, atol=1e-7)
    # the seeded states include steps where a limit binds, so both branches are exercised
    assert "unconstrained" in statuses and statuses - {"unconstrained"}


def test_solve_batch_without_the_shortcut_runs_the_qp_everywhere(dynarm3: RobotModel) -> None:
    weights, limits = _weights(dynarm3, 1.0, 0.1), _limits(dynarm3)
    ident = TorqueThrustID(dynarm3, weights, limits, "reduced", "daqp", skip_qp_when_inactive=False)
    terms = _random_terms(dynarm3, seed=5, n=5)
    batch = ident.solve_batch(
        np.array([t.rnea for t in terms]),  # type: ignore[attr-defined]
        np.array([t.thrust_map for t in terms]),  # type: ignore[attr-defined]
        np.zeros(5),
    )
    assert "unconstrained" not in batch.status and len(batch.qp_steps) == 5
