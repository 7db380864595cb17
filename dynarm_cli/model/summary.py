"""What a robot is, in numbers: joints, rotors, limits, mass and thrust-to-weight ratio.

``dynarm robots`` prints these for the built-in robots (and any robot file named). Mass comes from
the URDF through Pinocchio (:func:`pinocchio.computeTotalMass`): the mass of every link moved by a
joint. The fixed root link (attached to the world, so it never has to be carried by thrust) is
given apart as ``fixed_base_mass``. The thrust-to-weight ratio is Σ thrust_max / (m · g) with m the
moving mass and g the magnitude of the model's gravity. A robot whose file says ``base: floating``
carries its root link too: its moving mass is the total mass and ``fixed_base_mass`` is 0.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin

from dynarm_cli.model.robot import RobotModel

__all__ = ["UNITS", "JointSummary", "RobotSummary", "RotorSummary", "summarize_robot"]

#: Units of the numbers in :meth:`RobotSummary.to_json`, by key.
UNITS: dict[str, str] = {
    "rated_torque": "N·m",
    "peak_torque": "N·m",
    "velocity": "rad/s",
    "position_min": "rad",
    "position_max": "rad",
    "thrust_min": "N",
    "thrust_max": "N",
    "sigma": "m",
    "moving_mass": "kg",
    "fixed_base_mass": "kg",
    "gravity": "m/s^2",
    "thrust_max_total": "N",
    "thrust_to_weight": "1",
}


@dataclass(frozen=True)
class JointSummary:
    """One actuated joint and its limits."""

    name: str
    kind: Literal["skeleton", "vectoring"]
    rotor: str | None  #: the rotor a vectoring joint tilts; ``None`` for a skeleton joint
    rated_torque: float  #: [N·m]
    peak_torque: float  #: [N·m]
    velocity: float  #: velocity limit [rad/s]
    position_min: float  #: lower position limit from the URDF [rad]
    position_max: float  #: upper position limit from the URDF [rad]


@dataclass(frozen=True)
class RotorSummary:
    """One rotor: thrust along its frame's +z, counter-torque σλ about it."""

    name: str
    frame: str
    thrust_min: float  #: [N]
    thrust_max: float  #: [N]
    sigma: float  #: signed counter-torque coefficient [m]
    vectoring_joints: tuple[str, ...]


@dataclass(frozen=True)
class RobotSummary:
    """A robot's joints, rotors, limits, mass and thrust-to-weight ratio."""

    name: str
    robot_file: str  #: the robot.yaml it was read from
    urdf: str
    end_effector_frame: str
    joints: tuple[JointSummary, ...]  #: skeleton joints first, then the rotors' vectoring joints
    rotors: tuple[RotorSummary, ...]
    moving_mass: float  #: mass of the links moved by the joints [kg]
    fixed_base_mass: float  #: mass of the fixed root link [kg]
    gravity: float  #: |g| of the model [m/s²]
    thrust_max_total: float  #: Σ thrust_max over the rotors [N]
    thrust_to_weight: float | None  #: Σ thrust_max / (moving_mass · gravity); None if massless

    @property
    def skeleton_joints(self) -> tuple[str, ...]:
        """Names of the skeleton joints, in the robot file's order."""
        return tuple(j.name for j in self.joints if j.kind == "skeleton")

    @property
    def vectoring_joints(self) -> tuple[str, ...]:
        """Names of the thrust-vectoring joints, rotor by rotor."""
        return tuple(j.name for j in self.joints if j.kind == "vectoring")

    def to_json(self) -> dict[str, Any]:
        """Plain JSON types; units in :data:`UNITS`."""
        data = asdict(self)
        data["skeleton_joints"] = list(self.skeleton_joints)
        data["vectoring_joints"] = list(self.vectoring_joints)
        return data


def summarize_robot(robot: RobotModel) -> RobotSummary:
    """The summary of a loaded robot (limits from its robot file, mass from its URDF)."""
    spec = robot.spec
    joints: list[JointSummary] = []

    def add(entry: Any, kind: Literal["skeleton", "vectoring"], rotor: str | None) -> None:
        i = robot.index[entry.name]
        joints.append(
            JointSummary(
                name=entry.name,
                kind=kind,
                rotor=rotor,
                rated_torque=float(entry.rated_torque),
                peak_torque=float(entry.peak_torque),
                velocity=float(entry.velocity),
                position_min=float(robot.q_lower[i]),
                position_max=float(robot.q_upper[i]),
            )
        )

    for entry in spec.skeleton_joints:
        add(entry, "skeleton", None)
    for r in spec.rotors:
        for entry in r.vectoring_joints:
            add(entry, "vectoring", r.name)
    rotors = tuple(
        RotorSummary(
            name=r.name,
            frame=r.frame,
            thrust_min=float(r.thrust_min),
            thrust_max=float(r.thrust_max),
            sigma=float(r.sigma),
            vectoring_joints=tuple(j.name for j in r.vectoring_joints),
        )
        for r in spec.rotors
    )
    moving_mass = float(pin.computeTotalMass(robot.model))
    root_mass = float(robot.model.inertias[0].mass)
    if spec.base == "floating":  # the free-flying root is carried by the thrust too
        moving_mass, root_mass = moving_mass + root_mass, 0.0
    gravity = float(np.linalg.norm(robot.gravity_world))
    thrust_total = float(sum(r.thrust_max for r in rotors))
    weight = moving_mass * gravity
    return RobotSummary(
        name=robot.name,
        robot_file=str(robot.spec_path),
        urdf=str(robot.urdf_path),
        end_effector_frame=spec.end_effector_frame,
        joints=tuple(joints),
        rotors=rotors,
        moving_mass=moving_mass,
        fixed_base_mass=root_mass,
        gravity=gravity,
        thrust_max_total=thrust_total,
        thrust_to_weight=thrust_total / weight if weight > 0 else None,
    )
