"""Compiled (numba) open-loop joint references of a block of cycles: the flight plan ahead.

:func:`plan_open_loop_references` runs, for each cycle of a block in order, what
:meth:`~dynarm_cli.planning.joint_planner.JointPlanner.step` does without a measured state
(``acceleration: pinv``, eq. (8) from the world Jacobians or held gimbals), with the forward
kinematics of :mod:`dynarm_cli.model.chain` instead of ~8 Python-level Pinocchio and kernel calls
per cycle:

1. the predictor q_prev + q̇_prev dt (q̇_prev: the previous cycle's q̇_des, gimbal rates included)
   and the damped least-squares Newton steps of the IK
   (:func:`~dynarm_cli.planning.target_kernels.solve_ik_chain`, the same
   :func:`~dynarm_cli.planning.kernels.dls_step`);
2. q̇_des = J⁺ v at q_des (:func:`~dynarm_cli.planning.kernels.pinv_velocity`);
3. q̈_ff = J⁺ (a − J̇q̇), J̇q̇ from the world Jacobian and its derivative at (q_des, q̇_des)
   (:func:`~dynarm_cli.planning.kernels.ee_drift_world`, what Pinocchio's
   ``computeJointJacobiansTimeVariation`` gives the planner);
4. the gimbals: eq. (8) from the same J, J̇ and the parent links' rotations at q_des
   (:func:`~dynarm_cli.planning.kernels.vertical_thrust_angles_from_jacobians`), or held.

The arithmetic is the planner's, kernel for kernel; only the forward kinematics differ (the chain's
scalar products instead of Pinocchio's Eigen ones: the same placements and Jacobians to round-off,
tests: 1e-12). It stops at the first cycle it cannot finish alone — the IK's bounded step (a step
that leaves the joint limits or a singular J Jᵀ + δI), no convergence within the iteration cap, or
singular rates (least squares) — and returns its index: the caller steps the planner itself for
that cycle and calls it again from the next one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.planning.kernels import (
    ee_drift_world,
    pinv_acceleration,
    pinv_velocity,
    vertical_thrust_angles_from_jacobians,
)
from dynarm_cli.planning.target_kernels import (
    SET_DAMPING,
    SET_MAX_ITERATIONS,
    SET_MAX_STEP,
    SET_TOLERANCE_SQ,
    solve_ik_chain,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Rows of the ``references_out`` array of :func:`plan_open_loop_references`.
REF_Q_DES, REF_QD_DES, REF_QDD_FF = 0, 1, 2
#: Gimbal modes of :func:`plan_open_loop_references`.
GIMBALS_VERTICAL, GIMBALS_HOLD = 0, 1


@njit(cache=True, nogil=True)
def jacobian_derivative_pinocchio_order(
    parents: IntArray,
    placements_parent: FloatArray,
    axes_local: FloatArray,
    q: FloatArray,
    qd: FloatArray,
    oMi: FloatArray,
    J: FloatArray,
    dJ_out: FloatArray,
    v_local_out: FloatArray,
) -> None:
    """Pinocchio's ``data.dJ`` (6, Nq) at ``q`` [rad], ``qd`` [rad/s], in the order of operations
    of its ``computeJointJacobiansTimeVariation``, so bit for bit on this build (tests).

    ``oMi`` (Nj, 4, 4) and ``J`` (6, Nq) are the chain's placements and world Jacobian at q
    (:func:`~dynarm_cli.model.chain.chain_placements`, :func:`~dynarm_cli.model.chain.chain_jacobian`:
    Pinocchio's to the bit within the joint limits); ``v_local_out`` (Nj, 6) receives the bodies'
    velocities (v, ω) in their joint frames (Pinocchio's ``data.v``). Per joint i, as Pinocchio: the body velocity
    in the joint frame vᵢ = Sᵢ q̇ᵢ + ⁱXₚ v_parent (``liMi.actInv``: Rᵀ (v − p × ω), Rᵀ ω, with
    liMi = placement · R(axis, qᵢ)), its world motion ovᵢ = ᵒXᵢ vᵢ (R v + p × R ω, R ω) and the
    column ovᵢ × Jᵢ. Eigen sums a 3×3 product's rows 0-1 left to right (one packet) and row 2 as
    a₀ + (a₁ + a₂) (halves); :func:`~dynarm_cli.model.chain.chain_jacobian_derivative` (the
    closed loop's) sums the same terms in world frame, equal to ~1e-15.
    """
    nj = parents.shape[0]
    v_local = v_local_out
    P = placements_parent
    for j in range(1, nj):
        k = j - 1
        u0, u1, u2 = axes_local[j, 0], axes_local[j, 1], axes_local[j, 2]
        v = v_local[j]
        w = parents[j]
        if w > 0:
            # liMi rotation A = placement rotation · R(axis, q), as chain_placements computes it
            c, s = math.cos(q[k]), math.sin(q[k])
            t = 1.0 - c
            r00, r01, r02 = c + t * u0 * u0, t * u0 * u1 - s * u2, t * u0 * u2 + s * u1
            r10, r11, r12 = t * u1 * u0 + s * u2, c + t * u1 * u1, t * u1 * u2 - s * u0
            r20, r21, r22 = t * u2 * u0 - s * u1, t * u2 * u1 + s * u0, c + t * u2 * u2
            pv = v_local[w]
            p0, p1, p2 = P[j, 0, 3], P[j, 1, 3], P[j, 2, 3]
            x0 = pv[0] - (p1 * pv[5] - p2 * pv[4])
            x1 = pv[1] - (p2 * pv[3] - p0 * pv[5])
            x2 = pv[2] - (p0 * pv[4] - p1 * pv[3])
            for i in range(3):  # Aᵀ x: column i of A, one packet and the last term
                if i == 0:
                    b0, b1, b2 = r00, r10, r20
                elif i == 1:
                    b0, b1, b2 = r01, r11, r21
                else:
                    b0, b1, b2 = r02, r12, r22
                a0 = P[j, 0, 0] * b0 + P[j, 0, 1] * b1 + P[j, 0, 2] * b2  # A[0, i]
                a1 = P[j, 1, 0] * b0 + P[j, 1, 1] * b1 + P[j, 1, 2] * b2  # A[1, i]
                a2 = P[j, 2, 0] * b0 + P[j, 2, 1] * b1 + P[j, 2, 2] * b2  # A[2, i]
                v[i] = (a0 * x0 + a1 * x1) + a2 * x2
                v[3 + i] = (a0 * pv[3] + a1 * pv[4]) + a2 * pv[5]
        else:
            for i in range(6):
                v[i] = 0.0
        v[3] += u0 * qd[k]
        v[4] += u1 * qd[k]
        v[5] += u2 * qd[k]
        M = oMi[j]
        w0 = (M[0, 0] * v[3] + M[0, 1] * v[4]) + M[0, 2] * v[5]
        w1 = (M[1, 0] * v[3] + M[1, 1] * v[4]) + M[1, 2] * v[5]
        w2 = M[2, 0] * v[3] + (M[2, 1] * v[4] + M[2, 2] * v[5])
        l0 = (M[0, 0] * v[0] + M[0, 1] * v[1]) + M[0, 2] * v[2]
        l1 = (M[1, 0] * v[0] + M[1, 1] * v[1]) + M[1, 2] * v[2]
        l2 = M[2, 0] * v[0] + (M[2, 1] * v[1] + M[2, 2] * v[2])
        o0, o1, o2 = M[0, 3], M[1, 3], M[2, 3]
        l0 += o1 * w2 - o2 * w1
        l1 += o2 * w0 - o0 * w2
        l2 += o0 * w1 - o1 * w0
        j0, j1, j2, a0, a1, a2 = J[0, k], J[1, k], J[2, k], J[3, k], J[4, k], J[5, k]
        dJ_out[0, k] = (l1 * a2 - l2 * a1) + (w1 * j2 - w2 * j1)
        dJ_out[1, k] = (l2 * a0 - l0 * a2) + (w2 * j0 - w0 * j2)
        dJ_out[2, k] = (l0 * a1 - l1 * a0) + (w0 * j1 - w1 * j0)
        dJ_out[3, k] = w1 * a2 - w2 * a1
        dJ_out[4, k] = w2 * a0 - w0 * a2
        dJ_out[5, k] = w0 * a1 - w1 * a0


@njit(cache=True, nogil=True)
def plan_open_loop_references(
    parents: IntArray,
    placements_parent: FloatArray,
    axes_local: FloatArray,
    ee_joint: int,
    ee_offset: FloatArray,
    ee_mask: FloatArray,
    sk: IntArray,
    q_lower_sk: FloatArray,
    q_upper_sk: FloatArray,
    vi: IntArray,
    gimbal_parent_joints: IntArray,
    gimbal_support: FloatArray,
    gimbal_slots: IntArray,
    gimbal_mode: int,
    q_hold: FloatArray,
    settings: FloatArray,
    pos_world: FloatArray,
    vel_world: FloatArray,
    acc_world: FloatArray,
    times: FloatArray,
    first_cycle: int,
    start: int,
    stop: int,
    state_q: FloatArray,
    state_qd: FloatArray,
    state_t: FloatArray,
    references_out: FloatArray,
) -> int:
    """Plan cycles ``start``, ``start + 1``, … ``stop − 1``; the index of the first cycle not
    planned (``stop`` when all were).

    Chain and end effector as in :func:`~dynarm_cli.planning.target_kernels.plan_targets`
    (``sk`` the skeleton joints with limits ``q_lower_sk``, ``q_upper_sk`` [rad]); ``vi`` (V,) the
    thrust-vectoring joints; ``gimbal_parent_joints`` (G,) the joint ids of the gimbals' parent
    links, ``gimbal_support`` (G, Nq) the joints moving them, ``gimbal_slots`` (G, 2) each
    gimbal's roll and pitch slot (−1: none) in ``vi`` (:attr:`VerticalThrustRule.slots`);
    ``gimbal_mode`` GIMBALS_VERTICAL (eq. (8)) or GIMBALS_HOLD (``q_hold`` (V,) [rad], at rest).
    ``settings`` = [δ [m²], max step [rad], tolerance² [m²], iteration cap, (unused)]. Targets
    ``pos_world``, ``vel_world``, ``acc_world`` (N, 3) [m, m/s, m/s²] at ``times`` (N,) [s].

    ``state_q``, ``state_qd`` (Nq,) (the previous cycle's q_des [rad], q̇_des [rad/s]) and
    ``state_t`` (1,) (its time [s]) carry the warm start from cycle to cycle (updated in place).
    Writes ``references_out[j − first_cycle]`` (3, Nq): rows q_des [rad], q̇_des [rad/s],
    q̈_ff [rad/s²] (REF_*).
    """
    nq = state_q.shape[0]
    nj = parents.shape[0]
    ns = sk.shape[0]
    n_gimbals = gimbal_parent_joints.shape[0]
    n_v = vi.shape[0]
    damping, max_step = settings[SET_DAMPING], settings[SET_MAX_STEP]
    tol2 = settings[SET_TOLERANCE_SQ]
    n_iter = int(settings[SET_MAX_ITERATIONS])
    oMi = np.empty((nj, 4, 4))
    J = np.empty((6, nq))
    dJ = np.empty((6, nq))
    v_local = np.zeros((nj, 6))
    J_ee = np.zeros((3, nq))
    pinv, y, ee_vel = np.empty((ns, 3)), np.empty(3), np.empty(3)
    rotations = np.empty((n_gimbals, 3, 3))
    q_v, qd_v, qdd_v = np.empty(n_v), np.empty(n_v), np.empty(n_v)
    q = np.empty(nq)
    for j in range(start, stop):
        t = times[j]
        dt = t - state_t[0]
        for k in range(nq):  # the predictor (JointPlanner: predict_configuration)
            q[k] = state_q[k] + state_qd[k] * dt
        converged, _, _, M_ee = solve_ik_chain(
            parents,
            placements_parent,
            axes_local,
            ee_joint,
            ee_offset,
            ee_mask,
            sk,
            q_lower_sk,
            q_upper_sk,
            damping,
            max_step,
            tol2,
            n_iter,
            pos_world[j],
            q,
            oMi,
            J,
            J_ee,
        )
        if not converged:
            return j
        out = references_out[j - first_cycle]
        qd_des, qdd_ff = out[REF_QD_DES], out[REF_QDD_FF]
        for k in range(nq):
            qd_des[k] = 0.0
            qdd_ff[k] = 0.0
        if not pinv_velocity(J_ee, sk, damping, vel_world[j], qd_des, pinv, y, ee_vel):
            return j
        jacobian_derivative_pinocchio_order(
            parents, placements_parent, axes_local, q, qd_des, oMi, J, dJ, v_local
        )
        drift = ee_drift_world(J, dJ, qd_des, ee_mask, M_ee[:3, 3])
        pinv_acceleration(J_ee, sk, pinv, y, acc_world[j], drift, J_ee, False, qdd_ff)
        if n_v > 0:
            if gimbal_mode == GIMBALS_VERTICAL:
                for g in range(n_gimbals):
                    M = oMi[gimbal_parent_joints[g]]
                    for r in range(3):
                        for c in range(3):
                            rotations[g, r, c] = M[r, c]
                vertical_thrust_angles_from_jacobians(
                    J, dJ, qd_des, qdd_ff, rotations, gimbal_support, gimbal_slots, q_v, qd_v, qdd_v
                )
            else:
                for c in range(n_v):
                    q_v[c], qd_v[c], qdd_v[c] = q_hold[c], 0.0, 0.0
            for c in range(n_v):
                q[vi[c]] = q_v[c]
                qd_des[vi[c]] = qd_v[c]
                qdd_ff[vi[c]] = qdd_v[c]
        q_des = out[REF_Q_DES]
        for k in range(nq):
            q_des[k] = q[k]
            state_q[k] = q[k]
            state_qd[k] = qd_des[k]
        state_t[0] = t
    return stop
