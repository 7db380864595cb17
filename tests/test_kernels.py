"""The compiled kernels against plain numpy/LAPACK on seeded random inputs."""

from __future__ import annotations

import numpy as np
import pytest

from dynarm_cli.control.kernels import (
    INSIDE,
    NOT_POSITIVE_DEFINITE,
    OUTSIDE,
    joint_pd_torque,
    pack_parameters,
    reduced_qp_data,
    unconstrained_optimum,
)
from dynarm_cli.model.kernels import thrust_map_from_jacobians
from dynarm_cli.planning.kernels import (
    CONVERGED,
    CONVERGED_AT_LIMIT,
    LEAVES_LIMITS,
    STEPPED,
    dls_step,
    eq7_acceleration,
    pinv_acceleration,
    pinv_velocity,
    predict_configuration,
)
from dynarm_cli.sim.guards import STATE_NOT_FINITE, STATE_OK, check_state


@pytest.mark.parametrize(("nq", "nr"), [(1, 1), (12, 3), (16, 8), (5, 7)])
def test_unconstrained_optimum_matches_numpy(nq: int, nr: int) -> None:
    rng = np.random.default_rng(nq * 100 + nr)
    for _ in range(20):
        B = rng.normal(size=(nq, nr))
        rnea = rng.normal(scale=5.0, size=nq)
        w1 = rng.uniform(0.1, 2.0, nq)
        w2 = rng.uniform(0.01, 1.0, nr)
        H = B.T @ (w1[:, None] * B) + np.diag(w2)
        lam = np.linalg.solve(H, B.T @ (w1 * rnea))
        tau = rnea - B @ lam
        lo = np.full(nq + nr, -1e3)
        hi = np.full(nq + nr, 1e3)
        out = np.empty(2 * nq + nr)
        code, residual, objective = unconstrained_optimum(
            B, rnea, pack_parameters(w1, w2, lo, hi), out
        )
        assert code == INSIDE
        np.testing.assert_allclose(out[nq : nq + nr], lam, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(out[:nq], tau, rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(out[nq + nr :], B @ lam, rtol=1e-10, atol=1e-10)
        assert residual <= 1e-12
        assert objective == pytest.approx(tau @ (w1 * tau) + lam @ (w2 * lam), rel=1e-12)


def test_unconstrained_optimum_reports_each_violated_limit() -> None:
    rng = np.random.default_rng(7)
    nq, nr = 6, 2
    B = rng.normal(size=(nq, nr))
    rnea = rng.normal(size=nq)
    w1, w2 = np.ones(nq), np.full(nr, 0.1)
    out = np.empty(2 * nq + nr)
    wide_lo, wide_hi = np.full(nq + nr, -1e3), np.full(nq + nr, 1e3)
    unconstrained_optimum(B, rnea, pack_parameters(w1, w2, wide_lo, wide_hi), out)
    x = out[: nq + nr].copy()
    for i in range(nq + nr):
        for side in ("lo", "hi"):
            lo, hi = wide_lo.copy(), wide_hi.copy()
            if side == "lo":
                lo[i] = x[i] + 1e-9
            else:
                hi[i] = x[i] - 1e-9
            code, _, _ = unconstrained_optimum(B, rnea, pack_parameters(w1, w2, lo, hi), out)
            assert code == OUTSIDE, (i, side)
    # exactly at the limit counts as inside (the paper's < taken as ≤)
    code, _, _ = unconstrained_optimum(B, rnea, pack_parameters(w1, w2, x.copy(), x.copy()), out)
    assert code == INSIDE


def test_unconstrained_optimum_detects_a_singular_hessian() -> None:
    B = np.zeros((4, 2))
    out = np.empty(10)
    params = pack_parameters(np.ones(4), np.zeros(2), np.full(6, -1.0), np.full(6, 1.0))
    code, _, _ = unconstrained_optimum(B, np.ones(4), params, out)
    assert code == NOT_POSITIVE_DEFINITE


@pytest.mark.parametrize("nr", [1, 3, 8])
def test_thrust_map_from_jacobians_matches_numpy(nr: int) -> None:
    rng = np.random.default_rng(nr)
    nq = 11
    jacobians = tuple(rng.normal(size=(6, nq)) for _ in range(nr))
    sigma = rng.normal(scale=0.02, size=nr)
    expected = np.stack([J[2] + s * J[5] for J, s in zip(jacobians, sigma, strict=True)], axis=1)
    np.testing.assert_array_equal(thrust_map_from_jacobians(jacobians, sigma), expected)


# --- planner kernels ---------------------------------------------------------------------------

SK = np.array([0, 2, 3, 5, 6], dtype=np.intp)  # skeleton columns of a 6×8 Jacobian
ZERO3 = np.zeros(3)  # end-effector position: the targets below are then the errors


def _damped_pinv(J: np.ndarray, damping: float) -> np.ndarray:
    return J.T @ np.linalg.inv(J @ J.T + damping * np.eye(3))


def test_dls_step_is_the_damped_least_squares_step() -> None:
    rng = np.random.default_rng(11)
    lo, hi = np.full(SK.size, -3.0), np.full(SK.size, 3.0)
    for _ in range(20):
        J6 = rng.normal(size=(6, 8))
        e = rng.normal(scale=0.01, size=3)
        q = rng.uniform(-1, 1, 8)
        q0 = q.copy()
        ee = rng.normal(size=3)  # the error is target − ee position
        code, err2 = dls_step(J6, ee + e, ee, q, SK, lo, hi, 1e-6, 10.0, 1e-18)
        assert code == STEPPED and err2 == pytest.approx(e @ e, rel=1e-9)
        expected = q0.copy()
        expected[SK] += _damped_pinv(J6[:3, SK], 1e-6) @ e
        np.testing.assert_allclose(q, expected, atol=1e-12)


def test_dls_step_trust_region_and_codes() -> None:
    rng = np.random.default_rng(12)
    J6 = rng.normal(size=(6, 8))
    e = np.array([1.0, -2.0, 0.5])
    lo, hi = np.full(SK.size, -3.0), np.full(SK.size, 3.0)
    q = np.zeros(8)
    assert dls_step(J6, e, ZERO3, q, SK, lo, hi, 1e-8, 0.05, 1e-18)[0] == STEPPED
    assert np.abs(q[SK]).max() == pytest.approx(0.05)  # scaled to max_step
    assert np.all(q[[1, 4, 7]] == 0.0)  # non-skeleton joints untouched
    q = np.zeros(8)
    tight = np.full(SK.size, 1e-3)
    assert dls_step(J6, e, ZERO3, q, SK, -tight, tight, 1e-8, 0.05, 1e-18)[0] == LEAVES_LIMITS
    assert np.all(q == 0.0)
    assert dls_step(J6, np.zeros(3), ZERO3, q, SK, lo, hi, 1e-8, 0.05, 1e-18)[0] == CONVERGED
    q[SK[2]] = hi[2]
    assert (
        dls_step(J6, np.zeros(3), ZERO3, q, SK, lo, hi, 1e-8, 0.05, 1e-18)[0] == CONVERGED_AT_LIMIT
    )


@pytest.mark.parametrize("consistent", [False, True])
def test_pinv_velocity_and_acceleration_match_numpy(consistent: bool) -> None:
    rng = np.random.default_rng(13 + consistent)
    damping = 1e-4
    for _ in range(20):
        J6, Jd6 = rng.normal(size=(6, 8)), rng.normal(size=(6, 8))
        v, a, drift = rng.normal(size=3), rng.normal(size=3), rng.normal(size=3)
        qd, pinv, y, ee_vel = np.full(8, 7.0), np.empty((SK.size, 3)), np.empty(3), np.empty(3)
        assert pinv_velocity(J6, SK, damping, v, qd, pinv, y, ee_vel)
        J = J6[:3, SK]
        P = _damped_pinv(J, damping)
        np.testing.assert_allclose(pinv, P, atol=1e-12)
        np.testing.assert_allclose(qd[SK], P @ v, atol=1e-12)
        np.testing.assert_allclose(ee_vel, J @ (P @ v), atol=1e-12)
        assert np.all(np.delete(qd, SK) == 7.0)
        qdd = np.full(8, 7.0)
        pinv_acceleration(J6, SK, pinv, y, a, drift, Jd6, consistent, qdd)
        expected = P @ (a - drift)
        if consistent:
            y_ref = np.linalg.solve(J @ J.T + damping * np.eye(3), v)
            expected += (np.eye(SK.size) - P @ J) @ (Jd6[:3, SK].T @ y_ref)
        np.testing.assert_allclose(qdd[SK], expected, atol=1e-10)
        assert np.all(np.delete(qdd, SK) == 7.0)


def test_pinv_velocity_reports_a_singular_jacobian() -> None:
    qd, pinv, y, ee_vel = np.zeros(8), np.empty((SK.size, 3)), np.empty(3), np.empty(3)
    assert not pinv_velocity(np.zeros((6, 8)), SK, 0.0, np.ones(3), qd, pinv, y, ee_vel)


def test_eq7_and_joint_pd_match_numpy() -> None:
    rng = np.random.default_rng(14)
    n = 9
    qdd_ff, kp, kd, q_des, q, qd_des, qd, ff = (rng.normal(size=n) for _ in range(8))
    np.testing.assert_allclose(
        eq7_acceleration(qdd_ff, kp, kd, q_des, q, qd_des, qd),
        qdd_ff + kp * (q_des - q) + kd * (qd_des - qd),
        atol=1e-14,
    )
    mask = (rng.uniform(size=n) > 0.5).astype(float)
    limit = np.full(n, 0.5)
    out = np.empty((2, n))
    joint_pd_torque(ff, mask, kp, kd, q_des, qd_des, q, qd, limit, out)
    cmd = mask * ff + kp * (q_des - q) + kd * (qd_des - qd)
    np.testing.assert_allclose(out[0], cmd, atol=1e-14)
    np.testing.assert_allclose(out[1], np.clip(cmd, -limit, limit), atol=1e-14)
    assert np.any(np.abs(cmd) > 0.5)  # the saturation is exercised


def test_check_state_codes() -> None:
    lo, hi = np.full(4, -1.0), np.full(4, 1.0)
    ok = np.array([0.0, 0.5, -1.0, 1.0])
    assert check_state(ok, np.zeros(4), lo, hi) == STATE_OK
    assert check_state(np.array([0.0, 1.5, -2.0, 0.0]), np.zeros(4), lo, hi) == 1
    assert check_state(ok, np.array([0.0, np.nan, 0.0, 0.0]), lo, hi) == STATE_NOT_FINITE
    assert check_state(np.array([np.inf, 0, 0, 0]), np.zeros(4), lo, hi) == STATE_NOT_FINITE


def test_reduced_qp_data_matches_numpy() -> None:
    rng = np.random.default_rng(15)
    nq, nr = 12, 3
    B, rnea = rng.normal(size=(nq, nr)), rng.normal(size=nq)
    w1, w2 = rng.uniform(0.5, 2, nq), rng.uniform(0.01, 1, nr)
    lo, hi = -rng.uniform(1, 2, nq + nr), rng.uniform(1, 2, nq + nr)
    H, f = np.empty((nr, nr)), np.empty(nr)
    upper, lower = np.full(nr + nq, 9.0), np.full(nr + nq, -9.0)
    reduced_qp_data(B, rnea, pack_parameters(w1, w2, lo, hi), H, f, upper, lower)
    np.testing.assert_allclose(H, 2 * (B.T @ (w1[:, None] * B) + np.diag(w2)), atol=1e-12)
    np.testing.assert_allclose(f, -2 * B.T @ (w1 * rnea), atol=1e-12)
    np.testing.assert_allclose(upper[nr:], rnea - lo[:nq], atol=1e-14)
    np.testing.assert_allclose(lower[nr:], rnea - hi[:nq], atol=1e-14)
    assert np.all(upper[:nr] == 9.0) and np.all(lower[:nr] == -9.0)  # thrust bounds untouched


def test_predict_configuration() -> None:
    q, qd = np.array([0.1, -0.2, 0.3]), np.array([1.0, 2.0, -3.0])
    out = predict_configuration(q, qd, 1e-3)
    np.testing.assert_allclose(out, q + 1e-3 * qd, atol=1e-15)
    assert out is not q and np.all(q == [0.1, -0.2, 0.3])


def test_reduced_qp_result_matches_numpy() -> None:
    from dynarm_cli.control.kernels import reduced_qp_result

    rng = np.random.default_rng(16)
    nq, nr = 7, 3
    B, rnea, thrust = rng.normal(size=(nq, nr)), rng.normal(size=nq), rng.normal(size=nr)
    lam = rng.normal(size=nr + nq)
    w1, w2 = rng.uniform(0.5, 2, nq), rng.uniform(0.01, 1, nr)
    tau = rnea - B @ thrust
    x = np.concatenate([tau, thrust])
    lo, hi = x - rng.uniform(0.1, 1, nq + nr), x + rng.uniform(0.1, 1, nq + nr)
    hi[1], lo[nq + 2] = x[1], x[nq + 2]  # one active upper, one active lower limit
    out = np.empty(5 * nq + nr)
    residual, objective, n_active = reduced_qp_result(
        B, rnea, thrust, lam, pack_parameters(w1, w2, lo, hi), 1e-6, out
    )
    np.testing.assert_allclose(out[:nq], tau, atol=1e-14)
    np.testing.assert_allclose(out[nq : 2 * nq], B @ thrust, atol=1e-14)
    np.testing.assert_array_equal(out[2 * nq : 3 * nq], np.maximum(lam[nr:], 0.0))
    np.testing.assert_array_equal(out[3 * nq : 4 * nq], np.maximum(-lam[nr:], 0.0))
    expected_codes = np.zeros(nq + nr)
    expected_codes[1], expected_codes[nq + 2] = 1.0, -1.0
    np.testing.assert_array_equal(out[4 * nq :], expected_codes)
    assert n_active == 2 and residual <= 1e-14
    assert objective == pytest.approx(tau @ (w1 * tau) + thrust @ (w2 * thrust), rel=1e-12)
