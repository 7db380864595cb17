"""Forward kinematics of a chain of revolute joints, compiled (numba), from Pinocchio's model.

Pinocchio builds the model: the tree, each joint's placement in its parent and its axis. The
closed loop's two hot paths — the warm-started IK of a block of targets
(:mod:`dynarm_cli.planning.targets`) and the one kinematics pass of each control cycle
(:mod:`dynarm_cli.planning.loop_kernels`) — evaluate the same forward kinematics inside their
compiled kernels instead of through Python-level Pinocchio calls, whose ~0.5 µs each plus ~1 µs per
kernel call between them were most of a cycle. Pinocchio stays the reference: the per-cycle planner
and every other path use it, and the tests check these placements, J and J̇ against
Pinocchio's to 1e-12.

Joint ids are Pinocchio's (0 = the universe, joint id i moves velocity index i − 1). Only 1-DoF
revolute joints (Pinocchio's RX, RY, RZ and RevoluteUnaligned): for any other joint type
:func:`revolute_chain` returns None and the caller keeps the Pinocchio path.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]

#: Pinocchio joint models whose motion is a rotation about a fixed axis of the joint frame.
REVOLUTE_JOINTS = frozenset(
    {"JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"}
)


@dataclass(frozen=True)
class RevoluteChain:
    """The constants of the forward kinematics, indexed by Pinocchio joint id (Nj = Nq + 1)."""

    parents: IntArray  # (Nj,) parent joint id (entry 0, the universe: 0)
    placements_parent: FloatArray  # (Nj, 4, 4) joint frame in its parent's at q = 0 (0: identity)
    axes_local: FloatArray  # (Nj, 3) unit rotation axis in the joint frame (row 0: zero)


def revolute_chain(model: pin.Model) -> RevoluteChain | None:
    """The chain of ``model``, or None when a joint is not a 1-DoF revolute joint."""
    nj = model.njoints
    parents = np.zeros(nj, dtype=np.intp)
    placements = np.zeros((nj, 4, 4))
    placements[0] = np.eye(4)
    axes = np.zeros((nj, 3))
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    for i in range(1, nj):
        joint = model.joints[i]
        if joint.shortname() not in REVOLUTE_JOINTS or joint.nq != 1 or joint.nv != 1:
            return None
        subspace = np.asarray(data.joints[i].S, dtype=float).reshape(6)  # [v; ω] in the joint
        axis = subspace[3:]
        if np.any(subspace[:3] != 0.0) or abs(float(np.linalg.norm(axis)) - 1.0) > 1e-12:
            return None
        parents[i] = model.parents[i]
        placements[i] = model.jointPlacements[i].homogeneous
        axes[i] = axis
    return RevoluteChain(parents, placements, axes)


@njit(cache=True, nogil=True, inline="always")
def chain_placements(
    parents: IntArray,
    placements_parent: FloatArray,
    axes_local: FloatArray,
    q: FloatArray,
    oMi_out: FloatArray,
) -> None:
    """World placement of every joint frame at ``q`` [rad] into ``oMi_out`` (Nj, 4, 4).

    oMi = oMi(parent) · placement · (R(axis, q), 0), with R = c I + s [u]× + (1 − c) u uᵀ.
    Scalar arithmetic, no temporaries (0.75 instead of 1.25 µs for 12 joints).
    """
    M, P = oMi_out, placements_parent
    for r in range(4):
        for k in range(4):
            M[0, r, k] = 1.0 if r == k else 0.0
    for j in range(1, parents.shape[0]):
        u0, u1, u2 = axes_local[j, 0], axes_local[j, 1], axes_local[j, 2]
        c, s = math.cos(q[j - 1]), math.sin(q[j - 1])
        t = 1.0 - c
        r00, r01, r02 = c + t * u0 * u0, t * u0 * u1 - s * u2, t * u0 * u2 + s * u1
        r10, r11, r12 = t * u1 * u0 + s * u2, c + t * u1 * u1, t * u1 * u2 - s * u0
        r20, r21, r22 = t * u2 * u0 - s * u1, t * u2 * u1 + s * u0, c + t * u2 * u2
        w = parents[j]
        for r in range(3):  # translation: oMi(parent) applied to the placement's origin
            M[j, r, 3] = M[w, r, 0] * P[j, 0, 3] + M[w, r, 1] * P[j, 1, 3] + M[w, r, 2] * P[j, 2, 3]
            M[j, r, 3] += M[w, r, 3]
        # A = placement rotation · R(axis, q), row by row
        a00 = P[j, 0, 0] * r00 + P[j, 0, 1] * r10 + P[j, 0, 2] * r20
        a01 = P[j, 0, 0] * r01 + P[j, 0, 1] * r11 + P[j, 0, 2] * r21
        a02 = P[j, 0, 0] * r02 + P[j, 0, 1] * r12 + P[j, 0, 2] * r22
        a10 = P[j, 1, 0] * r00 + P[j, 1, 1] * r10 + P[j, 1, 2] * r20
        a11 = P[j, 1, 0] * r01 + P[j, 1, 1] * r11 + P[j, 1, 2] * r21
        a12 = P[j, 1, 0] * r02 + P[j, 1, 1] * r12 + P[j, 1, 2] * r22
        a20 = P[j, 2, 0] * r00 + P[j, 2, 1] * r10 + P[j, 2, 2] * r20
        a21 = P[j, 2, 0] * r01 + P[j, 2, 1] * r11 + P[j, 2, 2] * r21
        a22 = P[j, 2, 0] * r02 + P[j, 2, 1] * r12 + P[j, 2, 2] * r22
        for r in range(3):  # rotation: oMi(parent) rotation · A
            w0, w1, w2 = M[w, r, 0], M[w, r, 1], M[w, r, 2]
            M[j, r, 0] = w0 * a00 + w1 * a10 + w2 * a20
            M[j, r, 1] = w0 * a01 + w1 * a11 + w2 * a21
            M[j, r, 2] = w0 * a02 + w1 * a12 + w2 * a22
        M[j, 3, 0], M[j, 3, 1], M[j, 3, 2], M[j, 3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True, nogil=True, inline="always")
def chain_jacobian(oMi: FloatArray, axes_local: FloatArray, J_out: FloatArray) -> None:
    """Pinocchio's world Jacobian (``data.J``) from the placements: J_out (6, Nq), column k =
    (p × a, a) with a the world axis and p the origin of joint k + 1 (rows [v; ω])."""
    for j in range(1, oMi.shape[0]):
        M = oMi[j]
        u0, u1, u2 = axes_local[j, 0], axes_local[j, 1], axes_local[j, 2]
        a0 = M[0, 0] * u0 + M[0, 1] * u1 + M[0, 2] * u2
        a1 = M[1, 0] * u0 + M[1, 1] * u1 + M[1, 2] * u2
        a2 = M[2, 0] * u0 + M[2, 1] * u1 + M[2, 2] * u2
        p0, p1, p2 = M[0, 3], M[1, 3], M[2, 3]
        k = j - 1
        J_out[0, k] = p1 * a2 - p2 * a1
        J_out[1, k] = p2 * a0 - p0 * a2
        J_out[2, k] = p0 * a1 - p1 * a0
        J_out[3, k], J_out[4, k], J_out[5, k] = a0, a1, a2


@njit(cache=True, nogil=True, inline="always")
def chain_jacobian_derivative(
    parents: IntArray, J: FloatArray, qd: FloatArray, dJ_out: FloatArray
) -> None:
    """Pinocchio's ``data.dJ`` (6, Nq) at the rates ``qd`` [rad/s]: column k = (v, ω) × J_k,
    the spatial cross product with the world velocity (v at the origin, ω) of joint k + 1's body."""
    nj = parents.shape[0]
    vel = np.zeros((nj, 6))  # (v at the world origin, ω) of each body
    for j in range(1, nj):
        k = j - 1
        b, pv = vel[j], vel[parents[j]]
        for r in range(6):
            b[r] = pv[r] + J[r, k] * qd[k]
        v0, v1, v2, w0, w1, w2 = b[0], b[1], b[2], b[3], b[4], b[5]
        l0, l1, l2, a0, a1, a2 = J[0, k], J[1, k], J[2, k], J[3, k], J[4, k], J[5, k]
        dJ_out[0, k] = w1 * l2 - w2 * l1 + v1 * a2 - v2 * a1
        dJ_out[1, k] = w2 * l0 - w0 * l2 + v2 * a0 - v0 * a2
        dJ_out[2, k] = w0 * l1 - w1 * l0 + v0 * a1 - v1 * a0
        dJ_out[3, k] = w1 * a2 - w2 * a1
        dJ_out[4, k] = w2 * a0 - w0 * a2
        dJ_out[5, k] = w0 * a1 - w1 * a0


@njit(cache=True, nogil=True, inline="always")
def frame_in_world(placement_joint: FloatArray, offset: FloatArray) -> FloatArray:
    """(4, 4) world placement of a frame: the joint's placement (4, 4) times the frame's fixed
    placement in the joint (4, 4); rows 0-2 rotation | translation."""
    out = np.zeros((4, 4))
    for i in range(3):
        for j in range(3):
            out[i, j] = (
                placement_joint[i, 0] * offset[0, j]
                + placement_joint[i, 1] * offset[1, j]
                + placement_joint[i, 2] * offset[2, j]
            )
        out[i, 3] = (
            placement_joint[i, 0] * offset[0, 3]
            + placement_joint[i, 1] * offset[1, 3]
            + placement_joint[i, 2] * offset[2, 3]
            + placement_joint[i, 3]
        )
    out[3, 3] = 1.0
    return out


@njit(cache=True, nogil=True)
def chain_kinematics(
    parents: IntArray,
    placements_parent: FloatArray,
    axes_local: FloatArray,
    q: FloatArray,
    qd: FloatArray,
    oMi_out: FloatArray,
    J_out: FloatArray,
    dJ_out: FloatArray,
) -> None:
    """Placements (Nj, 4, 4), world Jacobian and its derivative (6, Nq) at ``q`` [rad], ``qd``
    [rad/s]: what Pinocchio's ``computeJointJacobiansTimeVariation`` leaves in ``data.oMi``,
    ``data.J`` and ``data.dJ``."""
    chain_placements(parents, placements_parent, axes_local, q, oMi_out)
    chain_jacobian(oMi_out, axes_local, J_out)
    chain_jacobian_derivative(parents, J_out, qd, dJ_out)


def forward_kinematics(
    chain: RevoluteChain, q: FloatArray, qd: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(oMi (Nj, 4, 4), J (6, Nq), J̇ (6, Nq)) at ``q`` [rad], ``qd`` [rad/s], new arrays."""
    nj = chain.parents.shape[0]
    oMi, J, dJ = np.empty((nj, 4, 4)), np.empty((6, nj - 1)), np.empty((6, nj - 1))
    chain_kinematics(
        chain.parents,
        chain.placements_parent,
        chain.axes_local,
        np.ascontiguousarray(q, dtype=float),
        np.ascontiguousarray(qd, dtype=float),
        oMi,
        J,
        dJ,
    )
    return oMi, J, dJ
