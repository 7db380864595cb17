"""DartFlyer's per-step state read and command write (sim/flyer_kernels.py) against the numpy /
Pinocchio formulas they replace: the same numbers, and the same rotor wrenches in DART."""

from __future__ import annotations

from fractions import Fraction

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.model.robot import RobotModel
from dynarm_cli.sim.dart_flyer import DartFlyer, quaternion_of_rotation_vector
from dynarm_cli.sim.flyer_kernels import (
    TAYLOR3_RAD,
    fill_commands,
    free_flyer_state,
    fused_multiply_add,
    rotation_of_rotation_vector,
)

#: Rotation-vector lengths [rad]: zero, Pinocchio's and the quaternion's Taylor branches and
#: their edges, ordinary angles, and up to (and past) π where DART's log wraps.
ANGLES = (
    0.0, 1e-9, 1e-5, 0.999 * TAYLOR3_RAD, 1.001 * TAYLOR3_RAD, 0.99e-4, 1.01e-4, 0.3, 1.0, 2.5,
    np.pi - 1e-9, np.pi, np.pi + 1e-6, 4.0,
)  # fmt: skip


def exact_fma(a: float, b: float, c: float) -> float:
    """a·b + c rounded once, in exact rational arithmetic."""
    return float(Fraction(a) * Fraction(b) + Fraction(c))


def old_state(pos: np.ndarray, vel: np.ndarray, joint_dof: np.ndarray) -> tuple[np.ndarray, ...]:
    """The former DartFlyer.state() body (numpy / Pinocchio), the reference."""
    n = joint_dof.size
    R = pin.exp3(pos[:3])
    q = np.empty(7 + n)
    v = np.empty(6 + n)
    q[:3] = pos[3:6]
    q[3:7] = quaternion_of_rotation_vector(pos[0], pos[1], pos[2])
    q[7:] = pos[joint_dof]
    v[:3] = R.T @ vel[3:6]
    v[3:6] = R.T @ vel[:3]
    v[6:] = vel[joint_dof]
    return q, v


def fused_rotate(R: np.ndarray, w: np.ndarray) -> np.ndarray:
    """Rᵀ w with each entry fma(R₂ᵢ, w₂, fma(R₁ᵢ, w₁, R₀ᵢ w₀)), exactly rounded."""
    return np.array(
        [exact_fma(R[2, i], w[2], exact_fma(R[1, i], w[1], R[0, i] * w[0])) for i in range(3)]
    )


def random_dart_state(rng: np.random.Generator, angle: float, nv: int) -> tuple[np.ndarray, ...]:
    pos = rng.normal(size=nv)
    axis = rng.normal(size=3)
    pos[:3] = angle * axis / np.linalg.norm(axis)
    return pos, rng.normal(scale=3.0, size=nv)


def test_fused_multiply_add_rounds_once() -> None:
    a, b = 1.0 + 2.0**-30, 1.0 - 2.0**-30  # a·b = 1 − 2⁻⁶⁰: rounds to 1 when not fused
    assert a * b - 1.0 == 0.0
    assert fused_multiply_add(a, b, -1.0) == -(2.0**-60)
    rng = np.random.default_rng(7)
    for a, b, c in rng.normal(scale=10.0, size=(500, 3)):
        assert fused_multiply_add(a, b, c) == exact_fma(a, b, c)


@pytest.mark.parametrize("angle", ANGLES)
def test_rotation_equals_pinocchio_exp3_bit_for_bit(angle: float) -> None:
    rng = np.random.default_rng(int(angle * 1e6) % 2**32)
    R = np.empty((3, 3))
    for _ in range(50):
        axis = rng.normal(size=3)
        r = angle * axis / np.linalg.norm(axis)
        rotation_of_rotation_vector(r[0], r[1], r[2], R)
        np.testing.assert_array_equal(R, pin.exp3(r))


@pytest.mark.parametrize("angle", ANGLES)
def test_state_kernel_equals_the_former_formula(angle: float) -> None:
    rng = np.random.default_rng(int(angle * 1e6) % 2**32 + 1)
    nv = 20
    joint_dof = rng.permutation(np.arange(6, nv)).astype(np.intp)  # any DART order
    R = np.empty((3, 3))
    for _ in range(50):
        pos, vel = random_dart_state(rng, angle, nv)
        q, v = np.full(nv + 1, np.nan), np.full(nv, np.nan)
        free_flyer_state(pos, vel, joint_dof, q, v)
        rotation_of_rotation_vector(pos[0], pos[1], pos[2], R)
        q_ref, v_ref = old_state(pos, vel, joint_dof)
        np.testing.assert_array_equal(q, q_ref)  # copies and the same quaternion formula
        np.testing.assert_array_equal(R, pin.exp3(pos[:3]))
        # numpy's R.T @ w rounds as BLAS does (fused on an FMA machine): ≤ 1e-15 relative,
        # and the kernel's own rounding is exactly the fused one
        scale = np.abs(v_ref[:6]).max()
        np.testing.assert_allclose(v[:6], v_ref[:6], rtol=0.0, atol=1e-15 * scale)
        np.testing.assert_array_equal(v[:3], fused_rotate(R, vel[3:6]))
        np.testing.assert_array_equal(v[3:6], fused_rotate(R, vel[:3]))
        np.testing.assert_array_equal(v[6:], vel[joint_dof])


def test_flyer_state_reads_dart_and_returns_fresh_arrays(dynarm3: RobotModel) -> None:
    flyer = DartFlyer(dynarm3, 1000.0)
    rng = np.random.default_rng(3)
    for angle in (0.0, 0.7, np.pi - 1e-7):
        axis = rng.normal(size=3)
        quat = pin.Quaternion(pin.exp3(angle * axis / np.linalg.norm(axis))).coeffs()
        q_in = np.concatenate([rng.normal(size=3), quat, rng.normal(0.0, 0.3, dynarm3.nq)])
        flyer.set_state(q_in, rng.normal(size=flyer.nv))
        q, v = flyer.state()
        pos = np.asarray(flyer.skeleton.getPositions())
        vel = np.asarray(flyer.skeleton.getVelocities())
        q_ref, v_ref = old_state(pos, vel, flyer._joint_dof)
        np.testing.assert_array_equal(q, q_ref)
        np.testing.assert_allclose(v, v_ref, rtol=0.0, atol=1e-15 * np.abs(v_ref).max())
        q2, v2 = flyer.state()  # the log keeps each step's arrays: never the same buffers
        assert not np.shares_memory(q, q2) and not np.shares_memory(v, v2)
        np.testing.assert_array_equal(q2, q)


def old_apply(flyer: DartFlyer, tau: np.ndarray, thrust: np.ndarray) -> None:
    """The former DartFlyer.apply body, the reference."""
    forces = np.zeros(flyer.nv)
    forces[flyer._joint_dof] = tau
    flyer.skeleton.setForces(forces)
    f, m = np.zeros(3), np.zeros(3)
    for body, sigma, lam in zip(flyer._rotor_bodies, flyer._sigma, thrust.tolist(), strict=True):
        f[2] = lam
        m[2] = sigma * lam
        body.setExtForce(f, np.zeros(3), True, True)
        body.setExtTorque(m, True)


def test_apply_sets_the_same_forces_and_trajectory_as_before(dynarm4x2: RobotModel) -> None:
    """Same joint forces, same body wrenches (DART's own generalised rotor force), and the same
    trajectory bit for bit over steps with random commands."""
    new, ref = DartFlyer(dynarm4x2, 1000.0), DartFlyer(dynarm4x2, 1000.0)
    rng = np.random.default_rng(11)
    q0 = np.concatenate([[0.0, 0.0, 1.0], [0.1, -0.2, 0.05, 0.97], rng.normal(0, 0.2, new.n)])
    q0[3:7] /= np.linalg.norm(q0[3:7])
    v0 = rng.normal(scale=0.2, size=new.nv)
    new.set_state(q0, v0)
    ref.set_state(q0, v0)
    nr = len(new._rotor_bodies)
    for _ in range(30):
        tau = rng.normal(scale=0.5, size=new.n)
        thrust = rng.uniform(0.0, 8.0, size=nr)
        new.apply(tau, thrust)
        old_apply(ref, tau, thrust)
        np.testing.assert_array_equal(new.skeleton.getForces(), ref.skeleton.getForces())
        np.testing.assert_array_equal(
            new.skeleton.getExternalForces(), ref.skeleton.getExternalForces()
        )
        assert np.abs(new.skeleton.getExternalForces()).max() > 0.1  # the rotors do act
        new.step()
        ref.step()
        for a, b in zip(new.state(), ref.state(), strict=True):
            np.testing.assert_array_equal(a, b)


def test_fill_commands_writes_only_its_entries() -> None:
    joint_dof = np.array([8, 6, 7], dtype=np.intp)
    forces = np.full(9, -1.0)
    force_local, torque_local = np.full((2, 3), 5.0), np.full((2, 3), 5.0)
    tau, thrust, sigma = np.array([1.0, 2.0, 3.0]), np.array([4.0, 0.5]), np.array([0.1, -0.2])
    fill_commands(tau, thrust, joint_dof, sigma, forces, force_local, torque_local)
    np.testing.assert_array_equal(forces, [-1.0] * 6 + [2.0, 3.0, 1.0])
    np.testing.assert_array_equal(force_local, [[5.0, 5.0, 4.0], [5.0, 5.0, 0.5]])
    np.testing.assert_array_equal(torque_local, [[5.0, 5.0, 0.4], [5.0, 5.0, -0.1]])


def test_fill_commands_rejects_wrong_lengths() -> None:
    joint_dof = np.array([6, 7], dtype=np.intp)
    forces, wrench = np.zeros(8), np.zeros((2, 3))
    sigma = np.zeros(2)
    with pytest.raises(ValueError, match="one torque per joint"):
        fill_commands(np.zeros(3), np.zeros(2), joint_dof, sigma, forces, wrench, wrench)
    with pytest.raises(ValueError, match="one thrust per rotor"):
        fill_commands(np.zeros(2), np.zeros(3), joint_dof, sigma, forces, wrench, wrench)


def test_apply_rejects_a_thrust_per_rotor_mismatch(dynarm3: RobotModel) -> None:
    flyer = DartFlyer(dynarm3, 1000.0)
    nr = len(flyer._rotor_bodies)
    with pytest.raises(ValueError, match="one thrust per rotor"):
        flyer.apply(np.zeros(flyer.n), np.zeros(nr + 1))


def test_joint_servos_reach_dart_and_gains_change_only_when_asked(dynarm3: RobotModel) -> None:
    flyer = DartFlyer(dynarm3, 1000.0)
    dofs = [flyer.skeleton.getDof(int(i)) for i in flyer._joint_dof]
    rng = np.random.default_rng(5)
    kp, kd = rng.uniform(1.0, 50.0, flyer.n), rng.uniform(0.1, 2.0, flyer.n)

    def read() -> tuple[list[float], ...]:
        return tuple(
            [getattr(d, name)() for d in dofs]
            for name in ("getSpringStiffness", "getDampingCoefficient", "getRestPosition")
        )

    for step in range(3):
        q_ref = rng.normal(size=flyer.n)
        if step == 2:
            kp = kp * 2.0  # a gain change reaches DART
        flyer.set_joint_servos(kp, kd, q_ref)
        assert read() == (kp.tolist(), kd.tolist(), q_ref.tolist())
    dofs[0].setSpringStiffness(123.0)  # unchanged gains are not set again
    flyer.set_joint_servos(kp, kd, q_ref)
    assert dofs[0].getSpringStiffness() == 123.0
    flyer.set_joint_servos(list(kp), kd.tolist(), q_ref)  # equal array-likes: not set again
    assert dofs[0].getSpringStiffness() == 123.0
    with pytest.raises(ValueError, match=r"zip\(\) argument 2 is shorter"):
        flyer.set_joint_servos(kp, kd, q_ref[:-1])
