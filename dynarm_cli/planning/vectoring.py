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

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.model.robot import RobotModel

FloatArray = NDArray[np.float64]


def gimbal_angles_from_vertical(
    r: FloatArray, rd: FloatArray, rdd: FloatArray, n_axes: int
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Gimbal angle, rate, acceleration (roll[, pitch]) aligning the thrust with ``r``.

    ``r`` is the unit world +z in the parent link frame; ``rd``, ``rdd`` its first and second time
    derivatives. Returns arrays of length ``n_axes`` [rad], [rad/s], [rad/s²].
    """
    a, ad, add = -r[1], -rd[1], -rdd[1]
    b, bd, bdd = r[2], rd[2], rdd[2]
    den = a * a + b * b
    num = b * ad - a * bd
    phi = np.arctan2(a, b)
    phid = num / den
    phidd = ((b * add - a * bdd) * den - num * 2.0 * (a * ad + b * bd)) / (den * den)
    if n_axes == 1:
        return np.array([phi]), np.array([phid]), np.array([phidd])
    s = float(np.clip(r[0], -1.0, 1.0))
    c = np.sqrt(max(1.0 - s * s, 1e-300))
    theta = np.arcsin(s)
    thetad = rd[0] / c
    cd = -s * rd[0] / c
    thetadd = (rdd[0] * c - rd[0] * cd) / (c * c)
    return (
        np.array([phi, theta]),
        np.array([phid, thetad]),
        np.array([phidd, thetadd]),
    )


class VerticalThrustRule:
    """Eq. (8) for all rotors at once, from a skeleton state already in ``data``."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        self._ez = np.array([0.0, 0.0, 1.0])
        # positions of each rotor's joints inside the robot.vectoring_idx ordering
        pos = {int(j): k for k, j in enumerate(robot.vectoring_idx)}
        self._slots = [
            np.array([pos[j] for j in r.vectoring_idx], dtype=np.intp) for r in robot.rotors
        ]

    def targets(self, data: pin.Data) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q, q̇, q̈) of the vectoring joints in ``robot.vectoring_idx`` order.

        ``data`` must hold ``forwardKinematics(q, q̇, q̈)`` of the skeleton motion.
        """
        robot = self.robot
        n = robot.vectoring_idx.size
        q, qd, qdd = np.zeros(n), np.zeros(n), np.zeros(n)
        model = robot.model
        local = pin.ReferenceFrame.LOCAL
        for rotor, slots in zip(robot.rotors, self._slots, strict=True):
            if not rotor.vectoring_idx:
                continue
            fid = rotor.parent_frame_id
            R = pin.updateFramePlacement(model, data, fid).rotation
            w = pin.getFrameVelocity(model, data, fid, local).angular
            wd = pin.getFrameAcceleration(model, data, fid, local).angular
            r = R.T @ self._ez
            rd = np.cross(r, w)
            rdd = np.cross(rd, w) + np.cross(r, wd)
            a, ad, add = gimbal_angles_from_vertical(r, rd, rdd, len(rotor.vectoring_idx))
            q[slots], qd[slots], qdd[slots] = a, ad, add
        return q, qd, qdd


def thrust_axes_world(robot: RobotModel, data: pin.Data) -> FloatArray:
    """Unit thrust axes (rotor-frame +z) in the world frame, (Nr, 3); needs frame placements."""
    out = np.empty((robot.nr, 3))
    for i, rotor in enumerate(robot.rotors):
        out[i] = pin.updateFramePlacement(robot.model, data, rotor.frame_id).rotation[:, 2]
    return out
