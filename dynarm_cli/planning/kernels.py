"""Compiled (numba) kernels of the per-cycle joint planner (paper Sec. IV-A).

Each kernel replaces a run of small numpy/LAPACK calls (3×3 Cholesky solves, 3×Ns products,
bound checks) whose per-call overhead (~1 µs each) dominated a planner cycle. The kernels take
the Jacobians, placements and frame motions Pinocchio returns — or, in the closed loop's compiled
paths (:mod:`dynarm_cli.planning.target_kernels`, :mod:`dynarm_cli.planning.loop_kernels`), those
of :mod:`dynarm_cli.model.chain`, the same forward kinematics checked against Pinocchio. Arrays named ``*_out`` are written in place. ``cache=True``: compiled once per machine.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.numerics import cholesky_solve_inplace

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Return codes of :func:`dls_step`.
CONVERGED, CONVERGED_AT_LIMIT, STEPPED, LEAVES_LIMITS, SINGULAR = 0, 1, 2, 3, 4
#: A skeleton joint within this of a position limit counts as at the limit [rad].
AT_LIMIT_TOL = 1e-9


@njit(cache=True, nogil=True)
def _solve_damped_3(J: FloatArray, sk: IntArray, damping: float, rhs: FloatArray) -> bool:
    """rhs ← (J Jᵀ + damping I)⁻¹ rhs for the 3×Ns block ``J[:3, sk]``; rhs (3, m). False if
    J Jᵀ + damping I is not positive definite."""
    A = np.empty((3, 3))
    for i in range(3):
        for j in range(i + 1):
            s = 0.0
            for k in sk:
                s += J[i, k] * J[j, k]
            A[i, j] = s
        A[i, i] += damping
    return cholesky_solve_inplace(A, rhs)


@njit(cache=True, nogil=True)
def predict_configuration(q: FloatArray, qd: FloatArray, dt: float) -> FloatArray:
    """q + q̇ dt [rad], a new array: the IK's warm start advanced along the previous velocity."""
    out = np.empty(q.shape[0])
    for k in range(q.shape[0]):
        out[k] = q[k] + qd[k] * dt
    return out


@njit(cache=True, nogil=True)
def dls_step(
    jacobian_ee_world: FloatArray,
    target_world: FloatArray,
    ee_pos_world: FloatArray,
    q: FloatArray,
    sk: IntArray,
    q_lower_sk: FloatArray,
    q_upper_sk: FloatArray,
    damping: float,
    max_step: float,
    tolerance_sq: float,
) -> tuple[int, float]:
    """One damped least-squares IK step on the skeleton joints; (code, ‖e‖² [m²]).

    ``jacobian_ee_world``: the 6×Nq (or 3×Nq) end-effector Jacobian (rows [v; ω], world-aligned)
    at ``q``; the error is e = ``target_world`` − ``ee_pos_world`` (p(q)) [m]. dq = Jᵀ (J Jᵀ + δ I)⁻¹ e,
    scaled so max |dq| ≤ ``max_step`` [rad]. Codes: CONVERGED (‖e‖² ≤ ``tolerance_sq``; q
    untouched), CONVERGED_AT_LIMIT (the same with a skeleton joint within AT_LIMIT_TOL of a
    position limit), STEPPED (q[sk] += dq, in place), LEAVES_LIMITS (q + dq would leave the joint
    limits; q untouched, the caller takes a bounded step), SINGULAR (J Jᵀ + δ I not positive
    definite; q untouched).
    """
    e = np.empty(3)
    for i in range(3):
        e[i] = target_world[i] - ee_pos_world[i]
    err2 = e[0] * e[0] + e[1] * e[1] + e[2] * e[2]
    if err2 <= tolerance_sq:
        for c in range(sk.size):
            v = q[sk[c]]
            if v <= q_lower_sk[c] + AT_LIMIT_TOL or v >= q_upper_sk[c] - AT_LIMIT_TOL:
                return CONVERGED_AT_LIMIT, err2
        return CONVERGED, err2
    y = np.empty((3, 1))
    y[0, 0], y[1, 0], y[2, 0] = e[0], e[1], e[2]
    if not _solve_damped_3(jacobian_ee_world, sk, damping, y):
        return SINGULAR, err2
    ns = sk.size
    dq = np.empty(ns)
    norm = 0.0
    for c in range(ns):
        k = sk[c]
        v = (
            jacobian_ee_world[0, k] * y[0, 0]
            + jacobian_ee_world[1, k] * y[1, 0]
            + jacobian_ee_world[2, k] * y[2, 0]
        )
        dq[c] = v
        norm = max(norm, abs(v))
    scale = max_step / norm if norm > max_step else 1.0
    for c in range(ns):
        v = q[sk[c]] + scale * dq[c]
        if v < q_lower_sk[c] or v > q_upper_sk[c]:
            return LEAVES_LIMITS, err2
        dq[c] = v
    for c in range(ns):
        q[sk[c]] = dq[c]
    return STEPPED, err2


@njit(cache=True, nogil=True)
def pinv_velocity(
    jacobian_ee_world: FloatArray,
    sk: IntArray,
    damping: float,
    vel_world: FloatArray,
    qd_out: FloatArray,
    pinv_out: FloatArray,
    y_out: FloatArray,
    ee_vel_out: FloatArray,
) -> bool:
    """q̇[sk] = J⁺ v with J⁺ = Jᵀ (J Jᵀ + δ I)⁻¹; False if J Jᵀ + δ I is singular.

    Writes ``qd_out[sk]`` [rad/s], ``pinv_out`` (Ns, 3) = J⁺, ``y_out`` (3,) = (J Jᵀ + δ I)⁻¹ v
    and ``ee_vel_out`` (3,) = J q̇ [m/s] (the end-effector velocity this q̇ gives, ≈ v); other
    entries of ``qd_out`` are untouched. J is ``jacobian_ee_world[:3, sk]``.
    """
    ns = sk.size
    X = np.empty((3, ns + 1))  # [J | v], then (J Jᵀ + δI)⁻¹ [J | v]
    for i in range(3):
        for c in range(ns):
            X[i, c] = jacobian_ee_world[i, sk[c]]
        X[i, ns] = vel_world[i]
    if not _solve_damped_3(jacobian_ee_world, sk, damping, X):
        return False
    for i in range(3):
        y_out[i] = X[i, ns]
    ee_vel_out[0] = ee_vel_out[1] = ee_vel_out[2] = 0.0
    for c in range(ns):
        pinv_out[c, 0], pinv_out[c, 1], pinv_out[c, 2] = X[0, c], X[1, c], X[2, c]
        k = sk[c]
        v = (
            jacobian_ee_world[0, k] * y_out[0]
            + jacobian_ee_world[1, k] * y_out[1]
            + jacobian_ee_world[2, k] * y_out[2]
        )
        qd_out[k] = v
        for i in range(3):
            ee_vel_out[i] += jacobian_ee_world[i, k] * v
    return True


@njit(cache=True, nogil=True)
def pinv_acceleration(
    jacobian_ee_world: FloatArray,
    sk: IntArray,
    pinv: FloatArray,
    y: FloatArray,
    acc_world: FloatArray,
    drift_world: FloatArray,
    jacobian_dot_ee_world: FloatArray,
    consistent: bool,
    qdd_out: FloatArray,
) -> None:
    """Feed-forward q̈[sk] [rad/s²] of the planner (``JointPlanner`` steps 3).

    ``pinv``: q̈ = J⁺ (a − J̇q̇) with ``drift_world`` = J̇q̇ [m/s²]. ``consistent``: adds the
    null-space part of d(J⁺)/dt v, (I − J⁺J) J̇ᵀ y, with ``jacobian_dot_ee_world`` the 6×Nq (or
    3×Nq) J̇ (ignored otherwise). Other entries of ``qdd_out`` are untouched.
    """
    ns = sk.size
    r0 = acc_world[0] - drift_world[0]
    r1 = acc_world[1] - drift_world[1]
    r2 = acc_world[2] - drift_world[2]
    for c in range(ns):
        qdd_out[sk[c]] = pinv[c, 0] * r0 + pinv[c, 1] * r1 + pinv[c, 2] * r2
    if not consistent:
        return
    Jd = jacobian_dot_ee_world
    z = np.empty(ns)  # J̇ᵀ y over the skeleton joints
    for c in range(ns):
        k = sk[c]
        z[c] = Jd[0, k] * y[0] + Jd[1, k] * y[1] + Jd[2, k] * y[2]
    Jz = np.zeros(3)  # J z
    for c in range(ns):
        k = sk[c]
        for i in range(3):
            Jz[i] += jacobian_ee_world[i, k] * z[c]
    for c in range(ns):
        qdd_out[sk[c]] += z[c] - (pinv[c, 0] * Jz[0] + pinv[c, 1] * Jz[1] + pinv[c, 2] * Jz[2])


@njit(cache=True, nogil=True)
def _angles(
    rotations_parent_world: Sequence[FloatArray] | FloatArray,
    angular_parent_local: Sequence[FloatArray] | FloatArray,
    slots: IntArray,
    q_out: FloatArray,
    qd_out: FloatArray,
    qdd_out: FloatArray,
) -> None:
    """The per-gimbal arithmetic of :func:`vertical_thrust_angles` (any indexable containers)."""
    for g in range(slots.shape[0]):
        R = rotations_parent_world[g]
        w = angular_parent_local[2 * g]
        wd = angular_parent_local[2 * g + 1]
        r0, r1, r2 = R[2, 0], R[2, 1], R[2, 2]
        rd0 = r1 * w[2] - r2 * w[1]
        rd1 = r2 * w[0] - r0 * w[2]
        rd2 = r0 * w[1] - r1 * w[0]
        rdd0 = rd1 * w[2] - rd2 * w[1] + r1 * wd[2] - r2 * wd[1]
        rdd1 = rd2 * w[0] - rd0 * w[2] + r2 * wd[0] - r0 * wd[2]
        rdd2 = rd0 * w[1] - rd1 * w[0] + r0 * wd[1] - r1 * wd[0]
        a, ad, add = -r1, -rd1, -rdd1
        b, bd, bdd = r2, rd2, rdd2
        den = a * a + b * b
        num = b * ad - a * bd
        roll = slots[g, 0]
        q_out[roll] = math.atan2(a, b)
        qd_out[roll] = num / den
        qdd_out[roll] = ((b * add - a * bdd) * den - num * 2.0 * (a * ad + b * bd)) / (den * den)
        pitch = slots[g, 1]
        if pitch < 0:
            continue
        s = min(1.0, max(-1.0, r0))
        c = math.sqrt(max(1.0 - s * s, 1e-300))
        cd = -s * rd0 / c
        q_out[pitch] = math.asin(s)
        qd_out[pitch] = rd0 / c
        qdd_out[pitch] = (rdd0 * c - rd0 * cd) / (c * c)


@njit(cache=True, nogil=True)
def vertical_thrust_angles(
    rotations_parent_world: tuple[FloatArray, ...],
    angular_parent_local: tuple[FloatArray, ...],
    slots: IntArray,
    q_out: FloatArray,
    qd_out: FloatArray,
    qdd_out: FloatArray,
) -> None:
    """Eq. (8) for every gimbal at once (see :mod:`dynarm_cli.planning.vectoring`).

    For gimbal g: ``rotations_parent_world[g]`` is ᵂR_L of its parent link, and
    ``angular_parent_local[2g]``, ``[2g + 1]`` the link's angular velocity [rad/s] and acceleration
    [rad/s²] in its own frame. ``slots[g]`` = (roll slot, pitch slot or −1) in the outputs.
    With r = ᴸRᵀ e_z: ṙ = r × ω, r̈ = ṙ × ω + r × ω̇; φ = atan2(−r₂, r₃), θ = asin(r₁).
    """
    _angles(rotations_parent_world, angular_parent_local, slots, q_out, qd_out, qdd_out)


@njit(cache=True, nogil=True)
def eq7_acceleration(
    qdd_ff: FloatArray,
    kp: FloatArray,
    kd: FloatArray,
    q_des: FloatArray,
    q: FloatArray,
    qd_des: FloatArray,
    qd: FloatArray,
) -> FloatArray:
    """Eq. (7): q̈_des = q̈_ff + Kp (q_des − q) + Kd (q̇_des − q̇) [rad/s²], a new (Nq,) array."""
    out = np.empty(q.shape[0])
    for k in range(q.shape[0]):
        out[k] = qdd_ff[k] + kp[k] * (q_des[k] - q[k]) + kd[k] * (qd_des[k] - qd[k])
    return out


@njit(cache=True, nogil=True, inline="always")
def _parent_motion(
    J: FloatArray,
    dJ: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    support: FloatArray,
    w: FloatArray,
    wd: FloatArray,
) -> None:
    """World angular velocity [rad/s] and acceleration [rad/s²] of a link into ``w``, ``wd`` (3,)
    from Pinocchio's world Jacobian ``J`` and its derivative ``dJ`` (rows [v; ω]), masked by the
    link's supporting joints."""
    for i in range(3):
        w[i] = 0.0
        wd[i] = 0.0
    for k in range(qd.shape[0]):
        if support[k] == 0.0:
            continue
        for i in range(3):
            w[i] += J[3 + i, k] * qd[k]
            wd[i] += J[3 + i, k] * qdd[k] + dJ[3 + i, k] * qd[k]


@njit(cache=True, nogil=True)
def ee_drift_world(
    J: FloatArray,
    dJ: FloatArray,
    qd: FloatArray,
    support: FloatArray,
    ee_pos_world: FloatArray,
) -> FloatArray:
    """J̇ q̇ of the end-effector point [m/s²] (its classical acceleration at q̈ = 0), world frame.

    From Pinocchio's world Jacobian ``J`` and ``dJ`` (after ``computeJointJacobiansTimeVariation``)
    masked by the end effector's supporting joints: with (v₀, ω) = J q̇ the spatial velocity at the
    world origin and p the point, a = J̇_v q̇ + (J̇_ω q̇) × p + ω × (v₀ + ω × p).
    """
    v0 = np.zeros(3)
    w = np.zeros(3)
    a0 = np.zeros(3)
    wd = np.zeros(3)
    for k in range(qd.shape[0]):
        if support[k] == 0.0:
            continue
        for i in range(3):
            v0[i] += J[i, k] * qd[k]
            w[i] += J[3 + i, k] * qd[k]
            a0[i] += dJ[i, k] * qd[k]
            wd[i] += dJ[3 + i, k] * qd[k]
    p = ee_pos_world
    vp0 = v0[0] + w[1] * p[2] - w[2] * p[1]
    vp1 = v0[1] + w[2] * p[0] - w[0] * p[2]
    vp2 = v0[2] + w[0] * p[1] - w[1] * p[0]
    out = np.empty(3)
    out[0] = a0[0] + wd[1] * p[2] - wd[2] * p[1] + w[1] * vp2 - w[2] * vp1
    out[1] = a0[1] + wd[2] * p[0] - wd[0] * p[2] + w[2] * vp0 - w[0] * vp2
    out[2] = a0[2] + wd[0] * p[1] - wd[1] * p[0] + w[0] * vp1 - w[1] * vp0
    return out


@njit(cache=True, nogil=True)
def vertical_thrust_angles_from_jacobians(
    J: FloatArray,
    dJ: FloatArray,
    qd: FloatArray,
    qdd: FloatArray,
    rotations_parent_world: tuple[FloatArray, ...] | FloatArray,
    support: FloatArray,
    slots: IntArray,
    q_out: FloatArray,
    qd_out: FloatArray,
    qdd_out: FloatArray,
) -> None:
    """:func:`vertical_thrust_angles` with the parent links' motion from the world Jacobians.

    ``rotations_parent_world``: a tuple of (3, 3) or a (G, 3, 3) array. ``support[g]`` (Nq,) is 1
    at the joints that move gimbal g's parent link; ``J``, ``dJ`` as in
    :func:`ee_drift_world`. The local angular velocity and acceleration are ᴸRᵀ ω and ᴸRᵀ ω̇
    (d/dt(Rᵀω) = Rᵀω̇ since Ṙᵀω = −Rᵀ[ω]×ω = 0).
    """
    n = slots.shape[0]
    motions = np.empty((2 * n, 3))  # rows 2g, 2g + 1: ω, ω̇ of gimbal g's parent, local frame
    w_world, wd_world = np.empty(3), np.empty(3)
    for g in range(n):
        R = rotations_parent_world[g]
        _parent_motion(J, dJ, qd, qdd, support[g], w_world, wd_world)
        for i in range(3):
            motions[2 * g, i] = R[0, i] * w_world[0] + R[1, i] * w_world[1] + R[2, i] * w_world[2]
            motions[2 * g + 1, i] = (
                R[0, i] * wd_world[0] + R[1, i] * wd_world[1] + R[2, i] * wd_world[2]
            )
    _angles(rotations_parent_world, motions, slots, q_out, qd_out, qdd_out)
