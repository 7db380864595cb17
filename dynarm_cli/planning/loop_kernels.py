"""Compiled (numba) kernel of one closed-loop control cycle: references and B(q) in one call.

From one pass of the chain's forward kinematics at the measured state
(:func:`~dynarm_cli.model.chain.chain_kinematics`, inside the kernel: the joint placements, the
world Jacobian J and its derivative J̇, as Pinocchio's ``computeJointJacobiansTimeVariation``
leaves them) and the cycle's precomputed targets (:mod:`dynarm_cli.planning.targets`: q_des of the
IK, the joint axes and the gimbals' parent-link rotations at q_des), :func:`closed_loop_cycle`
computes everything of the cycle that depends on the measured state (paper Sec. IV-A):

* J(q) of the end-effector point and J̇q̇ at the measured (q, q̇);
* q̇_des = J⁺ v and q̈_ff = J⁺ (a − J̇q̇);
* eq. (8): the gimbal angles at q_des and their rates at the target skeleton motion (q̇_des, q̈_ff);
* eq. (7): q̈_des = q̈_ff + Kp (q_des − q) + Kd (q̇_des − q̇);
* B(q) from the same Jacobians (rotor frames from the joint placements);
* the end-effector position and velocity of the measured state.

It is the same arithmetic as :class:`~dynarm_cli.planning.joint_planner.JointPlanner` (closed loop)
followed by :func:`~dynarm_cli.model.dynamics.thrust_map` (tests check the two agree to 1e-9), with
about 20 Python-level Pinocchio calls per cycle replaced by one compiled call.

World Jacobian columns (Pinocchio ``WORLD``): column k = (v_k, a_k), the spatial velocity at the
world origin of a unit rate of joint k, so a point p moves at v_k + a_k × p; J̇'s angular column
is ω_k × a_k with ω_k the angular velocity of joint k's body.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.model.chain import chain_kinematics, frame_in_world
from dynarm_cli.planning.kernels import _angles, ee_drift_world, pinv_acceleration, pinv_velocity

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Rows of the ``references_out`` array of :func:`closed_loop_cycle`.
ROW_Q_DES, ROW_QD_DES, ROW_QDD_FF, ROW_QDD_DES = 0, 1, 2, 3


@njit(cache=True, nogil=True)
def closed_loop_cycle(
    parents: IntArray,
    placements_parent: FloatArray,
    axes_local: FloatArray,
    frame_offsets: FloatArray,
    masks: FloatArray,
    index: IntArray,
    gains: FloatArray,
    params: FloatArray,
    q: FloatArray,
    qd: FloatArray,
    ref_vel_acc: FloatArray,
    step: int,
    plan_q_des: FloatArray,
    plan_axes_world: FloatArray,
    plan_rotations_parent: FloatArray,
    row: int,
    references_out: FloatArray,
    thrust_map_out: FloatArray,
    ee_out: FloatArray,
) -> bool:
    """One cycle's references, B(q) and end-effector state.

    The chain (``parents``, ``placements_parent``, ``axes_local``: a
        :class:`~dynarm_cli.model.chain.RevoluteChain`) gives, at the measured ``q`` [rad], ``qd``
        [rad/s], the joint placements, the world Jacobian J and its derivative J̇ in one pass
        (:func:`~dynarm_cli.model.chain.chain_kinematics`); ``ref_vel_acc[step]`` (2, 3) is the target
        velocity [m/s] and acceleration [m/s²]. Precomputed targets, row ``row``: ``plan_q_des`` (·, Nq),
        ``plan_axes_world`` (·, 3, Nq) joint axes at q_des, ``plan_rotations_parent`` (·, G, 3, 3).
        Constants: ``frame_offsets`` (1 + Nr, 4, 4) the end-effector and rotor frames in their
        joints; ``masks`` (1 + Nr + G + Nq, Nq) the supporting joints of the end effector, each
        rotor, each gimbal's parent link and each joint; ``index`` = [Ns, G, vertical, sk…, slots…,
        vectoring joints…, joint ids of the end-effector and rotor frames…];
        ``gains`` (2, Nq) eq. (7)'s Kp, Kd; ``params`` = [δ, σ…, held gimbal angles…].

        Writes ``references_out[row]`` (4, Nq) rows q_des, q̇_des, q̈_ff, q̈_des;
        ``thrust_map_out[row]`` (Nq, Nr) = B(q); ``ee_out[row]`` (2, 3) end-effector position [m] and
        velocity [m/s]. Returns False when J Jᵀ + δI was singular (q̇_des then from least squares).
    """
    nq = q.shape[0]
    nr = frame_offsets.shape[0] - 1
    n_v = params.shape[0] - 1 - nr
    ns, n_gimbals, vertical = index[0], index[1], index[2]
    sk = index[3 : 3 + ns]
    slots = index[3 + ns : 3 + ns + 2 * n_gimbals].reshape((n_gimbals, 2))
    vi = index[3 + ns + 2 * n_gimbals : 3 + ns + 2 * n_gimbals + n_v]
    frame_joints = index[3 + ns + 2 * n_gimbals + n_v :]
    oMi = np.empty((parents.shape[0], 4, 4))
    J = np.empty((6, nq))
    dJ = np.empty((6, nq))
    chain_kinematics(parents, placements_parent, axes_local, q, qd, oMi, J, dJ)
    damping = params[0]
    ee_mask = masks[0]
    ee = ee_out[row]
    # End-effector point: placement, the 3×Nq Jacobian of its position, its velocity.
    M_ee = frame_in_world(oMi[frame_joints[0]], frame_offsets[0])
    p = M_ee[:3, 3]
    J_ee = np.zeros((3, nq))
    for i in range(3):
        ee[0, i] = p[i]
        ee[1, i] = 0.0
    for k in range(nq):
        if ee_mask[k] == 0.0:
            continue
        a0, a1, a2 = J[3, k], J[4, k], J[5, k]
        J_ee[0, k] = J[0, k] + a1 * p[2] - a2 * p[1]
        J_ee[1, k] = J[1, k] + a2 * p[0] - a0 * p[2]
        J_ee[2, k] = J[2, k] + a0 * p[1] - a1 * p[0]
        for i in range(3):
            ee[1, i] += J_ee[i, k] * qd[k]
    out = references_out[row]
    q_des, qd_des, qdd_ff, qdd_des = (
        out[ROW_Q_DES],
        out[ROW_QD_DES],
        out[ROW_QDD_FF],
        out[ROW_QDD_DES],
    )
    for k in range(nq):
        q_des[k] = plan_q_des[row, k]
        qd_des[k] = 0.0
        qdd_ff[k] = 0.0
    # q̇_des = J⁺ v, q̈_ff = J⁺ (a − J̇q̇), J̇q̇ at the measured state.
    va = ref_vel_acc[step]
    pinv = np.empty((ns, 3))
    y = np.empty(3)
    scratch = np.empty(3)
    regular = pinv_velocity(J_ee, sk, damping, va[0], qd_des, pinv, y, scratch)
    if not regular:
        # J Jᵀ + δI singular (δ = 0 at a singular posture): least squares, as the planner does.
        Jm = np.empty((3, ns))
        rhs = np.empty((3, ns + 1))
        for i in range(3):
            for c in range(ns):
                Jm[i, c] = J_ee[i, sk[c]]
                rhs[i, c] = Jm[i, c]
            rhs[i, ns] = va[0][i]
        A = Jm @ Jm.T
        for i in range(3):
            A[i, i] += damping
        X = np.linalg.lstsq(A, rhs)[0]
        for c in range(ns):
            pinv[c, 0], pinv[c, 1], pinv[c, 2] = X[0, c], X[1, c], X[2, c]
            qd_des[sk[c]] = Jm[0, c] * X[0, ns] + Jm[1, c] * X[1, ns] + Jm[2, c] * X[2, ns]
        for i in range(3):
            y[i] = X[i, ns]
    drift = ee_drift_world(J, dJ, qd, ee_mask, p)
    pinv_acceleration(J_ee, sk, pinv, y, va[1], drift, J_ee, False, qdd_ff)
    # Eq. (8) at the target skeleton motion, from the joint axes at q_des.
    if n_gimbals > 0:
        q_v, qd_v, qdd_v = np.empty(n_v), np.empty(n_v), np.empty(n_v)
        if vertical:
            axes = plan_axes_world[row]
            rotations = plan_rotations_parent[row]
            motions = np.empty((2 * n_gimbals, 3))
            w_body = np.zeros((nq, 3))  # ω of each joint's body at q̇_des
            for k in range(nq):
                s = masks[1 + nr + n_gimbals + k]
                for j in range(nq):
                    if s[j] != 0.0 and qd_des[j] != 0.0:
                        for i in range(3):
                            w_body[k, i] += axes[i, j] * qd_des[j]
            for g in range(n_gimbals):
                support = masks[1 + nr + g]
                w = np.zeros(3)
                wd = np.zeros(3)
                for k in range(nq):
                    if support[k] == 0.0:
                        continue
                    a0, a1, a2 = axes[0, k], axes[1, k], axes[2, k]
                    wb = w_body[k]
                    qk, qddk = qd_des[k], qdd_ff[k]
                    w[0] += a0 * qk
                    w[1] += a1 * qk
                    w[2] += a2 * qk
                    wd[0] += a0 * qddk + (wb[1] * a2 - wb[2] * a1) * qk
                    wd[1] += a1 * qddk + (wb[2] * a0 - wb[0] * a2) * qk
                    wd[2] += a2 * qddk + (wb[0] * a1 - wb[1] * a0) * qk
                R = rotations[g]
                for i in range(3):
                    motions[2 * g, i] = R[0, i] * w[0] + R[1, i] * w[1] + R[2, i] * w[2]
                    motions[2 * g + 1, i] = R[0, i] * wd[0] + R[1, i] * wd[1] + R[2, i] * wd[2]
            _angles(rotations, motions, slots, q_v, qd_v, qdd_v)
        else:
            for c in range(n_v):
                q_v[c] = params[1 + nr + c]
                qd_v[c] = 0.0
                qdd_v[c] = 0.0
        for c in range(vi.shape[0]):
            q_des[vi[c]] = q_v[c]
            qd_des[vi[c]] = qd_v[c]
            qdd_ff[vi[c]] = qdd_v[c]
    # Eq. (7).
    kp, kd = gains[0], gains[1]
    for k in range(nq):
        qdd_des[k] = qdd_ff[k] + kp[k] * (q_des[k] - q[k]) + kd[k] * (qd_des[k] - qd[k])
    # B(q): column i = z·(v_k + a_k × p) + σ_i z·a_k over the rotor frame's supporting joints.
    B = thrust_map_out[row]
    for i in range(nr):
        M_r = frame_in_world(oMi[frame_joints[1 + i]], frame_offsets[1 + i])
        z0, z1, z2 = M_r[0, 2], M_r[1, 2], M_r[2, 2]
        p0, p1, p2 = M_r[0, 3], M_r[1, 3], M_r[2, 3]
        sigma = params[1 + i]
        support = masks[1 + i]
        for k in range(nq):
            if support[k] == 0.0:
                B[k, i] = 0.0
                continue
            a0, a1, a2 = J[3, k], J[4, k], J[5, k]
            v0 = J[0, k] + a1 * p2 - a2 * p1
            v1 = J[1, k] + a2 * p0 - a0 * p2
            v2 = J[2, k] + a0 * p1 - a1 * p0
            B[k, i] = z0 * v0 + z1 * v1 + z2 * v2 + sigma * (z0 * a0 + z1 * a1 + z2 * a2)
    return regular
