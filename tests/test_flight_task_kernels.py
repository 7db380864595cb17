"""The compiled flight task accelerations equal their numpy/Pinocchio references (issue 15)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.control.flight_task_kernels import (
    along_axes_into,
    base_pd_into,
    joint_targets_into,
)
from dynarm_cli.control.flight_tasks import (
    BaseTarget,
    PoseGains,
    base_acceleration_target,
    base_acceleration_target_reference,
)


def _rotation(rng: np.random.Generator, angle: float) -> np.ndarray:
    axis = rng.normal(size=3)
    return np.array(pin.exp3(angle * axis / np.linalg.norm(axis)))


@pytest.mark.parametrize("angle", [0.0, 1e-8, 3e-6, 1e-3, 0.3, 1.5, 3.0, np.pi - 0.02])
@pytest.mark.parametrize("integral", [False, True])
def test_base_pd_equals_the_reference(angle: float, integral: bool) -> None:
    rng = np.random.default_rng(int(angle * 1e6) + integral)
    target = BaseTarget(
        rng.normal(size=3), _rotation(rng, 0.4), rng.normal(size=3), rng.normal(size=3),
        rng.normal(size=3), rng.normal(size=3),
    )  # fmt: skip
    R = target.rot_world @ _rotation(rng, angle).T  # R_WBᵀ R_target = exp(angle · axis)
    pos, v = rng.normal(size=3), rng.normal(size=6)
    gains = PoseGains(25.0, 10.0, 16.0, 8.0)
    z = rng.normal(size=6) if integral else None
    expected = base_acceleration_target_reference(pos, R, v, target, gains, z)
    got = base_acceleration_target(pos, R, v, target, gains, z)
    np.testing.assert_allclose(got, expected, rtol=0, atol=1e-12 * (1 + np.abs(expected).max()))


def test_base_pd_declines_near_pi_and_the_wrapper_takes_the_reference() -> None:
    rng = np.random.default_rng(3)
    target = BaseTarget.hold(np.zeros(3), np.eye(3))
    R = _rotation(rng, np.pi - 1e-3).T
    v = rng.normal(size=6)
    z = np.zeros(6)
    out = np.full(6, np.nan)
    gains = PoseGains()
    assert not base_pd_into(
        np.zeros(3), R, v, target.pos_world, target.rot_world, target.lin_vel_world,
        target.ang_vel_world, target.lin_acc_world, target.ang_acc_world, gains.pd_array, z, out,
    )  # fmt: skip
    np.testing.assert_array_equal(
        base_acceleration_target(np.zeros(3), R, v, target, gains),
        base_acceleration_target_reference(np.zeros(3), R, v, target, gains),
    )


def test_joint_targets_equal_the_numpy_expression() -> None:
    rng = np.random.default_rng(5)
    n = 12
    q, qd, q_ref, qd_ref, qdd_ref = (rng.normal(size=n) for _ in range(5))
    gimbal = np.array([1, 2, 5, 6, 10, 11], dtype=np.int64)
    skeleton = np.setdiff1d(np.arange(n), gimbal).astype(np.int64)
    cmd = rng.normal(size=len(gimbal))
    kp, kd, gkp, gkd = 100.0, 20.0, 400.0, 40.0
    expected = np.empty(n)
    expected[skeleton] = (
        qdd_ref[skeleton]
        + kp * (q_ref[skeleton] - q[skeleton])
        + kd * (qd_ref[skeleton] - qd[skeleton])
    )
    expected[gimbal] = gkp * (cmd - q[gimbal]) - gkd * qd[gimbal]
    out = np.full(n, np.nan)
    joint_targets_into(
        q, qd, q_ref, qd_ref, qdd_ref, skeleton, gimbal, cmd, np.array([kp, kd, gkp, gkd]), out
    )
    np.testing.assert_array_equal(out, expected)


def test_along_axes_equals_einsum() -> None:
    """The applied thrust along each rotor axis (flight controller): the kernel against numpy's
    einsum, which it replaced (same summation order here: equal to the last bit on this machine;
    asserted to 1e-15 relative so another numpy's order does not fail it)."""
    rng = np.random.default_rng(17)
    for _ in range(200):
        axes = rng.normal(size=(5, 3))
        axes /= np.linalg.norm(axes, axis=1)[:, None]
        vectors = rng.uniform(0.0, 40.0, 5)[:, None] * axes + rng.normal(0, 1e-3, (5, 3))
        out = np.empty(5)
        along_axes_into(vectors, axes, out)
        want = np.einsum("ij,ij->i", vectors, axes)
        np.testing.assert_allclose(out, want, rtol=1e-15, atol=0)


def test_base_target_kernel_arrays_convert_lists_once() -> None:
    """A BaseTarget given as lists: its kernel inputs are float arrays, built once, and the PD
    equals the reference."""
    target = BaseTarget([0, 0, 1], np.eye(3).tolist(), [0, 0, 0], [0, 0, 0], [0, 0, 0], [0, 0, 0])  # type: ignore[arg-type]
    arrays = target.kernel_arrays
    assert all(a.dtype == np.float64 for a in arrays) and arrays is target.kernel_arrays
    rng = np.random.default_rng(3)
    pos, v = rng.normal(size=3), rng.normal(size=6)
    R = _rotation(rng, 0.2)
    got = base_acceleration_target(pos, R, v, target, PoseGains())
    want = base_acceleration_target_reference(pos, R, v, target, PoseGains())
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-12 * (1 + np.abs(want).max()))
