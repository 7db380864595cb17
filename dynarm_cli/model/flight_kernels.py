"""Compiled (numba) assembly of :class:`~dynarm_cli.model.floating.FlightModel`'s terms in one call.

After Pinocchio's passes at (q, v) — ``crba`` (M's upper triangle), ``computeJointJacobians``
(the joint placements ``oMi`` and the world-frame joint Jacobians ``J``) and
``nonLinearEffects`` (h, the joint velocities ``v`` and ``a_gf``) — everything else of a step is
plain arithmetic on those arrays, read through views into Pinocchio's data that ``FlightModel``
takes once:

* frame placements: ``oMf = oMi[joint] · jMf`` (jMf the frame's constant placement);
* the rotor wrench maps: with (v_k, ω_k) column k of the world-frame Jacobian ``J`` (the spatial
  velocity at the world origin, Pinocchio's WORLD convention) and p_i rotor i's origin, the point
  velocity is v_k + ω_k × p_i, so row k of ``B_vector_i`` is (v_k + ω_k × p_i + σ_i ω_k)ᵀ for the
  columns k that move the rotor (the support of its joint) — the same numbers as
  ``(J_i[:3] + σ_i J_i[3:])ᵀ R_WRᵀ`` with J_i the LOCAL frame Jacobian, without forming J_i — and
  ``B_axis_i = B_vector_i z_i``;
* the end-effector point: its Jacobian the same way (world axes), and J̇v, its classical
  acceleration at q̈ = 0: ``a_gf`` is the joint's spatial acceleration with the gravity field
  added at the root (``a_gf = a − X g``; in the joint frame its linear part is ``a + Rᵀ(−g)``),
  so a = a_gf + (Rᵀ g, 0), and the classical acceleration of the point r (joint frame) is
  R (a_lin + α × r + ω × (v_lin + ω × r)).

``tests/test_floating.py`` and ``tests/test_flight_fast.py`` compare every output with
Pinocchio's own frame Jacobians and classical acceleration (1e-12). ``cache=True``: compiled
once per machine.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]


@njit(cache=True, nogil=True)
def _frame_placement(
    rot_joint: FloatArray,
    pos_joint: FloatArray,
    rot_static: FloatArray,
    pos_static: FloatArray,
    rot_out: FloatArray,
    pos_out: FloatArray,
) -> None:
    """rot_out, pos_out = (R_j R_s, p_j + R_j p_s): oMf = oMi · jMf."""
    for r in range(3):
        s = pos_joint[r]
        for c in range(3):
            s += rot_joint[r, c] * pos_static[c]
            rot_out[r, c] = (
                rot_joint[r, 0] * rot_static[0, c]
                + rot_joint[r, 1] * rot_static[1, c]
                + rot_joint[r, 2] * rot_static[2, c]
            )
        pos_out[r] = s


@njit(cache=True, nogil=True)
def flight_terms(
    mass_upper: FloatArray,
    nle: FloatArray,
    jacobian_world: FloatArray,
    rot_joint: tuple[FloatArray, ...],
    pos_joint: tuple[FloatArray, ...],
    rot_static: FloatArray,
    pos_static: FloatArray,
    support: NDArray[np.bool_],
    sigma: FloatArray,
    nominal_axis_parent: FloatArray,
    roll_axis_parent: FloatArray,
    velocity_ee_joint: FloatArray,
    accel_gf_ee_joint: FloatArray,
    gravity_world: FloatArray,
    M: FloatArray,
    h: FloatArray,
    B: FloatArray,
    B_axis: FloatArray,
    axis: FloatArray,
    nominal: FloatArray,
    roll: FloatArray,
    pos: FloatArray,
    ee_pos: FloatArray,
    J_ee: FloatArray,
    drift: FloatArray,
) -> None:
    """Write M, h, B_vector, B_axis, the rotor axes, nominal axes, roll axes, rotor origins, the
    end-effector position, its Jacobian (3, nv) and its drift J̇v (world frame) into the arrays
    given last (every entry; the caller allocates them: ~1.6 µs less than returning them).

    Frames k = 0 … Nr−1 are the rotors, Nr … 2Nr−1 their parent links, 2Nr the end effector:
    ``rot_joint[k]`` / ``pos_joint[k]`` the placement of frame k's joint (views of Pinocchio's
    ``oMi``), ``rot_static[k]`` / ``pos_static[k]`` the frame in that joint, ``support[k]`` the
    velocity columns that move it. ``mass_upper``: M's upper triangle (``crba``); ``nle``: h;
    ``jacobian_world`` (6, nv): Pinocchio's ``data.J``; the end-effector joint's velocity and
    ``a_gf`` (6,) in its frame, [linear; angular].
    """
    nv, nr = nle.shape[0], sigma.shape[0]
    for r in range(nv):
        h[r] = nle[r]
        for c in range(nv):
            M[r, c] = mass_upper[r, c] if c >= r else mass_upper[c, r]
    B[:, :] = 0.0
    B_axis[:, :] = 0.0
    J_ee[:, :] = 0.0
    R = np.empty((3, 3))
    p = np.empty(3)
    for i in range(nr):
        _frame_placement(rot_joint[i], pos_joint[i], rot_static[i], pos_static[i], R, pos[i])
        s = sigma[i]
        p0, p1, p2 = pos[i, 0], pos[i, 1], pos[i, 2]
        z0, z1, z2 = R[0, 2], R[1, 2], R[2, 2]
        axis[i, 0], axis[i, 1], axis[i, 2] = z0, z1, z2
        for k in range(nv):
            if not support[i, k]:
                continue
            w0, w1, w2 = jacobian_world[3, k], jacobian_world[4, k], jacobian_world[5, k]
            b0 = jacobian_world[0, k] + w1 * p2 - w2 * p1 + s * w0
            b1 = jacobian_world[1, k] + w2 * p0 - w0 * p2 + s * w1
            b2 = jacobian_world[2, k] + w0 * p1 - w1 * p0 + s * w2
            B[k, 3 * i], B[k, 3 * i + 1], B[k, 3 * i + 2] = b0, b1, b2
            B_axis[k, i] = b0 * z0 + b1 * z1 + b2 * z2
        _frame_placement(
            rot_joint[nr + i], pos_joint[nr + i], rot_static[nr + i], pos_static[nr + i], R, p
        )
        for c in range(3):
            nominal[i, c] = (
                R[c, 0] * nominal_axis_parent[i, 0]
                + R[c, 1] * nominal_axis_parent[i, 1]
                + R[c, 2] * nominal_axis_parent[i, 2]
            )
            roll[i, c] = (
                R[c, 0] * roll_axis_parent[i, 0]
                + R[c, 1] * roll_axis_parent[i, 1]
                + R[c, 2] * roll_axis_parent[i, 2]
            )
    e = 2 * nr
    _frame_placement(rot_joint[e], pos_joint[e], rot_static[e], pos_static[e], R, ee_pos)
    for k in range(nv):
        if not support[e, k]:
            continue
        w0, w1, w2 = jacobian_world[3, k], jacobian_world[4, k], jacobian_world[5, k]
        J_ee[0, k] = jacobian_world[0, k] + w1 * ee_pos[2] - w2 * ee_pos[1]
        J_ee[1, k] = jacobian_world[1, k] + w2 * ee_pos[0] - w0 * ee_pos[2]
        J_ee[2, k] = jacobian_world[2, k] + w0 * ee_pos[1] - w1 * ee_pos[0]
    # the end-effector point's classical acceleration at q̈ = 0, in the joint frame, then world
    Rj, r = rot_joint[e], pos_static[e]
    vl, w = velocity_ee_joint[:3], velocity_ee_joint[3:]
    g_joint = np.empty(3)  # Rᵀ g: a = a_gf + (Rᵀ g, 0)
    for c in range(3):
        g_joint[c] = Rj[0, c] * gravity_world[0] + Rj[1, c] * gravity_world[1]
        g_joint[c] += Rj[2, c] * gravity_world[2]
    al, aw = accel_gf_ee_joint[:3], accel_gf_ee_joint[3:]
    vp = np.empty(3)  # point velocity v + ω × r
    vp[0] = vl[0] + w[1] * r[2] - w[2] * r[1]
    vp[1] = vl[1] + w[2] * r[0] - w[0] * r[2]
    vp[2] = vl[2] + w[0] * r[1] - w[1] * r[0]
    acc = np.empty(3)  # a + α × r + ω × v_p
    acc[0] = al[0] + g_joint[0] + aw[1] * r[2] - aw[2] * r[1] + w[1] * vp[2] - w[2] * vp[1]
    acc[1] = al[1] + g_joint[1] + aw[2] * r[0] - aw[0] * r[2] + w[2] * vp[0] - w[0] * vp[2]
    acc[2] = al[2] + g_joint[2] + aw[0] * r[1] - aw[1] * r[0] + w[0] * vp[1] - w[1] * vp[0]
    for c in range(3):
        drift[c] = Rj[c, 0] * acc[0] + Rj[c, 1] * acc[1] + Rj[c, 2] * acc[2]
