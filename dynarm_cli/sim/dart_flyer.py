"""The robot in DART with a free root (``base: floating``); state and forces in Pinocchio's
free-flyer coordinates.

DART's ``FreeJoint`` and Pinocchio's free-flyer use different coordinates (measured with dartpy
6.20, tested in ``tests/test_dart_flyer.py``):

========== ===================================================== =====================================
            DART FreeJoint                                         Pinocchio free-flyer
========== ===================================================== =====================================
position    [rotation vector log(R_WB) (3); p_W (3)]               [p_W (3); quaternion x, y, z, w (4)]
velocity    [ω_W (3); ṗ_W (3)], both in the **world** frame          [v_B = R_WBᵀ ṗ_W; ω_B = R_WBᵀ ω_W]
========== ===================================================== =====================================

So ``v_D = T v_P`` with ``T = [[0, R_WB], [R_WB, 0]]`` on the base block (identity on the
joints), and by power balance (τ_D · v_D = τ_P · v_P) generalised forces map as ``τ_P = Tᵀ τ_D``.
The dynamics M_D v̇_D + h_D = τ_D become, with v̇_D = T v̇_P + Ṫ v_P,

    M_P = Tᵀ M_D T,    h_P = Tᵀ (h_D + M_D Ṫ v_P),    Ṫ v_P = [0; R_WB (ω_B × v_B)].

Rotor wrenches: a world-frame thrust vector f_i [N] acts at the origin of the rotor body with the
counter-torque σ_i f_i [N·m] (``apply_vectors``); :meth:`DartFlyer.apply` puts thrust λ_i along
the body's actual +z, as :class:`~dynarm_cli.sim.dart_sim.DartArm` does. ``World.step()`` clears
them: apply before every step.

Per step, in the flight loop: :meth:`DartFlyer.state` is two dartpy reads and one compiled call
(:mod:`dynarm_cli.sim.flyer_kernels`: the numbers of the numpy/Pinocchio formula it replaced, bit
for bit where numpy's BLAS fuses multiply-adds, ≤ 1e-15 relative elsewhere);
:meth:`DartFlyer.apply` is one compiled fill of its buffers, then dartpy's ``setForces`` and, per
rotor, ``setExtForce`` and ``setExtTorque`` (bound once): the rotor wrenches stay DART-side body
forces, independent of Pinocchio.
"""

from __future__ import annotations

import math

import dartpy as dart
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.errors import RobotModelError
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.sim.dart_sim import load_skeleton, make_world, rotor_bodies, scale_inertia
from dynarm_cli.sim.flyer_kernels import fill_commands, free_flyer_state

FloatArray = NDArray[np.float64]


def base_velocity_map(R_wb: FloatArray) -> FloatArray:
    """T (6×6) with [ω_W; ṗ_W] (DART) = T [v_B; ω_B] (Pinocchio), R_WB the base orientation."""
    T = np.zeros((6, 6))
    T[:3, 3:] = R_wb
    T[3:, :3] = R_wb
    return T


def pinocchio_to_dart_base(q_base: FloatArray, v_base: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Free-flyer (q [p; quat xyzw] (7,), v [v_B; ω_B] (6,)) → DART FreeJoint (positions, velocities)."""
    quat = pin.Quaternion(np.asarray(q_base[3:7], dtype=float))
    quat.normalize()
    R = np.array(quat.toRotationMatrix())
    pos = np.concatenate([pin.log3(R), q_base[:3]])
    return pos, base_velocity_map(R) @ np.asarray(v_base, dtype=float)


def quaternion_of_rotation_vector(rx: float, ry: float, rz: float) -> tuple[float, ...]:
    """Unit quaternion (x, y, z, w), w ≥ 0, of the rotation exp([rx, ry, rz]) [rad]."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    half = 0.5 * angle
    # sin(θ/2)/θ, by its series near 0 (error < 1e-17 below 1e-4 rad)
    s = math.sin(half) / angle if angle > 1e-4 else 0.5 - angle * angle / 48.0
    return (s * rx, s * ry, s * rz, math.cos(half))


def dart_to_pinocchio_base(pos: FloatArray, vel: FloatArray) -> tuple[FloatArray, FloatArray]:
    """DART FreeJoint (positions (6,), velocities (6,)) → free-flyer (q (7,), v (6,))."""
    R = np.array(pin.exp3(np.asarray(pos[:3], dtype=float)))
    quat = pin.Quaternion(R).coeffs()  # x, y, z, w
    q = np.concatenate([pos[3:6], quat])
    return q, base_velocity_map(R).T @ np.asarray(vel, dtype=float)


class DartFlyer:
    """A DART world holding one free-flying robot; vectors in Pinocchio free-flyer order."""

    def __init__(
        self,
        robot: RobotModel,
        step_hz: float,
        mass_scale: float = 1.0,
        inertia_scale: float = 1.0,
    ) -> None:
        skel = load_skeleton(robot, dart.utils.DartLoaderRootJointType.FLOATING)
        if not isinstance(skel.getRootJoint(), dart.dynamics.FreeJoint):
            raise RobotModelError(f"{robot.urdf_path}: DART's root joint is not a FreeJoint")
        self.robot = robot
        self.skeleton = skel
        self.world = make_world(robot, skel, step_hz)
        self.dt = 1.0 / step_hz
        self.n = robot.nq
        self.nv = 6 + robot.nq
        if skel.getNumDofs() != self.nv:
            raise RobotModelError(f"{robot.urdf_path}: DART has {skel.getNumDofs()} DoFs")
        root = skel.getRootJoint()
        if [root.getIndexInSkeleton(i) for i in range(6)] != list(range(6)):
            raise RobotModelError(f"{robot.urdf_path}: DART's free root DoFs are not first")
        try:
            joint_dofs = [skel.getDof(name).getIndexInSkeleton() for name in robot.joint_names]
        except AttributeError as exc:  # getDof returned None
            raise RobotModelError(f"{robot.urdf_path}: DART and Pinocchio joints differ") from exc
        self._joint_dof = np.array(joint_dofs, dtype=np.intp)
        #: Pinocchio velocity index k ↔ DART DoF ``_dof[k]`` (base block: the map T).
        self._dof = np.concatenate([np.arange(6), self._joint_dof])
        self._root_body = skel.getBodyNode(0)
        self._rotor_bodies = rotor_bodies(robot, skel)
        self._sigma = [float(v) for v in robot.sigma]
        if mass_scale != 1.0 or inertia_scale != 1.0:
            scale_inertia(skel, mass_scale, inertia_scale)
        self._zero3 = np.zeros(3)
        self._forces = np.zeros(self.nv)  # generalised forces in DART order
        # apply's rotor wrenches in the rotor body frames, one row per rotor (only z is set)
        nr = len(self._rotor_bodies)
        self._sigma_per_rotor = np.array(self._sigma, dtype=float).reshape(nr)
        self._force_local = np.zeros((nr, 3))
        self._torque_local = np.zeros((nr, 3))
        #: per rotor: (its setExtForce, its setExtTorque, its force row, its torque row), bound once
        self._rotor_setters = [
            (body.setExtForce, body.setExtTorque, self._force_local[i], self._torque_local[i])
            for i, body in enumerate(self._rotor_bodies)
        ]
        self._servo_dofs: list[dart.dynamics.DegreeOfFreedom] | None = None
        self._servo_gains: tuple[list[float], list[float]] | None = None

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.world.getTime())

    def _rotation_world_base(self) -> FloatArray:
        return np.array(self._root_body.getWorldTransform().rotation())

    def _velocity_map(self) -> FloatArray:
        """The full velocity map v_D = T v_P (nv×nv, in Pinocchio order on both sides)."""
        T = np.eye(self.nv)
        T[:6, :6] = base_velocity_map(self._rotation_world_base())
        return T

    def set_state(self, q: FloatArray, v: FloatArray) -> None:
        """Free-flyer configuration (7 + n) and velocity (6 + n), Pinocchio order."""
        pos_b, vel_b = pinocchio_to_dart_base(q[:7], v[:6])
        pos = np.empty(self.nv)
        vel = np.empty(self.nv)
        pos[:6], vel[:6] = pos_b, vel_b
        pos[self._joint_dof] = q[7:]
        vel[self._joint_dof] = v[6:]
        self.skeleton.setPositions(pos)
        self.skeleton.setVelocities(vel)

    def state(self) -> tuple[FloatArray, FloatArray]:
        """(q (7 + n), v (6 + n)), fresh arrays, in Pinocchio free-flyer coordinates
        (:func:`dart_to_pinocchio_base` written out and compiled,
        :func:`~dynarm_cli.sim.flyer_kernels.free_flyer_state`: R_WB = exp(r), the quaternion of r
        with w ≥ 0, v_B = R_WBᵀ ṗ_W, ω_B = R_WBᵀ ω_W)."""
        skel = self.skeleton
        q, v = np.empty(7 + self.n), np.empty(self.nv)
        free_flyer_state(skel.getPositions(), skel.getVelocities(), self._joint_dof, q, v)
        return q, v

    def _joint_forces(self, tau: FloatArray) -> None:
        forces = self._forces  # preallocated; the base entries stay 0
        forces[self._joint_dof] = tau
        self.skeleton.setForces(forces)

    def apply(self, tau: FloatArray, thrust: FloatArray) -> None:
        """Joint torques (n,) [N·m] and thrusts (Nr,) [N] along each rotor's actual +z, with the
        counter-torque σ_i λ_i [N·m] about it (body-frame wrenches on DART's rotor bodies)."""
        fill_commands(
            tau, thrust, self._joint_dof, self._sigma_per_rotor,
            self._forces, self._force_local, self._torque_local,
        )  # fmt: skip
        self.skeleton.setForces(self._forces)
        zero = self._zero3
        for set_force, set_torque, f, m in self._rotor_setters:
            set_force(f, zero, True, True)
            set_torque(m, True)

    def set_joint_servos(self, kp: FloatArray, kd: FloatArray, q_ref: FloatArray) -> None:
        """Position servos in the joints: DART's joint spring (stiffness ``kp`` [N·m/rad], rest
        angle ``q_ref`` [rad]) and damper (``kd`` [N·m·s/rad]), integrated implicitly by DART —
        a servo's own high-rate PD, stable whatever the inertia it drives. Zero gains remove it.
        The gains are set again only when they change (a cycle usually moves the rest angles only).
        """
        dofs = self._servo_dofs
        if dofs is None:
            dofs = self._servo_dofs = [self.skeleton.getDof(int(i)) for i in self._joint_dof]
        gains = (np.asarray(kp, dtype=float).tolist(), np.asarray(kd, dtype=float).tolist())
        if gains != self._servo_gains:  # element by element ==, as np.array_equal
            for dof, kp_k, kd_k in zip(dofs, gains[0], gains[1], strict=True):
                dof.setSpringStiffness(kp_k)
                dof.setDampingCoefficient(kd_k)
            self._servo_gains = gains
        for dof, q_k in zip(dofs, np.asarray(q_ref, dtype=float).tolist(), strict=True):
            dof.setRestPosition(q_k)

    def apply_vectors(self, tau: FloatArray, thrust_world: FloatArray) -> None:
        """Joint torques (n,) [N·m] and world-frame thrust vectors (Nr, 3) [N] at the rotor
        origins, each with the counter-torque σ_i f_i."""
        self._joint_forces(tau)
        for i, body in enumerate(self._rotor_bodies):
            f = np.asarray(thrust_world[i], dtype=float)
            body.setExtForce(f, self._zero3, False, True)
            body.setExtTorque(self._sigma[i] * f, False)

    def step(self) -> None:
        """Advance one physics step."""
        self.world.step()

    # -- quantities for engine cross-checks (Pinocchio coordinates) -------------------------------

    def mass_matrix(self) -> FloatArray:
        """M (nv×nv) in free-flyer coordinates: Tᵀ M_D T."""
        M_d = np.asarray(self.skeleton.getMassMatrix())[np.ix_(self._dof, self._dof)]
        T = self._velocity_map()
        return T.T @ M_d @ T

    def bias_forces(self) -> FloatArray:
        """h = C v + g (nv,) in free-flyer coordinates: Tᵀ (h_D + M_D Ṫ v_P)."""
        h_d = np.asarray(self.skeleton.getCoriolisAndGravityForces())[self._dof]
        M_d = np.asarray(self.skeleton.getMassMatrix())[np.ix_(self._dof, self._dof)]
        _, v = self.state()
        R = self._rotation_world_base()
        Tdot_v = np.zeros(self.nv)
        Tdot_v[3:6] = R @ np.cross(v[3:6], v[:3])
        return self._velocity_map().T @ (h_d + M_d @ Tdot_v)

    def external_generalized_forces(self) -> FloatArray:
        """Generalised force of the rotor wrenches set by ``apply*`` (nv,): Tᵀ τ_D."""
        tau_d = np.asarray(self.skeleton.getExternalForces())[self._dof]
        return self._velocity_map().T @ tau_d
