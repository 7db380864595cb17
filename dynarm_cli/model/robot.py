"""The robot: a fixed-base Pinocchio model plus rotor data, in one read-only object.

The robot file's ``urdf`` may be a URDF or a xacro file (``xacro_args``); it is expanded once
(:mod:`dynarm_cli.model.xacro_file`) and its ``locked_joints`` welded (:func:`dynamics_urdf`);
:attr:`RobotModel.urdf_xml` is the text every engine loads.

Vectors over joints use Pinocchio's joint order (``RobotModel.joint_names``); every actuated joint
is a 1-DoF revolute joint, so configuration and velocity indices coincide. Rotors keep the order of the
robot file. Frames: the world frame {W} is the root module's frame (z up, gravity -z); each rotor
frame has its thrust axis along local +z (paper eq. 1).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.errors import RobotModelError
from dynarm_cli.model.robot_spec import JointEntry, RobotSpec, RotorEntry, load_robot_spec
from dynarm_cli.model.urdf_tree import dynamics_urdf
from dynarm_cli.model.xacro_file import RobotDescription, load_robot_description

FloatArray = NDArray[np.float64]
IntArray = NDArray[np.intp]
LimitSet = Literal["peak", "rated"]

#: Gimbal axis sequences the vectoring rule (eq. 8) knows in closed form, as unit axes in the
#: gimbal joint frames: roll about the parent link's x, then pitch about the rolled y.
SUPPORTED_GIMBALS = {("x",), ("x", "y")}
_PRINCIPAL_REVOLUTE = {"JointModelRX": "x", "JointModelRY": "y", "JointModelRZ": "z"}


def _one_line(exc: Exception) -> str:
    return " ".join(str(exc).split())


@dataclass(frozen=True)
class Rotor:
    """One rotor of the robot (paper eq. 1)."""

    name: str
    frame_id: int
    thrust_min: float  # [N]
    thrust_max: float  # [N]
    sigma: float  # signed counter-torque coefficient [m]: torque about +z is sigma * thrust
    vectoring_idx: tuple[int, ...]  # velocity indices of its thrust-vectoring joints, in order
    gimbal_axes: tuple[str, ...]  # "x"/"y" per vectoring joint, in its own joint frame
    parent_frame_id: int  # frame of the link the gimbal is mounted on


class RobotModel:
    """Pinocchio model + rotor data; immutable after construction."""

    def __init__(
        self, spec: RobotSpec, spec_path: Path, description: RobotDescription | None = None
    ) -> None:
        """Build the model of ``spec`` (read from ``spec_path``).

        Args:
            spec: the validated robot file.
            spec_path: its path; ``urdf`` is relative to its directory.
            description: the already expanded robot description file, reused when it is the
                file and xacro arguments of ``spec`` (no second xacro run).
        """
        urdf = (spec_path.parent / spec.urdf).resolve()
        if not urdf.is_file():
            what = "is a directory" if urdf.is_dir() else "file not found"
            raise RobotModelError(f"{spec_path}: urdf: {what}: {urdf}")
        #: The robot description, expanded once (xacro) and shared by every engine.
        same = description is not None and (
            description.path == urdf and dict(description.xacro_args) == dict(spec.xacro_args)
        )
        if description is None or not same:
            description = load_robot_description(urdf, spec.xacro_args)
        self.description: RobotDescription = description
        #: URDF text Pinocchio and DART load: locked joints welded, geometry dropped.
        self.urdf_xml = dynamics_urdf(self.description.urdf_xml, spec.locked_joints, str(urdf))
        try:
            self.model: pin.Model = pin.buildModelFromXML(self.urdf_xml)
        except (RuntimeError, ValueError) as exc:
            raise RobotModelError(f"{urdf}: cannot parse URDF: {_one_line(exc)}") from exc
        self.name = spec.name
        self.spec = spec
        self.spec_path = spec_path
        self.urdf_path = urdf
        m = self.model
        self.joint_names: tuple[str, ...] = tuple(m.names[i] for i in range(1, m.njoints))
        for i in range(1, m.njoints):
            if m.joints[i].nq != 1 or m.joints[i].nv != 1:
                raise RobotModelError(
                    f"{urdf}: joint {m.names[i]} ({m.joints[i].shortname()}) is not a 1-DoF "
                    "revolute joint (allowed: revolute; weld it with locked_joints, or import a "
                    "rotorN/thrustN robot with `dynarm robot import`)"
                )
        self.nq = m.nv
        entries: dict[str, tuple[JointEntry, str]] = {
            j.name: (j, "skeleton") for j in spec.skeleton_joints
        }
        for r in spec.rotors:
            entries.update({j.name: (j, "vectoring") for j in r.vectoring_joints})
        listed, present = set(entries), set(self.joint_names)
        if listed - present:
            missing = ", ".join(sorted(listed - present))
            raise RobotModelError(f"{spec_path}: joints not in {urdf.name}: {missing}")
        if present - listed:
            extra = ", ".join(sorted(present - listed))
            raise RobotModelError(
                f"{spec_path}: URDF joints not listed as skeleton or vectoring joints: {extra}"
            )
        self.index = {n: m.getJointId(n) - 1 for n in self.joint_names}
        self.skeleton_joints = tuple(j.name for j in spec.skeleton_joints)
        self.vectoring_joints = tuple(j.name for r in spec.rotors for j in r.vectoring_joints)
        self.skeleton_idx: IntArray = np.array(
            [self.index[n] for n in self.skeleton_joints], dtype=np.intp
        )
        self.vectoring_idx: IntArray = np.array(
            [self.index[n] for n in self.vectoring_joints], dtype=np.intp
        )
        entry = [entries[n][0] for n in self.joint_names]
        self.torque_rated: FloatArray = np.array([e.rated_torque for e in entry])
        self.torque_peak: FloatArray = np.array([e.peak_torque for e in entry])
        self.velocity_max: FloatArray = np.array([e.velocity for e in entry])
        self.q_lower: FloatArray = np.array(m.lowerPositionLimit, dtype=float)
        self.q_upper: FloatArray = np.array(m.upperPositionLimit, dtype=float)
        self.ee_frame_id = self._frame_id(spec.end_effector_frame, "end_effector_frame")
        moved_by = set(np.flatnonzero(self.support_mask(self.ee_frame_id)).tolist())
        gimbal = moved_by & {self.index[n] for n in self.vectoring_joints}
        if gimbal:
            raise RobotModelError(
                f"{spec_path}: end_effector_frame: frame '{spec.end_effector_frame}' is moved by "
                f"the thrust-vectoring joint {self.joint_names[min(gimbal)]}; the end effector "
                "must sit on the skeleton (the IK runs over the skeleton joints only)"
            )
        self.rotors = tuple(self._rotor(r) for r in spec.rotors)
        self.rotor_names = tuple(r.name for r in spec.rotors)
        self.nr = len(self.rotors)
        self.thrust_min: FloatArray = np.array([r.thrust_min for r in self.rotors])
        self.thrust_max: FloatArray = np.array([r.thrust_max for r in self.rotors])
        self.sigma: FloatArray = np.array([r.sigma for r in self.rotors])
        self.rotor_frame_ids = tuple(r.frame_id for r in self.rotors)
        self.gravity_world: FloatArray = np.array(m.gravity.linear, dtype=float)

    @classmethod
    def from_file(cls, path: Path) -> RobotModel:
        """Load ``robot.yaml`` (and the URDF it names)."""
        return cls(load_robot_spec(path), path.resolve())

    def _frame_id(self, name: str, key: str) -> int:
        if not self.model.existFrame(name):
            raise RobotModelError(f"{self.spec_path}: {key}: frame '{name}' not in the URDF")
        return int(self.model.getFrameId(name))

    def _rotor(self, r: RotorEntry) -> Rotor:
        m = self.model
        fid = self._frame_id(r.frame, f"rotors.{r.name}.frame")
        axes: list[str] = []
        idx: list[int] = []
        for j in r.vectoring_joints:
            jid = m.getJointId(j.name)
            shortname = m.joints[jid].shortname() if jid < m.njoints else ""
            name = _PRINCIPAL_REVOLUTE.get(shortname, "")
            if not name:
                raise RobotModelError(
                    f"{self.spec_path}: rotors.{r.name}: vectoring joint {j.name} must be a "
                    "revolute joint about a principal axis"
                )
            axes.append(name)
            idx.append(jid - 1)
        if tuple(axes) not in SUPPORTED_GIMBALS and axes:
            raise RobotModelError(
                f"{self.spec_path}: rotors.{r.name}: gimbal axes {'-'.join(axes)} not supported "
                "(allowed: x, x-y: roll about the link x, then pitch)"
            )
        # The rotor frame must sit on the last vectoring joint (or on a skeleton link).
        frame_joint = m.frames[fid].parentJoint
        if idx and frame_joint != idx[-1] + 1:
            raise RobotModelError(
                f"{self.spec_path}: rotors.{r.name}: frame {r.frame} is not moved by its last "
                f"vectoring joint {r.vectoring_joints[-1].name}"
            )
        parent_joint = m.parents[idx[0] + 1] if idx else frame_joint
        parent_frame = next(
            i
            for i, f in enumerate(m.frames)
            if f.parentJoint == parent_joint and f.type == pin.FrameType.BODY
        )
        return Rotor(
            name=r.name,
            frame_id=fid,
            thrust_min=r.thrust_min,
            thrust_max=r.thrust_max,
            sigma=r.sigma,
            vectoring_idx=tuple(idx),
            gimbal_axes=tuple(axes),
            parent_frame_id=parent_frame,
        )

    def support_mask(self, frame_id: int) -> FloatArray:
        """(Nq,) 1.0 at the joints that move frame ``frame_id`` (Pinocchio ``supports``), else 0."""
        mask = np.zeros(self.nq)
        for j in self.model.supports[self.model.frames[frame_id].parentJoint]:
            if j > 0:
                mask[j - 1] = 1.0
        return mask

    def torque_limits(self, limit_set: LimitSet) -> tuple[FloatArray, FloatArray]:
        """Joint-torque bounds (lower, upper) [N·m] of the named limit set."""
        mag = self.torque_peak if limit_set == "peak" else self.torque_rated
        return -mag.copy(), mag.copy()

    def neutral(self) -> FloatArray:
        """All joints at zero [rad]."""
        return np.zeros(self.nq)

    def posture(self, angles: dict[str, float], key: str = "planner.initial_posture") -> FloatArray:
        """Configuration from a joint-name → angle mapping [rad]; unnamed joints are 0."""
        q = self.neutral()
        for name, value in angles.items():
            if name not in self.index:
                raise RobotModelError(
                    f"{key}.{name}: unknown joint (allowed: {', '.join(self.joint_names)})"
                )
            q[self.index[name]] = value
        bad = [
            n
            for n in angles
            if not self.q_lower[self.index[n]] <= q[self.index[n]] <= self.q_upper[self.index[n]]
        ]
        if bad:
            n = bad[0]
            i = self.index[n]
            raise RobotModelError(
                f"{key}.{n}: {q[i]} outside the joint limits "
                f"[{self.q_lower[i]:.4g}, {self.q_upper[i]:.4g}] rad"
            )
        return q
