"""The flight simulation's per-cycle work in two compiled calls.

The loop of :func:`~dynarm_cli.pipeline.flight_sim.run_flight_simulation` calls

* :func:`state_error` on the true DART state, before the controller: the finiteness of every
  entry and the base position error that stops a diverged run, in one call;
* :func:`cycle_outputs` after the controller: the applied rotor thrusts (first-order lag, noise,
  limits: :class:`~dynarm_cli.pipeline.flight_realism.RotorThrust`'s formulas), the world-frame
  thrust vectors λ_i z_i, the logged joint references with the gimbal commands inserted, the
  joint rows of M q̈ + h, and the running maxima of ``flight.json`` (:func:`cycle_errors`), into
  one fresh output array per cycle.

They replace ~25 small numpy/Pinocchio calls (``isfinite``, ``norm``, ``log3``, ``minimum``,
``max``, fancy indexing, ``copy``: ~0.3–1.5 µs each). Every entry is the same IEEE operation as
the numpy formula it replaces, in the same order (no fused multiply-add: numba's default), so the
log is bit for bit the same; the matrix–vector products stay numpy's (BLAS) for that reason
(``tests/test_flight_loop_body.py`` compares the records with the numpy formulas, bit for bit).
The attitude error is the rotation angle of the base quaternion, 2 atan2(‖(x, y, z)‖, |w|),
which is ‖log₃(R_WB)‖ (Pinocchio's ``log3``) without forming R (``tests/test_flight_loop.py``
checks both to 1e-12).

:func:`rigid_allocation` is the multirotor baseline's thrust allocation (least squares, magnitude
clip, projection on the rotor axes) in one call, at round-off from its numpy form.
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]

#: Slots of the ``worst`` array of :func:`cycle_errors`.
WORST_SLOTS = ("pos", "rot", "ee", "thrust", "tau", "pos_m", "rot_m", "ee_m")


@njit(cache=True, nogil=True)
def _attitude_angle(q: FloatArray) -> float:
    """Rotation angle [rad] of the (possibly unnormalised) base quaternion q[3:7] (x, y, z, w)."""
    x, y, z, w = q[3], q[4], q[5], q[6]
    return 2.0 * np.arctan2(np.sqrt(x * x + y * y + z * z), abs(w))


@njit(cache=True, nogil=True)
def _distance(a: FloatArray, b: FloatArray) -> float:
    d0, d1, d2 = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    return float(np.sqrt(d0 * d0 + d1 * d1 + d2 * d2))


@njit(cache=True, nogil=True)
def state_is_finite(q: FloatArray, v: FloatArray) -> bool:
    """Whether every entry of the state (q, v) is finite."""
    finite = True
    for x in q:
        finite &= np.isfinite(x)
    for x in v:
        finite &= np.isfinite(x)
    return finite


@njit(cache=True, nogil=True)
def base_error(q: FloatArray, base_target: FloatArray) -> float:
    """‖p_base − p_target‖ [m] of a free-flyer configuration q."""
    return _distance(q[:3], base_target)


@njit(cache=True, nogil=True)
def cycle_errors(
    q_true: FloatArray,
    q_meas: FloatArray,
    base_target: FloatArray,
    ee_true: FloatArray,
    ee_meas: FloatArray,
    ee_target: FloatArray,
    thrust: FloatArray,
    thrust_max: FloatArray,
    tau: FloatArray,
    skeleton: IntArray,
    tau_peak: FloatArray,
    worst: FloatArray,
) -> None:
    """Raise the running maxima ``worst`` (slots :data:`WORST_SLOTS`) by this cycle's errors.

    Args:
        q_true, q_meas: true and measured free-flyer configurations.
        base_target: held base position [m]; ee_true, ee_meas, ee_target: end effector [m].
        thrust, thrust_max: commanded thrusts and their limits [N] (Nr,).
        tau: joint torques [N·m] (n,); skeleton: the skeleton joints' indices; tau_peak: their
            peak torques [N·m].
    """
    values = (
        _distance(q_true[:3], base_target),
        _attitude_angle(q_true),
        _distance(ee_true, ee_target),
        0.0,
        0.0,
        _distance(q_meas[:3], base_target),
        _attitude_angle(q_meas),
        _distance(ee_meas, ee_target),
    )
    ratio_thrust = -np.inf
    for i in range(thrust.shape[0]):
        ratio_thrust = max(ratio_thrust, thrust[i] / thrust_max[i])
    ratio_tau = -np.inf
    for j in range(skeleton.shape[0]):
        ratio_tau = max(ratio_tau, abs(tau[skeleton[j]]) / tau_peak[j])
    for k in range(8):
        value = values[k]
        if k == 3:
            value = ratio_thrust
        elif k == 4:
            value = ratio_tau
        if value > worst[k]:
            worst[k] = value


#: Slots of the ``carry`` array of :func:`cycle_outputs` after the :data:`WORST_SLOTS`: the
#: lagged rotor thrusts before noise [N] (Nr), then 1.0 once the rotors had a command.
CARRY_WORST = len(WORST_SLOTS)


@njit(cache=True, nogil=True)
def state_error(q: FloatArray, v: FloatArray, base_target: FloatArray) -> float:
    """‖p_base − p_target‖ [m] of the free-flyer state (q, v), or −1.0 if an entry of q or v is
    not finite (:func:`state_is_finite` and :func:`base_error` in one call)."""
    if not state_is_finite(q, v):
        return -1.0
    return _distance(q[:3], base_target)


@njit(cache=True, nogil=True)
def cycle_outputs(
    thrust_cmd: FloatArray,
    thrust_noise: FloatArray,
    rotor_axis_world: FloatArray,
    q_ref: FloatArray,
    gimbal_command: FloatArray,
    rnea_joints: FloatArray,
    bias: FloatArray,
    q_true: FloatArray,
    q_meas: FloatArray,
    ee_true: FloatArray,
    ee_meas: FloatArray,
    ee_target: FloatArray,
    tau: FloatArray,
    limits: FloatArray,
    indices: IntArray,
    carry: FloatArray,
    out: FloatArray,
    vectors: FloatArray,
) -> None:
    """One cycle's derived arrays into ``out`` and ``vectors``; ``rnea_joints`` and ``carry``
    updated in place.

    Args:
        thrust_cmd: commanded thrusts λ (Nr,) [N]; thrust_noise: this cycle's thrust noise draw
            (Nr,) [N], or empty for no ``sim.thrust_noise``.
        rotor_axis_world: each rotor's +z at the true state, world frame (Nr, 3).
        q_ref: joint references of the cycle (n,) [rad]; gimbal_command: the vectoring joints'
            commanded angles [rad] (inserted at their indices).
        rnea_joints: M[6:] q̈ (n,) [N·m], to which h[6:] of ``bias`` (nv,) is added; with an
            empty ``bias`` it is left as it is.
        q_true, q_meas, ee_true, ee_meas, ee_target, tau: as :func:`cycle_errors`.
        limits: [thrust_min (Nr) | thrust_max (Nr) | peak torques of the skeleton joints |
            base target position (3) [m] | lag factor α] (:func:`loop_constants`).
        indices: [vectoring joint indices | skeleton joint indices] (:func:`loop_constants`).
        carry: [worst (:data:`WORST_SLOTS`) | lagged thrusts (Nr) [N] | started flag].
        out: [applied thrusts (Nr) [N] | joint references with the gimbal commands (n,) [rad]].
        vectors: the applied thrust vectors λ_i z_i, world frame (Nr, 3) [N].
    """
    nr = thrust_cmd.shape[0]
    ng = gimbal_command.shape[0]
    n_sk = indices.shape[0] - ng
    lo = limits[:nr]
    hi = limits[nr : 2 * nr]
    tau_peak = limits[2 * nr : 2 * nr + n_sk]
    base_target = limits[2 * nr + n_sk : 2 * nr + n_sk + 3]
    alpha = limits[2 * nr + n_sk + 3]
    state = carry[CARRY_WORST : CARRY_WORST + nr]
    started = carry[CARRY_WORST + nr] != 0.0
    noisy = thrust_noise.shape[0] > 0
    # RotorThrust.apply: λ ← λ + α (clip(λ_cmd) − λ), then noise in the limits
    for i in range(nr):
        target = thrust_cmd[i]
        if target < lo[i]:
            target = lo[i]
        if target > hi[i]:
            target = hi[i]
        if not started or alpha == 1.0:
            state[i] = target
        else:
            state[i] = state[i] + alpha * (target - state[i])
        applied = state[i]
        if noisy:
            applied = state[i] + thrust_noise[i]
            if applied < lo[i]:
                applied = lo[i]
            if applied > hi[i]:
                applied = hi[i]
        out[i] = applied
        for j in range(3):
            vectors[i, j] = applied * rotor_axis_world[i, j]
    carry[CARRY_WORST + nr] = 1.0
    start = nr
    for j in range(q_ref.shape[0]):
        out[start + j] = q_ref[j]
    for g in range(ng):
        out[start + indices[g]] = gimbal_command[g]
    if bias.shape[0] > 0:
        nb = bias.shape[0] - rnea_joints.shape[0]
        for j in range(rnea_joints.shape[0]):
            rnea_joints[j] = rnea_joints[j] + bias[nb + j]
    cycle_errors(
        q_true, q_meas, base_target, ee_true, ee_meas, ee_target, thrust_cmd, hi, tau,
        indices[ng:], tau_peak, carry,
    )  # fmt: skip


def loop_constants(
    thrust_min: FloatArray,
    thrust_max: FloatArray,
    tau_peak_skeleton: FloatArray,
    base_target: FloatArray,
    lag: float,
    gimbal_idx: IntArray,
    skeleton_idx: IntArray,
) -> tuple[FloatArray, IntArray, FloatArray]:
    """(``limits``, ``indices``, a fresh ``carry``) of :func:`cycle_outputs` for a run.

    Args:
        thrust_min, thrust_max: rotor limits (Nr,) [N]; tau_peak_skeleton: peak torques of the
            skeleton joints [N·m]; base_target: held base position (3,) [m].
        lag: the rotors' lag factor α (:func:`~dynarm_cli.pipeline.flight_realism.lag_factor`).
        gimbal_idx, skeleton_idx: indices of the vectoring and of the skeleton joints.
    """
    parts = (thrust_min, thrust_max, tau_peak_skeleton, base_target, np.array([lag]))
    limits = np.concatenate(parts).astype(np.float64)
    indices = np.concatenate([gimbal_idx, skeleton_idx]).astype(np.int64)
    carry = np.zeros(CARRY_WORST + len(thrust_max) + 1)
    return limits, indices, carry


@njit(cache=True, nogil=True)
def rigid_bias(
    mass_base: FloatArray, rot_world: FloatArray, v_base: FloatArray, gravity_world: FloatArray
) -> FloatArray:
    """h_b [N, N·m] (6,): the base rows of the RNEA at the base twist with the joints at rest.

    With q̇_joints = 0 and q̈ = 0 every body moves rigidly with the base, so the base rows of
    M q̈ + h are those of one rigid body, the composite inertia M_bb (6, 6) (base frame, linear
    rows first — Pinocchio's free-flyer convention): M_bb a_g + v ×* (M_bb v), with the gravity
    acceleration a_g = [−R_WBᵀ g; 0] and the spatial force cross product
    [v; ω] ×* [f; n] = [ω × f; v × f + ω × n].

    Args:
        mass_base: M_bb; rot_world: R_WB (3, 3); v_base: [v_B; ω_B] (6,) base frame [m/s, rad/s];
        gravity_world: g (3,) [m/s²].
    """
    a_g = np.zeros(6)
    g0, g1, g2 = gravity_world[0], gravity_world[1], gravity_world[2]
    for i in range(3):
        a_g[i] = -(rot_world[0, i] * g0 + rot_world[1, i] * g1 + rot_world[2, i] * g2)
    momentum = np.zeros(6)
    h = np.zeros(6)
    for r in range(6):
        m_v, m_a = 0.0, 0.0
        for c in range(6):
            m_v += mass_base[r, c] * v_base[c]
            m_a += mass_base[r, c] * a_g[c]
        momentum[r] = m_v
        h[r] = m_a
    v0, v1, v2, w0, w1, w2 = v_base[0], v_base[1], v_base[2], v_base[3], v_base[4], v_base[5]
    f0, f1, f2 = momentum[0], momentum[1], momentum[2]
    n0, n1, n2 = momentum[3], momentum[4], momentum[5]
    h[0] += w1 * f2 - w2 * f1
    h[1] += w2 * f0 - w0 * f2
    h[2] += w0 * f1 - w1 * f0
    h[3] += v1 * f2 - v2 * f1 + w1 * n2 - w2 * n1
    h[4] += v2 * f0 - v0 * f2 + w2 * n0 - w0 * n2
    h[5] += v0 * f1 - v1 * f0 + w0 * n1 - w1 * n0
    return h


@njit(cache=True, nogil=True)
def rigid_allocation(
    mass_base: FloatArray,
    acc_base: FloatArray,
    bias_base: FloatArray,
    thrust_map_base: FloatArray,
    rotor_axis_world: FloatArray,
    thrust_min: FloatArray,
    thrust_max: FloatArray,
    vectors: FloatArray,
    thrust: FloatArray,
) -> None:
    """The multirotor baseline's thrusts for the base wrench M_bb a + h_b, in one call.

    The least-squares (minimum-norm) thrust vectors f of B_base f = M_bb a + h_b (LAPACK
    ``gelsd``, singular values below ε·max(6, 3 Nr) times the largest cut, as
    ``numpy.linalg.lstsq(..., rcond=None)``), each scaled down to ‖f_i‖ ≤ λ_max,i, into
    ``vectors`` (Nr, 3) [N]; their components along each rotor's actual +z, clipped to the
    limits, into ``thrust`` (Nr,) [N].

    Args:
        mass_base: M_bb (6, 6); acc_base: the base task acceleration a (6,); bias_base: h_b (6,)
            [N, N·m]; thrust_map_base: B's base rows for thrust vectors (6, 3 Nr), C-contiguous.
        rotor_axis_world: each rotor's +z, world frame (Nr, 3); thrust_min, thrust_max: (Nr,) [N].
    """
    nr = thrust.shape[0]
    wrench = mass_base @ acc_base + bias_base
    rcond = np.finfo(np.float64).eps * max(thrust_map_base.shape[0], thrust_map_base.shape[1])
    f = np.linalg.lstsq(thrust_map_base, wrench, rcond)[0]
    for i in range(nr):
        f0, f1, f2 = f[3 * i], f[3 * i + 1], f[3 * i + 2]
        mag = np.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
        scale = min(1.0, thrust_max[i] / max(mag, 1e-12))
        f0, f1, f2 = f0 * scale, f1 * scale, f2 * scale
        vectors[i, 0], vectors[i, 1], vectors[i, 2] = f0, f1, f2
        lam = (
            f0 * rotor_axis_world[i, 0] + f1 * rotor_axis_world[i, 1] + f2 * rotor_axis_world[i, 2]
        )
        thrust[i] = min(max(lam, thrust_min[i]), thrust_max[i])
