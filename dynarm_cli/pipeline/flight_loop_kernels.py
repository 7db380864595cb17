"""The flight simulation's per-cycle checks and worst errors in one compiled call.

:func:`cycle_errors` replaces ~20 small numpy/Pinocchio calls of the loop of
:func:`~dynarm_cli.pipeline.flight_sim.run_flight_simulation` (``isfinite``, ``norm``, ``log3``,
``max``: ~1–3 µs each): the finiteness of the true state, the base position error that stops a
diverged run, and the running maxima of ``flight.json``. The attitude error is the rotation
angle of the base quaternion, 2 atan2(‖(x, y, z)‖, |w|), which is ‖log₃(R_WB)‖ (Pinocchio's
``log3``) without forming R (``tests/test_flight_loop.py`` checks both to 1e-12).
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
