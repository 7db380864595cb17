"""The compiled kernels against plain numpy/LAPACK on seeded random inputs."""

from __future__ import annotations

import numpy as np
import pytest

from dynarm_cli.control.kernels import (
    INSIDE,
    NOT_POSITIVE_DEFINITE,
    OUTSIDE,
    pack_parameters,
    unconstrained_optimum,
)
from dynarm_cli.model.kernels import thrust_map_from_jacobians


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
