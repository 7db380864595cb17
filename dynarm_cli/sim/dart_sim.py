"""The robot in DART (``dartpy``), built from the same URDF text as the Pinocchio model.

* DART parses :attr:`RobotModel.urdf_xml <dynarm_cli.model.robot.RobotModel.urdf_xml>`: the
  robot file after xacro expansion, with the locked joints (propellers) welded, so both engines
  see the same degrees of freedom.
* The root is welded to the world (``DartLoaderRootJointType.FIXED``; dartpy's default would be a
  floating joint). Gravity is (0, 0, −9.81) m/s², as in the Pinocchio model.
* Joints are mapped to DART degrees of freedom **by name**, never by index; vectors in and out
  of this class use the Pinocchio joint order of :class:`~dynarm_cli.model.robot.RobotModel`.
* Rotor i acts on the body of its rotor frame as an external wrench expressed in that body frame:
  force (0, 0, λ_i) at the frame origin and torque (0, 0, σ_i λ_i) (paper eq. 1).
* ``World.step()`` clears joint forces and external forces, so :meth:`DartArm.apply` must be
  called before every step. DART clips joint forces to the URDF effort limits; position limits are
  not enforced (divergence is detected by the caller).
* Joint damping and Coulomb friction come from the URDF ``<dynamics>`` tags (dartpy reads them).
"""

from __future__ import annotations

from typing import Any

import dartpy as dart
import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.errors import RobotModelError
from dynarm_cli.model.robot import RobotModel

FloatArray = NDArray[np.float64]


def load_skeleton(robot: RobotModel, root: Any) -> Any:
    """DART's skeleton of ``robot`` with root joint type ``root`` (a
    ``dart.utils.DartLoaderRootJointType``), parsed from the text Pinocchio loaded (xacro
    expanded once, locked joints welded), never from the file."""
    loader = dart.utils.DartLoader()
    options = dart.utils.DartLoaderOptions()
    options.mDefaultRootJointType = root
    loader.setOptions(options)
    base = dart.common.Uri.createFromPath(str(robot.urdf_path))
    skel = loader.parseSkeletonString(robot.urdf_xml, base)
    if skel is None:
        raise RobotModelError(f"{robot.urdf_path}: DART could not parse the URDF")
    return skel


def make_world(robot: RobotModel, skel: Any, step_hz: float) -> Any:
    """A DART world holding ``skel`` under the robot's gravity, stepping at ``step_hz`` [Hz]."""
    world = dart.simulation.World()
    world.setGravity(np.array(robot.gravity_world, dtype=float))
    world.setTimeStep(1.0 / step_hz)
    world.addSkeleton(skel)
    return world


def rotor_bodies(robot: RobotModel, skel: Any) -> list[Any]:
    """DART's body node of each rotor's frame, in rotor order.

    A link frame (BODY) is the frame of DART's body node of that name, wherever the link sits on
    its Pinocchio joint (a welded propeller link is offset from it).
    """
    model = robot.model
    bodies: list[Any] = []
    for rotor in robot.rotors:
        frame = model.frames[rotor.frame_id]
        body = skel.getBodyNode(frame.name)
        if body is None or frame.type != pin.FrameType.BODY:
            raise RobotModelError(
                f"{robot.urdf_path}: rotor frame {frame.name} must be a URDF link in DART"
            )
        bodies.append(body)
    return bodies


def scale_inertia(skel: Any, mass_scale: float, inertia_scale: float) -> None:
    """Scale every body's mass and rotational inertia (the simulated robot's model mismatch)."""
    for i in range(skel.getNumBodyNodes()):
        body = skel.getBodyNode(i)
        inertia = body.getInertia()
        inertia.setMass(inertia.getMass() * mass_scale)
        inertia.setMoment(inertia.getMoment() * inertia_scale)
        body.setInertia(inertia)


class DartArm:
    """A DART world holding one fixed-base robot; state and commands in Pinocchio order."""

    def __init__(
        self,
        robot: RobotModel,
        step_hz: float,
        mass_scale: float = 1.0,
        inertia_scale: float = 1.0,
    ) -> None:
        skel = load_skeleton(robot, dart.utils.DartLoaderRootJointType.FIXED)
        self.robot = robot
        self.skeleton = skel
        self.world = make_world(robot, skel, step_hz)
        self.dt = 1.0 / step_hz
        try:
            self._dof = np.array(
                [skel.getDof(name).getIndexInSkeleton() for name in robot.joint_names],
                dtype=np.intp,
            )
        except AttributeError as exc:  # getDof returned None
            raise RobotModelError(f"{robot.urdf_path}: DART and Pinocchio joints differ") from exc
        if skel.getNumDofs() != robot.nq:
            raise RobotModelError(f"{robot.urdf_path}: DART has {skel.getNumDofs()} DoFs")
        #: DART's DoF order equals Pinocchio's (both follow the URDF tree): no reindexing.
        self._same_order = bool(np.array_equal(self._dof, np.arange(robot.nq)))
        self._rotor_bodies = rotor_bodies(robot, skel)
        self._sigma = [float(v) for v in robot.sigma]  # plain floats: read once per rotor per step
        if mass_scale != 1.0 or inertia_scale != 1.0:
            scale_inertia(skel, mass_scale, inertia_scale)
        self._forces = np.zeros(robot.nq)
        self._zero3 = np.zeros(3)
        self._f = np.zeros(3)
        self._m = np.zeros(3)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return float(self.world.getTime())

    def set_state(self, q: FloatArray, qd: FloatArray) -> None:
        """Joint positions [rad] and velocities [rad/s], Pinocchio order."""
        pos = np.zeros(self.robot.nq)
        vel = np.zeros(self.robot.nq)
        pos[self._dof] = q
        vel[self._dof] = qd
        self.skeleton.setPositions(pos)
        self.skeleton.setVelocities(vel)

    def state(self) -> tuple[FloatArray, FloatArray]:
        """(q [rad], q̇ [rad/s]) in Pinocchio order."""
        pos = np.asarray(self.skeleton.getPositions())
        vel = np.asarray(self.skeleton.getVelocities())
        if self._same_order:
            return pos, vel
        return pos[self._dof], vel[self._dof]

    def apply(self, tau: FloatArray, thrust: FloatArray) -> None:
        """Joint torques [N·m] and rotor thrusts [N] for the next step (cleared by the step)."""
        if self._same_order:
            self.skeleton.setForces(tau)
        else:
            self._forces[self._dof] = tau
            self.skeleton.setForces(self._forces)
        f, m, zero = self._f, self._m, self._zero3
        for i, body in enumerate(self._rotor_bodies):
            lam = float(thrust[i])
            f[2] = lam
            m[2] = self._sigma[i] * lam
            body.setExtForce(f, zero, True, True)
            body.setExtTorque(m, True)

    def step(self) -> None:
        """Advance one physics step."""
        self.world.step()

    # -- quantities for engine cross-checks ------------------------------------------------------

    def mass_matrix(self) -> FloatArray:
        """M(q) [kg·m²] in Pinocchio order."""
        M = np.asarray(self.skeleton.getMassMatrix())
        return M[np.ix_(self._dof, self._dof)]

    def bias_forces(self) -> FloatArray:
        """C(q, q̇) q̇ + g(q) [N·m] in Pinocchio order."""
        return np.asarray(self.skeleton.getCoriolisAndGravityForces())[self._dof]

    def external_generalized_forces(self) -> FloatArray:
        """Generalised force of the external (rotor) wrenches set by :meth:`apply` [N·m]."""
        return np.asarray(self.skeleton.getExternalForces())[self._dof]
