"""The flight ID's unconstrained shortcut (FlightID(skip_qp_when_inactive=True), the flight
controller's default): its kernel against numpy's KKT solve, and the solves against the full
formulation through the backends at seeded random states, on steps where no limit binds (the
shortcut answers) and where one does (the backend does)."""

from __future__ import annotations

import numpy as np
import pytest

from dynarm_cli.control.flight_condense import unconstrained_point
from dynarm_cli.control.flight_controller import FlightController, FlightControllerSettings
from dynarm_cli.control.flight_qp import ACTIVE_TOL, FlightID
from dynarm_cli.control.flight_tasks import BaseTarget
from dynarm_cli.control.flight_types import FlightLimits, FlightWeights, TaskName
from dynarm_cli.errors import FlightInfeasibleError
from dynarm_cli.model.floating import FlightModel
from dynarm_cli.model.robot import RobotModel
from tests.test_flight_condensed import HARD, POSTURES, ROBOTS, _states

#: max |Δ| of q̈, τ, f against the full formulation (as tests/test_flight_condensed.py).
TOLERANCE = {"daqp": 1e-9, "clarabel": 1e-3}


def _kkt(P: np.ndarray, E: np.ndarray, e: np.ndarray) -> np.ndarray:
    """argmin ½ dᵀPd subject to E d = e, by numpy's dense KKT solve."""
    nz, ne = P.shape[0], E.shape[0]
    K = np.block([[P, E.T], [E, np.zeros((ne, ne))]])
    return np.linalg.solve(K, np.concatenate([np.zeros(nz), e]))[:nz]


def test_unconstrained_point_kernel_equals_the_kkt_solve() -> None:
    rng = np.random.default_rng(11)
    nz, ne, ni = 7, 2, 5
    G = rng.normal(size=(nz, nz))
    P = G @ G.T + 0.1 * np.eye(nz)
    A = rng.normal(size=(ne + ni + 4, nz))
    b = rng.normal(size=ne + ni + 4)
    want = _kkt(P, A[:ne], b[:ne])
    slack = b - A @ want
    # inequality rows and the cone strictly satisfied at the KKT point
    b[ne : ne + ni] += 1.0 - slack[ne : ne + ni]
    b[ne + ni] += 1.0 + np.linalg.norm(slack[ne + ni + 1 :]) - slack[ne + ni]
    d = np.empty(nz)
    assert unconstrained_point(P, A, b, ne, ni, 1, ACTIVE_TOL, d)
    np.testing.assert_allclose(d, want, atol=1e-10)
    np.testing.assert_allclose(A[:ne] @ d, b[:ne], atol=1e-10)
    # no equality rows: the minimiser is d = 0, inside when every b > margin
    assert unconstrained_point(P, A[ne:], np.abs(b[ne:]) + 1.0, 0, ni, 1, ACTIVE_TOL, d)
    assert not d.any()
    # a row inside by less than the margin, a cone left, dependent equality rows, P indefinite
    for row in (ne + 2, ne + ni):
        tight = b.copy()
        tight[row] -= (b - A @ want)[row] - (0.5 * ACTIVE_TOL if row < ne + ni else -0.1)
        assert not unconstrained_point(P, A, tight, ne, ni, 1, ACTIVE_TOL, d)
    twin = A.copy()
    twin[1] = twin[0]
    assert not unconstrained_point(P, twin, b, ne, ni, 1, ACTIVE_TOL, d)
    assert not unconstrained_point(-P, A, b, ne, ni, 1, ACTIVE_TOL, d)


@pytest.fixture(scope="module")
def models() -> dict[str, FlightModel]:
    return {name: FlightModel(RobotModel.from_file(path)) for name, path in sorted(ROBOTS.items())}


@pytest.mark.parametrize(
    ("thrust_model", "form", "solver"),
    [("vector", "cone", "clarabel"), ("vector", "polyhedral", "daqp"), ("axis", "polyhedral", "daqp")],
)  # fmt: skip
def test_shortcut_equals_the_full_formulation(
    models: dict[str, FlightModel], thrust_model: str, form: str, solver: str
) -> None:
    """Every robot, every set of hard tasks, torque limits at 5 % (many steps bind: the backend
    answers) and at 100 % (many do not: the shortcut answers, with equality rows when a task is
    hard): the point is the full formulation's, and ``unconstrained`` means no limit is active."""
    tol = TOLERANCE[solver]
    taken = taken_with_equalities = backend = 0
    for name, fm in models.items():
        full = FlightLimits.of(fm)
        states = _states(fm, name, 8, seed=23)
        for scale in (0.05, 1.0):
            lim = FlightLimits(
                scale * full.tau_min, scale * full.tau_max, full.thrust_min, full.thrust_max
            )
            for hard in HARD:
                args = (fm, FlightWeights.uniform(fm), lim, thrust_model, form, solver)
                fast = FlightID(*args, hard_tasks=hard, skip_qp_when_inactive=True)  # type: ignore[arg-type]
                ref = FlightID(*args, hard_tasks=hard, condensed=False)  # type: ignore[arg-type]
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
                    assert a.residual <= 1e-9
                    if a.status != "unconstrained":
                        backend += 1
                        assert a.status in ("optimal", "AlmostSolved")
                        continue
                    taken += 1
                    taken_with_equalities += fast.n_eq > 0
                    assert a.active_limits == () and b.active_limits == ()
                    assert a.objective == pytest.approx(b.objective, rel=1e-8, abs=1e-8)
                    if "ee" in hard:  # the equality rows hold at the shortcut's point
                        acc = terms.ee_jacobian_world @ a.qdd + terms.ee_drift_world
                        np.testing.assert_allclose(acc, targets.ee, atol=1e-8)
                    if "base" in hard:
                        np.testing.assert_allclose(a.qdd[:6], targets.base, atol=1e-8)
    # both branches taken, the shortcut also with equality rows: no check is idle
    assert taken > 0 and backend > 0 and taken_with_equalities > 0


def test_shortcut_off_solves_every_step_through_the_backend(dynarm3: RobotModel) -> None:
    fm = FlightModel(dynarm3)
    terms, targets = _states(fm, "dynarm3", 1, seed=3)[0]
    args = (fm, FlightWeights.uniform(fm), FlightLimits.of(fm), "vector", "polyhedral", "daqp")
    hard: tuple[TaskName, ...] = ("joints",)
    on = FlightID(*args, hard_tasks=hard, skip_qp_when_inactive=True)  # type: ignore[arg-type]
    off = FlightID(*args, hard_tasks=hard)  # type: ignore[arg-type]
    a, b = on.solve(terms, targets), off.solve(terms, targets)
    assert (a.status, b.status) == ("unconstrained", "optimal")
    np.testing.assert_allclose(a.thrust, b.thrust, atol=1e-9)
    # the full formulation has no shortcut (the reference path)
    full = FlightID(*args, hard_tasks=hard, condensed=False, skip_qp_when_inactive=True)  # type: ignore[arg-type]
    assert not full.skip_qp_when_inactive
    assert full.solve(terms, targets).status == "optimal"


def test_controller_with_and_without_the_shortcut_gives_the_same_commands(
    dynarm3: RobotModel,
) -> None:
    """The flight controller's steps (both stages) with the shortcut (its default) and with every
    step through daqp: the same commands to round-off, over a sequence of perturbed states."""
    fm = FlightModel(dynarm3)
    posture = dynarm3.posture(POSTURES["dynarm3"])
    target = BaseTarget.hold(np.zeros(3), np.eye(3))
    w, lim = FlightWeights.uniform(fm), FlightLimits.of(fm)
    settings = [
        FlightControllerSettings(form="polyhedral", solver="daqp", skip_qp_when_inactive=skip)
        for skip in (True, False)
    ]
    ctrls = [FlightController(fm, w, lim, posture, target, s) for s in settings]
    rng = np.random.default_rng(8)
    statuses = set()
    for k in range(20):
        qj = posture + rng.uniform(-0.05, 0.05, fm.n_joints)
        q = fm.configuration(qj, rng.normal(0, 0.02, 3))
        v = rng.normal(0, 0.1, fm.nv)
        a, b = (c.step(q, v, 1e-3 * k) for c in ctrls)
        statuses.add((a.applied.status, b.applied.status))
        np.testing.assert_allclose(a.tau, b.tau, atol=1e-9)
        np.testing.assert_allclose(a.thrust, b.thrust, atol=1e-9)
        np.testing.assert_allclose(a.gimbal_command, b.gimbal_command, atol=1e-12)
    assert ("unconstrained", "optimal") in statuses


@pytest.mark.parametrize(
    ("thrust_model", "form", "solver"),
    [("vector", "cone", "clarabel"), ("vector", "polyhedral", "daqp"), ("axis", "polyhedral", "daqp")],
)  # fmt: skip
def test_one_compiled_step_equals_the_separate_kernels(
    models: dict[str, FlightModel], thrust_model: str, form: str, solver: str
) -> None:
    """flight_shortcut.condensed_step (packed inputs) against the separate compiled calls it
    replaces (thrust rows and condensation, the shortcut's test, expansion, result): the same
    QP arrays and the same result, bit for bit."""
    fm = models["dragon4"]
    full = FlightLimits.of(fm)
    lim = FlightLimits(0.05 * full.tau_min, 0.05 * full.tau_max, full.thrust_min, full.thrust_max)
    args = (fm, FlightWeights.uniform(fm), lim, thrust_model, form, solver)
    taken = 0
    for hard in HARD:
        fused = FlightID(*args, hard_tasks=hard, skip_qp_when_inactive=True)  # type: ignore[arg-type]
        parts = FlightID(*args, hard_tasks=hard)  # type: ignore[arg-type]
        for terms, targets in _states(fm, "dragon4", 6, seed=29):
            try:
                a = fused.solve(terms, targets)
            except FlightInfeasibleError:
                a = None
            shifted = parts._fill(terms, targets)
            for name in ("_P", "_q", "_A", "_b", "_Q", "_q0", "_T", "_t0", "_z_hat"):
                assert np.array_equal(getattr(fused, name), getattr(parts, name)), name
            if a is None or a.status != "unconstrained":
                continue
            taken += 1
            d = parts._d
            assert shifted
            assert unconstrained_point(
                parts._P, parts._A, parts._b, parts.n_eq, parts.n_ineq, len(parts.layout.soc),
                ACTIVE_TOL, d,
            )  # fmt: skip
            b = parts._result(terms, targets, parts._full_x(d), "unconstrained", 0.0)
            for field in ("qdd", "tau", "thrust", "thrust_magnitude"):
                assert np.array_equal(getattr(a, field), getattr(b, field)), field
            assert (a.residual, a.solver_residual, a.qdd_correction, a.objective) == (
                b.residual, b.solver_residual, b.qdd_correction, b.objective,
            )  # fmt: skip
            assert a.active_limits == b.active_limits
    assert taken > 0
