"""Compiled (numba) plan ahead of a block of closed-loop targets: the warm-started IK in one call.

:func:`plan_targets` runs, for each cycle of a block in order, what
:meth:`~dynarm_cli.planning.targets.TargetPlanner.block` does with Pinocchio and the planning
kernels: the predictor q_prev + q̇_prev dt (q̇_prev = J(q_des)⁺ v of the previous cycle), the
damped least-squares Newton steps of :class:`~dynarm_cli.planning.ik.PositionIK` (the same
:func:`~dynarm_cli.planning.kernels.dls_step`), the planned rates J(q_des)⁺ v, and eq. (8)'s
geometry at q_des (the world joint axes and the gimbals' parent-link rotations), with the forward
kinematics of :mod:`dynarm_cli.model.chain` instead of ~6 Python-level Pinocchio and kernel calls
per cycle.

The Newton loop is :func:`solve_ik_chain`, shared with the flight's open-loop plan ahead
(:mod:`dynarm_cli.planning.reference_kernels`). It stops at the first cycle it cannot finish alone — a step that leaves the joint limits or meets
a singular J Jᵀ + δI (the IK's bounded step is scipy's ``lsq_linear``), no convergence within the
iteration cap (the IK's error), or singular planned rates (least squares) — and returns its index:
the caller plans that cycle through the Pinocchio path and calls it again from the next one.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.model.chain import chain_jacobian, chain_placements, frame_in_world
from dynarm_cli.planning.kernels import (
    CONVERGED,
    CONVERGED_AT_LIMIT,
    STEPPED,
    dls_step,
    pinv_velocity,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Entries of the ``settings`` array of :func:`plan_targets`.
SET_DAMPING, SET_MAX_STEP, SET_TOLERANCE_SQ, SET_MAX_ITERATIONS, SET_FIRST_ITERATIONS = range(5)
#: Entries of the ``state`` array of :func:`plan_targets`.
STATE_T_PREV, STATE_HAS_RATES, STATE_FIRST = range(3)


@njit(cache=True, nogil=True)
def solve_ik_chain(
    parents: IntArray,
    placements_parent: FloatArray,
    axes_local: FloatArray,
    ee_joint: int,
    ee_offset: FloatArray,
    ee_mask: FloatArray,
    sk: IntArray,
    q_lower_sk: FloatArray,
    q_upper_sk: FloatArray,
    damping: float,
    max_step: float,
    tolerance_sq: float,
    n_iter: int,
    target_world: FloatArray,
    q: FloatArray,
    oMi_out: FloatArray,
    J_out: FloatArray,
    J_ee_out: FloatArray,
) -> tuple[bool, int, float, FloatArray]:
    """The plain damped least-squares Newton steps of
    :meth:`~dynarm_cli.planning.ik.PositionIK.solve` from ``q`` [rad] (updated in place) towards
    ``target_world`` [m], at most ``n_iter`` steps, with the chain's forward kinematics.

    Returns (converged, iterations, ‖e‖² [m²], the end-effector placement (4, 4) at q). On
    convergence ``oMi_out`` (Nj, 4, 4), ``J_out`` (6, Nq) (Pinocchio's ``data.J``) and ``J_ee_out``
    (3, Nq) (the end-effector point's world-aligned Jacobian, zero off ``ee_mask``) are those of
    the returned q. Not converged: a step left the joint limits or met a singular J Jᵀ + δI (the
    IK's bounded step, scipy's ``lsq_linear``, is the caller's), or the cap was reached.
    """
    nq = q.shape[0]
    err2 = 0.0
    M_ee = np.empty((4, 4))
    for it in range(n_iter + 1):
        chain_placements(parents, placements_parent, axes_local, q, oMi_out)
        chain_jacobian(oMi_out, axes_local, J_out)
        M_ee = frame_in_world(oMi_out[ee_joint], ee_offset)
        p0, p1, p2 = M_ee[0, 3], M_ee[1, 3], M_ee[2, 3]
        for k in range(nq):  # the end-effector point's Jacobian, world-aligned (3, Nq)
            if ee_mask[k] == 0.0:
                J_ee_out[0, k] = J_ee_out[1, k] = J_ee_out[2, k] = 0.0
                continue
            a0, a1, a2 = J_out[3, k], J_out[4, k], J_out[5, k]
            J_ee_out[0, k] = J_out[0, k] + a1 * p2 - a2 * p1
            J_ee_out[1, k] = J_out[1, k] + a2 * p0 - a0 * p2
            J_ee_out[2, k] = J_out[2, k] + a0 * p1 - a1 * p0
        code, err2 = dls_step(
            J_ee_out,
            target_world,
            M_ee[:3, 3],
            q,
            sk,
            q_lower_sk,
            q_upper_sk,
            damping,
            max_step,
            tolerance_sq,
        )
        if code in (CONVERGED, CONVERGED_AT_LIMIT):
            return True, it, err2, M_ee
        if it == n_iter or code != STEPPED:
            break
    return False, 0, err2, M_ee


@njit(cache=True, nogil=True)
def plan_targets(
    parents: IntArray,
    placements_parent: FloatArray,
    axes_local: FloatArray,
    ee_joint: int,
    ee_offset: FloatArray,
    ee_mask: FloatArray,
    sk: IntArray,
    q_lower_sk: FloatArray,
    q_upper_sk: FloatArray,
    gimbal_parent_joints: IntArray,
    settings: FloatArray,
    pos_world: FloatArray,
    vel_world: FloatArray,
    times: FloatArray,
    start: int,
    state_q: FloatArray,
    state_qd: FloatArray,
    state: FloatArray,
    q_des_out: FloatArray,
    axes_out: FloatArray,
    rotations_out: FloatArray,
    iterations_out: IntArray,
    errors_out: FloatArray,
) -> int:
    """Plan cycles ``start``, ``start + 1``, … of the block; the index of the first cycle not
    planned (M when all were).

    Chain: ``parents``, ``placements_parent``, ``axes_local`` (a
    :class:`~dynarm_cli.model.chain.RevoluteChain`); the end effector is ``ee_offset`` (4, 4) in
    joint ``ee_joint``, moved by the joints where ``ee_mask`` (Nq,) is 1; ``sk`` the skeleton
    joints with limits ``q_lower_sk``, ``q_upper_sk`` [rad]; ``gimbal_parent_joints`` (G,) the
    joint ids of the gimbals' parent links. ``settings`` = [δ [m²], max step [rad], tolerance²
    [m²], iteration cap, first solve's cap]. Targets ``pos_world``, ``vel_world`` (M, 3) [m],
    [m/s] at ``times`` (M,) [s].

    ``state_q``, ``state_qd`` (Nq,) and ``state`` = [t_prev [s], has rates, first solve] carry
    the warm start from cycle to cycle (updated in place). Writes rows of ``q_des_out`` (M, Nq),
    ``axes_out`` (M, 3, Nq), ``rotations_out`` (M, G, 3, 3), ``iterations_out``, ``errors_out`` [m].
    """
    nq = state_q.shape[0]
    nj = parents.shape[0]
    damping, max_step = settings[SET_DAMPING], settings[SET_MAX_STEP]
    tol2 = settings[SET_TOLERANCE_SQ]
    oMi = np.empty((nj, 4, 4))
    J = np.empty((6, nq))
    J_ee = np.zeros((3, nq))
    pinv, y, ee_vel = np.empty((sk.size, 3)), np.empty(3), np.empty(3)
    q = np.empty(nq)
    qd_plan = np.empty(nq)
    for j in range(start, times.shape[0]):
        t = times[j]
        first = state[STATE_FIRST] != 0.0
        n_iter = int(settings[SET_FIRST_ITERATIONS] if first else settings[SET_MAX_ITERATIONS])
        dt = t - state[STATE_T_PREV]
        has_rates = state[STATE_HAS_RATES] != 0.0
        for k in range(nq):
            q[k] = state_q[k] + state_qd[k] * dt if has_rates else state_q[k]
        converged, iterations, err2, _ = solve_ik_chain(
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
        for k in range(nq):
            qd_plan[k] = 0.0
        if not pinv_velocity(J_ee, sk, damping, vel_world[j], qd_plan, pinv, y, ee_vel):
            return j
        for k in range(nq):
            q_des_out[j, k] = q[k]
            state_q[k] = q[k]
            state_qd[k] = qd_plan[k]
            for i in range(3):
                axes_out[j, i, k] = J[3 + i, k]
        for g in range(gimbal_parent_joints.shape[0]):
            M = oMi[gimbal_parent_joints[g]]
            for r in range(3):
                for c in range(3):
                    rotations_out[j, g, r, c] = M[r, c]
        iterations_out[j] = iterations
        errors_out[j] = math.sqrt(err2)
        state[STATE_T_PREV] = t
        state[STATE_HAS_RATES] = 1.0
        state[STATE_FIRST] = 0.0
    return times.shape[0]
