"""Compiled (numba) kernels of :class:`~dynarm_cli.sim.dart_flyer.DartFlyer`'s per-step state read.

DART's FreeJoint state (rotation vector r = log(R_WB), p_W; ω_W, ṗ_W) becomes Pinocchio's
free-flyer state (p_W, quaternion x, y, z, w; v_B = R_WBᵀ ṗ_W, ω_B = R_WBᵀ ω_W) in one call, with
the arithmetic of the numpy/Pinocchio formula it replaces, operation for operation:

* R_WB = exp(r) as Pinocchio 3's ``exp3`` computes it (``src/spatial/explog.hxx``: t² = |r|² + ε²,
  the Taylor branch below ε^(1/4), the outer product (α r_i) r_j, then the skew and diagonal terms);
* the quaternion as :func:`~dynarm_cli.sim.dart_flyer.quaternion_of_rotation_vector`;
* each Rᵀ w entry as numpy's ``R.T @ w`` computes it through OpenBLAS's ``dgemv`` on an FMA machine:
  ``fma(R₂ᵢ, w₂, fma(R₁ᵢ, w₁, R₀ᵢ w₀))`` (one rounding per fused term; elsewhere the former formula
  differs from this one by at most a few units in the last place).

No dartpy here: the caller passes the arrays of ``getPositions()`` / ``getVelocities()``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any, cast

import numpy as np
from numba import njit, types
from numba.extending import intrinsic
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Machine ε of float64 (Pinocchio's ``Eigen::NumTraits<double>::epsilon()``).
EPS = float(np.finfo(np.float64).eps)
#: Pinocchio's ``TaylorSeriesExpansion<double>::precision<3>()`` = ε^(1/4) [rad].
TAYLOR3_RAD = EPS**0.25


def _fma_typer(typingctx: Any, a: Any, b: Any, c: Any) -> Any:
    """numba typing and code of a·b + c with one rounding (LLVM's ``llvm.fma.f64``)."""
    if not all(isinstance(x, types.Float) for x in (a, b, c)):
        return None
    sig = types.float64(types.float64, types.float64, types.float64)

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return builder.fma(*args)  # llvmlite's IRBuilder (numba's dependency)

    return sig, codegen


#: a·b + c rounded once, callable in compiled code only.
_fma = cast(Callable[[float, float, float], float], intrinsic(_fma_typer))


@njit(cache=True, nogil=True)
def fused_multiply_add(a: float, b: float, c: float) -> float:
    """a·b + c [same unit] rounded once (IEEE 754 fusedMultiplyAdd)."""
    return _fma(a, b, c)


@njit(cache=True, nogil=True)
def _exp3_entries(rx: float, ry: float, rz: float) -> tuple[float, ...]:
    """The nine entries of exp([rx, ry, rz]) (row by row), bit for bit as Pinocchio's ``exp3``."""
    t2 = ((rx * rx + ry * ry) + rz * rz) + EPS * EPS
    t = math.sqrt(t2)
    if t > TAYLOR3_RAD:
        ct = math.cos(t)
        a_vxvx = (1.0 - ct) / t2
        a_vx = math.sin(t) / t
    else:
        a_vxvx = 0.5 - t2 / 24.0
        a_vx = 1.0 - t2 / 6.0
        ct = 1.0 - t2 / 2.0
    ax, ay, az = a_vxvx * rx, a_vxvx * ry, a_vxvx * rz
    return (
        ax * rx + ct, ax * ry - a_vx * rz, ax * rz + a_vx * ry,
        ay * rx + a_vx * rz, ay * ry + ct, ay * rz - a_vx * rx,
        az * rx - a_vx * ry, az * ry + a_vx * rx, az * rz + ct,
    )  # fmt: skip


@njit(cache=True, nogil=True)
def rotation_of_rotation_vector(rx: float, ry: float, rz: float, R: FloatArray) -> None:
    """R (3×3) ← exp([rx, ry, rz]) [rad], bit for bit as Pinocchio's ``exp3``."""
    e = _exp3_entries(rx, ry, rz)
    R[0, 0], R[0, 1], R[0, 2] = e[0], e[1], e[2]
    R[1, 0], R[1, 1], R[1, 2] = e[3], e[4], e[5]
    R[2, 0], R[2, 1], R[2, 2] = e[6], e[7], e[8]


@njit(cache=True, nogil=True)
def free_flyer_state(
    pos: FloatArray, vel: FloatArray, joint_dof: IntArray, q: FloatArray, v: FloatArray
) -> None:
    """q (7 + n), v (6 + n) ← the free-flyer state of DART's positions and velocities (6 + n each,
    FreeJoint first; ``joint_dof[k]`` is the DART index of Pinocchio joint k).

    The caller allocates q and v (numpy's allocation is cheaper than boxing arrays made here).
    """
    n = joint_dof.shape[0]
    rx, ry, rz = pos[0], pos[1], pos[2]
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = _exp3_entries(rx, ry, rz)
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    half = 0.5 * angle
    # sin(θ/2)/θ, by its series near 0 (as quaternion_of_rotation_vector)
    s = math.sin(half) / angle if angle > 1e-4 else 0.5 - angle * angle / 48.0
    q[0], q[1], q[2] = pos[3], pos[4], pos[5]
    q[3], q[4], q[5], q[6] = s * rx, s * ry, s * rz, math.cos(half)
    # v_B = Rᵀ ṗ_W, ω_B = Rᵀ ω_W; entry i = fma(R₂ᵢ, w₂, fma(R₁ᵢ, w₁, R₀ᵢ w₀))
    wx, wy, wz, px, py, pz = vel[0], vel[1], vel[2], vel[3], vel[4], vel[5]
    v[0] = _fma(r20, pz, _fma(r10, py, r00 * px))
    v[1] = _fma(r21, pz, _fma(r11, py, r01 * px))
    v[2] = _fma(r22, pz, _fma(r12, py, r02 * px))
    v[3] = _fma(r20, wz, _fma(r10, wy, r00 * wx))
    v[4] = _fma(r21, wz, _fma(r11, wy, r01 * wx))
    v[5] = _fma(r22, wz, _fma(r12, wy, r02 * wx))
    for k in range(n):
        d = joint_dof[k]
        q[7 + k] = pos[d]
        v[6 + k] = vel[d]


@njit(cache=True, nogil=True)
def fill_commands(
    tau: FloatArray,
    thrust: FloatArray,
    joint_dof: IntArray,
    sigma: FloatArray,
    forces: FloatArray,
    force_local: FloatArray,
    torque_local: FloatArray,
) -> None:
    """The buffers of one step's commands: ``forces[joint_dof[k]] = tau[k]`` [N·m] (DART order; the
    other entries are left alone) and, per rotor i, the body-frame force (0, 0, λ_i) [N] and
    counter-torque (0, 0, σ_i λ_i) [N·m] into row i of ``force_local`` / ``torque_local`` (Nr×3;
    only the z entries are written)."""
    if tau.shape[0] != joint_dof.shape[0]:
        raise ValueError("tau: one torque per joint expected")
    if thrust.shape[0] != force_local.shape[0]:
        raise ValueError("thrust: one thrust per rotor expected")
    for k in range(tau.shape[0]):
        forces[joint_dof[k]] = tau[k]
    for i in range(thrust.shape[0]):
        lam = thrust[i]
        force_local[i, 2] = lam
        torque_local[i, 2] = sigma[i] * lam
