"""Thrust-vectoring joint targets (paper eq. 8): point every thrust axis along world +z.

For a rotor whose gimbal rolls by φ about its parent link's x axis and then pitches by θ about the
rolled y axis, the thrust axis in the parent link frame is Rx(φ) Ry(θ) b3 = (sin θ, −sin φ cos θ,
cos φ cos θ). Setting it equal to r = ᴸRᵀ e_z = (R31, R32, R33) (the world vertical seen from the
parent link, R = ᵂR_L) gives

    φ = atan2(−R32, R33),   θ = asin(R31).

The paper prints φ = atan(R32/R33), θ = asin(−R31/R33): those are the parent link's own roll and
pitch, and the gimbal angles that cancel them are their negatives (see docs/model.md). For a 1-DoF
roll gimbal the same φ makes the axis as close to vertical as the gimbal allows (residual tilt
asin(R31)).

Rates follow by differentiating r: with ω, ω̇ the parent link's angular velocity and acceleration in
its own frame, ṙ = r × ω and r̈ = ṙ × ω + r × ω̇, so φ̇, φ̈, θ̇, θ̈ are consistent with the skeleton
motion.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.model.robot import RobotModel

FloatArray = NDArray[np.float64]


def gimbal_angles_from_vertical(
    r: Sequence[float], rd: Sequence[float], rdd: Sequence[float], n_axes: int
) -> tuple[tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """Gimbal angle, rate, acceleration (roll[, pitch]) aligning the thrust with ``r``.

    ``r`` is the unit world +z in the parent link frame; ``rd``, ``rdd`` its first and second time
    derivatives. Returns tuples of length ``n_axes`` [rad], [rad/s], [rad/s²]. Scalar arithmetic
    on purpose: this runs for every rotor in every control cycle, where numpy's per-call overhead
    on 3-vectors would dominate.
    """
    a, ad, add = -r[1], -rd[1], -rdd[1]
    b, bd, bdd = r[2], rd[2], rdd[2]
    den = a * a + b * b
    num = b * ad - a * bd
    phi = math.atan2(a, b)
    phid = num / den
    phidd = ((b * add - a * bdd) * den - num * 2.0 * (a * ad + b * bd)) / (den * den)
    if n_axes == 1:
        return (phi,), (phid,), (phidd,)
    s = min(1.0, max(-1.0, r[0]))
    c = math.sqrt(max(1.0 - s * s, 1e-300))
    thetad = rd[0] / c
    cd = -s * rd[0] / c
    thetadd = (rdd[0] * c - rd[0] * cd) / (c * c)
    return (phi, math.asin(s)), (phid, thetad), (phidd, thetadd)


def _cross(u: Sequence[float], v: Sequence[float]) -> tuple[float, float, float]:
    return (u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0])


class VerticalThrustRule:
    """Eq. (8) for all rotors at once, from a skeleton state already in ``data``."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        # positions of each rotor's joints inside the robot.vectoring_idx ordering
        pos = {int(j): k for k, j in enumerate(robot.vectoring_idx)}
        self._rotors = [
            (r.parent_frame_id, [pos[j] for j in r.vectoring_idx])
            for r in robot.rotors
            if r.vectoring_idx
        ]
        n = robot.vectoring_idx.size
        self._q = [0.0] * n
        self._qd = [0.0] * n
        self._qdd = [0.0] * n

    def targets(self, data: pin.Data) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q, q̇, q̈) of the vectoring joints in ``robot.vectoring_idx`` order.

        ``data`` must hold ``forwardKinematics(q, q̇, q̈)`` of the skeleton motion.
        """
        model = self.robot.model
        local = pin.ReferenceFrame.LOCAL
        q, qd, qdd = self._q, self._qd, self._qdd
        for fid, slots in self._rotors:
            r = pin.updateFramePlacement(model, data, fid).rotation[2].tolist()
            w = pin.getFrameVelocity(model, data, fid, local).angular.tolist()
            wd = pin.getFrameAcceleration(model, data, fid, local).angular.tolist()
            rd = _cross(r, w)
            c1, c2 = _cross(rd, w), _cross(r, wd)
            rdd = (c1[0] + c2[0], c1[1] + c2[1], c1[2] + c2[2])
            a, ad, add = gimbal_angles_from_vertical(r, rd, rdd, len(slots))
            for k, slot in enumerate(slots):
                q[slot], qd[slot], qdd[slot] = a[k], ad[k], add[k]
        return np.array(q), np.array(qd), np.array(qdd)


def thrust_axes_world(robot: RobotModel, data: pin.Data) -> FloatArray:
    """Unit thrust axes (rotor-frame +z) in the world frame, (Nr, 3); needs frame placements."""
    out = np.empty((robot.nr, 3))
    for i, rotor in enumerate(robot.rotors):
        out[i] = pin.updateFramePlacement(robot.model, data, rotor.frame_id).rotation[:, 2]
    return out
