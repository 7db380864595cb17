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

from dynarm_cli.model.dynamics import as_6xn
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.planning.kernels import (
    vertical_thrust_angles,
    vertical_thrust_angles_from_jacobians,
)

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]


class VerticalThrustRule:
    """Eq. (8) for all rotors at once, from a skeleton state already in ``data``."""

    def __init__(self, robot: RobotModel) -> None:
        self.robot = robot
        # positions of each rotor's joints inside the robot.vectoring_idx ordering
        pos = {int(j): k for k, j in enumerate(robot.vectoring_idx)}
        gimbals = [r for r in robot.rotors if r.vectoring_idx]
        self._parent_frames = tuple(r.parent_frame_id for r in gimbals)
        self._slots: IntArray = np.full((len(gimbals), 2), -1, dtype=np.intp)
        for g, rotor in enumerate(gimbals):
            for k, j in enumerate(rotor.vectoring_idx):
                self._slots[g, k] = pos[j]
        model = robot.model
        frames = [model.frames[fid] for fid in self._parent_frames]
        self._parent_joints = tuple(int(f.parentJoint) for f in frames)
        #: Joints moving each parent link, as 0/1 rows.
        self._support: FloatArray = np.array(
            [robot.support_mask(fid) for fid in self._parent_frames]
        ).reshape(len(gimbals), robot.nq)
        #: The parent links' frames coincide with their joints' frames (true for URDF links), so
        #: :meth:`targets_from_jacobians` can read the joints' placements.
        self.from_jacobians = all(f.placement.isIdentity() for f in frames)

    @property
    def slots(self) -> IntArray:
        """(G, 2) per gimbal: the slots of its roll and pitch joint (−1: none) in
        ``robot.vectoring_idx`` order."""
        return self._slots

    def targets(self, data: pin.Data) -> tuple[FloatArray, FloatArray, FloatArray]:
        """(q [rad], q̇ [rad/s], q̈ [rad/s²]) of the vectoring joints in ``robot.vectoring_idx`` order.

        ``data`` must hold ``forwardKinematics(q, q̇, q̈)`` of the skeleton motion. Three Pinocchio
        calls per gimbal (parent-link rotation, angular velocity, angular acceleration), then one
        compiled call for all gimbals.
        """
        model = self.robot.model
        local = pin.ReferenceFrame.LOCAL
        rotations = tuple(
            [pin.updateFramePlacement(model, data, fid).rotation for fid in self._parent_frames]
        )
        motions = []
        for fid in self._parent_frames:
            motions.append(pin.getFrameVelocity(model, data, fid, local).angular)
            motions.append(pin.getFrameAcceleration(model, data, fid, local).angular)
        n = self.robot.vectoring_idx.size
        q, qd, qdd = np.empty(n), np.empty(n), np.empty(n)
        if self._parent_frames:
            vertical_thrust_angles(rotations, tuple(motions), self._slots, q, qd, qdd)
        return q, qd, qdd

    def targets_from_jacobians(
        self, data: pin.Data, qd: FloatArray, qdd: FloatArray
    ) -> tuple[FloatArray, FloatArray, FloatArray]:
        """The same as :meth:`targets`, from ``computeJointJacobiansTimeVariation(q, q̇)`` in ``data``.

        The parent links' angular velocity and acceleration come from Pinocchio's world Jacobian
        and its derivative (``data.J``, ``data.dJ``) and ``qd`` [rad/s], ``qdd`` [rad/s²]: two array
        reads and one placement per gimbal instead of three frame queries. Requires
        :attr:`from_jacobians`.
        """
        n = self.robot.vectoring_idx.size
        q_v, qd_v, qdd_v = np.empty(n), np.empty(n), np.empty(n)
        if self._parent_joints:
            oMi = data.oMi
            rotations = tuple([oMi[j].rotation for j in self._parent_joints])
            vertical_thrust_angles_from_jacobians(
                as_6xn(data.J),
                as_6xn(data.dJ),
                qd,
                qdd,
                rotations,
                self._support,
                self._slots,
                q_v,
                qd_v,
                qdd_v,
            )
        return q_v, qd_v, qdd_v


def thrust_axes_world(robot: RobotModel, data: pin.Data) -> FloatArray:
    """Unit thrust axes (rotor-frame +z) in the world frame, (Nr, 3); needs frame placements."""
    out = np.empty((robot.nr, 3))
    for i, rotor in enumerate(robot.rotors):
        out[i] = pin.updateFramePlacement(robot.model, data, rotor.frame_id).rotation[:, 2]
    return out
