"""Gimbal commands from desired thrust vectors, in one compiled call per control cycle.

Each rotor with a gimbal is pointed along its desired world-frame thrust f_i: the direction of
f_i in the gimbal's zero frame (:func:`~dynarm_cli.control.flight_polytope.perpendicular_basis`
of the rotor's nominal axis n_i and the first gimbal axis) gives the roll φ and pitch θ of
:func:`~dynarm_cli.control.flight_polytope.gimbal_angles`, clipped to the joints' limits. A rotor
asked for less than ``min_thrust`` [N] keeps its previous command (no direction to follow).

:func:`steer_gimbals` does that for all rotors in one numba loop; it replaced ~10 numpy calls per
rotor (``np.cross``, ``norm``, ``stack``, ``clip``: ~0.45 ms of a 1 kHz flight cycle on dragon4).
The numpy functions stay the reference (``tests/test_flight_steering.py``: 1e-12).
"""

from __future__ import annotations

import numpy as np
from numba import njit
from numpy.typing import NDArray

from dynarm_cli.control.flight_kernels import basis_into
from dynarm_cli.model.floating import FlightModel

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.int64]


@njit(cache=True, nogil=True)
def steer_gimbals(
    nominal: FloatArray,
    roll: FloatArray,
    thrust: FloatArray,
    dofs: IntArray,
    lower: FloatArray,
    upper: FloatArray,
    min_thrust: float,
    command: FloatArray,
) -> None:
    """Update ``command`` (the gimbal angles of every rotor, rotor after rotor) [rad] in place.

    Args:
        nominal, roll: each rotor's nominal axis and first gimbal axis, world frame (Nr, 3).
        thrust: desired thrust vectors, world frame (Nr, 3) [N].
        dofs: gimbal DoFs per rotor (Nr,) (0, 1 or 2).
        lower, upper: joint limits of the entries of ``command`` [rad].
        min_thrust: below this ‖f_i‖ [N] rotor i keeps its command.
    """
    basis = np.empty((3, 3))
    k = 0
    for i in range(nominal.shape[0]):
        d = dofs[i]
        if d == 0:
            continue
        f0, f1, f2 = thrust[i, 0], thrust[i, 1], thrust[i, 2]
        if np.sqrt(f0 * f0 + f1 * f1 + f2 * f2) >= min_thrust:
            basis_into(nominal[i], roll[i], True, basis)
            x = basis[0, 0] * f0 + basis[1, 0] * f1 + basis[2, 0] * f2
            y = basis[0, 1] * f0 + basis[1, 1] * f1 + basis[2, 1] * f2
            z = basis[0, 2] * f0 + basis[1, 2] * f1 + basis[2, 2] * f2
            norm = np.sqrt(x * x + y * y + z * z)
            x, y, z = x / norm, y / norm, z / norm
            phi = np.arctan2(-y, z)
            command[k] = min(max(phi, lower[k]), upper[k])
            if d == 2:
                theta = np.arcsin(min(max(x, -1.0), 1.0))
                command[k + 1] = min(max(theta, lower[k + 1]), upper[k + 1])
        k += d


class GimbalSteering:
    """The gimbal commands of a floating ``model``'s rotors (robot vectoring-joint order)."""

    def __init__(self, model: FlightModel, min_thrust: float = 0.5) -> None:
        robot = model.robot
        self.min_thrust = float(min_thrust)
        self.dofs = np.array([r.gimbal_dofs for r in model.rotors], dtype=np.int64)
        idx = [j for r in robot.rotors for j in r.vectoring_idx]
        self.lower = np.ascontiguousarray(robot.q_lower[idx], dtype=float)
        self.upper = np.ascontiguousarray(robot.q_upper[idx], dtype=float)

    def update(
        self, nominal: FloatArray, roll: FloatArray, thrust: FloatArray, command: FloatArray
    ) -> None:
        """Point every gimbal of ``command`` (updated in place) along ``thrust`` (Nr, 3) [N]."""
        steer_gimbals(
            nominal, roll, np.ascontiguousarray(thrust, dtype=float), self.dofs,
            self.lower, self.upper, self.min_thrust, command,
        )  # fmt: skip
