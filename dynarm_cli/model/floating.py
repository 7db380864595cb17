"""The robot with a fixed or a floating (free-flyer) base, and its rotor wrench maps.

``base: floating`` builds the Pinocchio model of the same URDF text with a free-flyer root joint
(``pin.JointModelFreeFlyer``): ``nq = 7 + n``, ``nv = 6 + n``.

Coordinates (Pinocchio's free-flyer convention):

* ``q = [p_W (3) [m]; quat_xyzw (4); q_joints (n) [rad]]``: base position in the world frame and
  base orientation (unit quaternion x, y, z, w; R_WB maps base-frame vectors to the world);
* ``v = [v_B (3) [m/s]; ω_B (3) [rad/s]; q̇_joints (n)]``: linear velocity of the base origin and
  angular velocity, both expressed in the **base** frame (v_B = R_WBᵀ ṗ_W);
* the six base rows of M q̈ + h = Sᵀτ + B f are a wrench on the base in the base frame
  [force (3) [N]; moment about the base origin (3) [N·m]]; they carry no joint torque.

``base: fixed`` is the plain model of :class:`~dynarm_cli.model.robot.RobotModel` (no base rows).

Rotor wrench maps (the paper's eq. 1 generalised to a 3-D thrust vector):

* **vector** — rotor i exerts a thrust vector f_i [N] in the world frame at its rotor-frame origin,
  with the counter-torque σ_i f_i [N·m] along it: the world-frame wrench [f_i; σ_i f_i], linear in
  f_i. Its generalised force is ``B_i f_i``, ``B_i = (J_i[:3] + σ_i J_i[3:])ᵀ R_WRᵀ`` (nv×3) with
  J_i the 6×nv rotor-frame Jacobian in that frame (``LOCAL``, rows [v; ω]) and R_WR the rotor
  frame's orientation. ``thrust_map_vector`` stacks them, (nv, 3 Nr).
* **axis** — thrust λ_i along the rotor's actual +z (the paper's fixed direction, vectored by the
  gimbal angles in q): column ``J_i[2] + σ_i J_i[5]`` (nv, Nr), exactly the fixed-base
  :func:`~dynarm_cli.model.dynamics.thrust_map` computation; ``B_vector_i · z_i = B_axis_i``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.errors import RobotModelError
from dynarm_cli.model.flight_kernels import flight_terms
from dynarm_cli.model.kernels import thrust_map_from_jacobians
from dynarm_cli.model.robot import RobotModel

FloatArray = NDArray[np.float64]
BaseType = Literal["fixed", "floating"]
BASE_TYPES: tuple[BaseType, ...] = ("fixed", "floating")
#: Number of base velocity coordinates per base type.
BASE_DOFS = {"fixed": 0, "floating": 6}
_AXES = {"x": np.array([1.0, 0.0, 0.0]), "y": np.array([0.0, 1.0, 0.0])}
_E_Z = np.array([0.0, 0.0, 1.0])


@dataclass(frozen=True)
class FlightRotor:
    """A rotor as the flight ID sees it (frames of :attr:`FlightModel.model`).

    Attributes:
        name: rotor name (robot-file order).
        frame_id: rotor frame (thrust along its +z).
        parent_frame_id: link the gimbal is mounted on.
        sigma: signed counter-torque coefficient [m].
        thrust_min: lower thrust bound [N]; thrust_max: upper bound [N].
        gimbal_dofs: number of thrust-vectoring joints (0, 1 or 2).
        gimbal_range: half-angle [rad] of the cone of thrust directions the gimbal reaches around
            its nominal axis: the smallest |limit| of its joints, at most π/2 (0 without gimbal).
            For roll-then-pitch with |φ|, |θ| ≤ α every direction within α of the axis is
            reachable (|θ| = asin|d_x| ≤ γ, tan|φ| = |d_y|/d_z ≤ tan γ), so the cone is inscribed
            in the gimbal's reach.
        nominal_axis_parent: rotor +z at zero gimbal angles, in the parent link frame (unit).
        roll_axis_parent: the first gimbal joint's axis in the parent link frame (unit; zero when
            there is no gimbal). A 1-DoF gimbal keeps the thrust perpendicular to it.
    """

    name: str
    frame_id: int
    parent_frame_id: int
    sigma: float
    thrust_min: float
    thrust_max: float
    gimbal_dofs: int
    gimbal_range: float
    nominal_axis_parent: FloatArray
    roll_axis_parent: FloatArray


@dataclass(slots=True)
class FlightTerms:
    """Dynamics and rotor quantities at one state (q, v); treat as read-only.

    Not ``frozen``, as :class:`~dynarm_cli.control.flight_types.FlightIDResult`: built every
    control cycle, and a frozen ``__init__`` costs ~2 µs more for these 11 fields.

    Attributes:
        mass_matrix: M(q) (nv, nv) [kg, kg·m, kg·m²].
        bias: h(q, v) = C(q, v) v + g(q) (nv,) [N, N·m].
        thrust_map_vector: B(q) for world-frame thrust vectors (nv, 3 Nr) [m or 1].
        thrust_map_axis: B(q) for thrust along each rotor's actual +z (nv, Nr).
        rotor_axis_world: each rotor's +z in the world frame (Nr, 3).
        nominal_axis_world: each rotor's axis at zero gimbal angles, world frame (Nr, 3).
        roll_axis_world: each first gimbal axis in the world frame (Nr, 3) (zero: no gimbal).
        rotor_pos_world: rotor-frame origins in the world frame (Nr, 3) [m].
        ee_pos_world: end-effector position (3,) [m].
        ee_jacobian_world: linear Jacobian of the end-effector point, world axes (3, nv).
        ee_drift_world: J̇ v, the end-effector acceleration at q̈ = 0 (3,) [m/s²].
    """

    mass_matrix: FloatArray
    bias: FloatArray
    thrust_map_vector: FloatArray
    thrust_map_axis: FloatArray
    rotor_axis_world: FloatArray
    nominal_axis_world: FloatArray
    roll_axis_world: FloatArray
    rotor_pos_world: FloatArray
    ee_pos_world: FloatArray
    ee_jacobian_world: FloatArray
    ee_drift_world: FloatArray


class FlightModel:
    """Pinocchio model of ``robot`` with a fixed or free-flyer base; read-only after construction.

    Joint k of ``robot`` (Pinocchio joint order) has configuration index ``nq_base + k`` and
    velocity index ``n_base + k`` (``nq_base`` = 7 or 0, ``n_base`` = 6 or 0).
    """

    def __init__(self, robot: RobotModel, base: BaseType = "floating") -> None:
        if base not in BASE_TYPES:
            raise RobotModelError(f"base: {base!r} (allowed: {', '.join(BASE_TYPES)})")
        self.robot = robot
        self.base: BaseType = base
        if base == "floating":
            self.model: pin.Model = pin.buildModelFromXML(robot.urdf_xml, pin.JointModelFreeFlyer())
        else:
            self.model = robot.model
        self.data: pin.Data = self.model.createData()
        self.n_base = BASE_DOFS[base]
        self.nq_base = 7 if base == "floating" else 0
        self.nq_config = self.model.nq
        self.nv = self.model.nv
        self.n_joints = robot.nq
        names = tuple(
            self.model.names[i] for i in range(1 + (base == "floating"), self.model.njoints)
        )
        if names != robot.joint_names or self.nv != self.n_base + self.n_joints:
            raise RobotModelError(f"{robot.urdf_path}: floating model joints differ from the robot")
        #: Total mass [kg].
        self.mass = float(sum(inertia.mass for inertia in self.model.inertias))
        self.gravity_world: FloatArray = np.array(self.model.gravity.linear, dtype=float)
        self.ee_frame_id = int(self.model.getFrameId(robot.model.frames[robot.ee_frame_id].name))
        self.rotors = tuple(self._rotor(i) for i in range(robot.nr))
        self.nr = robot.nr
        self.sigma: FloatArray = robot.sigma.copy()
        self._rotor_frames = tuple(r.frame_id for r in self.rotors)
        self._nominal_parent = np.array([r.nominal_axis_parent for r in self.rotors]).reshape(-1, 3)
        self._roll_parent = np.array([r.roll_axis_parent for r in self.rotors]).reshape(-1, 3)
        self._kernel_args = self._views()

    def __getstate__(self) -> dict[str, Any]:
        """Copies and pickles without the views: they would become arrays of their own, no
        longer written by the copy's Pinocchio data (stale terms)."""
        state = self.__dict__.copy()
        del state["_kernel_args"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._kernel_args = self._views()  # into this object's own data

    def _views(self) -> tuple[Any, ...]:
        """The arguments of :func:`~dynarm_cli.model.flight_kernels.flight_terms`, built once:
        views into ``self.data`` (M, h, J, the joint placements, the end-effector joint's velocity
        and ``a_gf``; Pinocchio writes them in place at every pass, so reading a view costs
        nothing, while fetching a placement from ``data`` costs ~0.6 µs each) and the constant
        frame placements and supports. Frames: the rotors, their parent links, the end effector."""
        model, data = self.model, self.data
        frame_ids = [
            *self._rotor_frames, *(r.parent_frame_id for r in self.rotors), self.ee_frame_id
        ]  # fmt: skip
        joints = [int(model.frames[f].parentJoint) for f in frame_ids]
        support = np.zeros((len(frame_ids), self.nv), dtype=bool)
        for k, j in enumerate(joints):
            for s in model.supports[j]:
                if s > 0:  # the universe has no velocity
                    idx, nv = model.joints[s].idx_v, model.joints[s].nv
                    support[k, idx : idx + nv] = True
        ee_joint = joints[-1]
        return (
            data.M,
            data.nle,
            data.J,
            tuple(data.oMi[j].rotation for j in joints),
            tuple(data.oMi[j].translation for j in joints),
            np.array([model.frames[f].placement.rotation for f in frame_ids]),
            np.array([model.frames[f].placement.translation for f in frame_ids]),
            support,
            self.sigma,
            self._nominal_parent,
            self._roll_parent,
            data.v[ee_joint].vector,
            data.a_gf[ee_joint].vector,
            self.gravity_world,
        )

    def _frame(self, fixed_frame_id: int) -> int:
        name = self.robot.model.frames[fixed_frame_id].name
        return int(self.model.getFrameId(name))

    def _rotor(self, i: int) -> FlightRotor:
        """Rotor i with its nominal axis and roll axis measured at the neutral configuration."""
        r = self.robot.rotors[i]
        fid, pid = self._frame(r.frame_id), self._frame(r.parent_frame_id)
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, pin.neutral(self.model))
        R_parent = data.oMf[pid].rotation
        nominal = R_parent.T @ data.oMf[fid].rotation @ _E_Z
        roll = np.zeros(3)
        dof_range = 0.0
        if r.vectoring_idx:
            jid = r.vectoring_idx[0] + 1 + (self.base == "floating")
            roll = R_parent.T @ data.oMi[jid].rotation @ _AXES[r.gimbal_axes[0]]
            lo = self.robot.q_lower[list(r.vectoring_idx)]
            hi = self.robot.q_upper[list(r.vectoring_idx)]
            dof_range = float(min(np.pi / 2, np.min(-lo), np.min(hi)))
            if dof_range <= 0.0:
                raise RobotModelError(
                    f"{self.robot.spec_path}: rotors.{r.name}: gimbal joint limits must contain 0 "
                    f"(got lower {lo.tolist()}, upper {hi.tolist()} rad)"
                )
        return FlightRotor(
            name=r.name,
            frame_id=fid,
            parent_frame_id=pid,
            sigma=r.sigma,
            thrust_min=r.thrust_min,
            thrust_max=r.thrust_max,
            gimbal_dofs=len(r.vectoring_idx),
            gimbal_range=dof_range,
            nominal_axis_parent=nominal / np.linalg.norm(nominal),
            roll_axis_parent=roll,
        )

    # -- configurations ------------------------------------------------------------------------

    def configuration(
        self,
        q_joints: FloatArray,
        base_pos_world: FloatArray | None = None,
        base_quat_xyzw: FloatArray | None = None,
    ) -> FloatArray:
        """Full configuration from joint angles [rad] and the base pose (default: identity at 0).

        The quaternion is normalised; for ``base: fixed`` the base arguments must be omitted.
        """
        q_joints = np.asarray(q_joints, dtype=float)
        if self.base == "fixed":
            if base_pos_world is not None or base_quat_xyzw is not None:
                raise ValueError("a fixed-base model has no base pose")
            return q_joints.copy()
        pos = np.zeros(3) if base_pos_world is None else np.asarray(base_pos_world, dtype=float)
        quat = (
            np.array([0.0, 0.0, 0.0, 1.0])
            if base_quat_xyzw is None
            else np.asarray(base_quat_xyzw, dtype=float)
        )
        norm = float(np.linalg.norm(quat))
        if not norm > 0.0:
            raise ValueError("base quaternion must be non-zero")
        return np.concatenate([pos, quat / norm, q_joints])

    def velocity(
        self,
        qd_joints: FloatArray,
        base_linear_base: FloatArray | None = None,
        base_angular_base: FloatArray | None = None,
    ) -> FloatArray:
        """Full velocity from joint rates [rad/s] and the base twist in the base frame [m/s, rad/s]."""
        qd_joints = np.asarray(qd_joints, dtype=float)
        if self.base == "fixed":
            return qd_joints.copy()
        lin = np.zeros(3) if base_linear_base is None else np.asarray(base_linear_base, float)
        ang = np.zeros(3) if base_angular_base is None else np.asarray(base_angular_base, float)
        return np.concatenate([lin, ang, qd_joints])

    def base_pose(self, q: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(position [m], R_WB) of the base; identity at the origin for ``base: fixed``."""
        if self.base == "fixed":
            return np.zeros(3), np.eye(3)
        quat = pin.Quaternion(np.asarray(q[3:7], dtype=float))  # x, y, z, w
        quat.normalize()
        return np.array(q[:3], dtype=float), np.array(quat.toRotationMatrix())

    def joints(self, q: FloatArray) -> FloatArray:
        """The joint part of a configuration (robot joint order) [rad]."""
        return np.asarray(q[self.nq_base :], dtype=float)

    # -- dynamics ------------------------------------------------------------------------------

    def compute(self, q: FloatArray, v: FloatArray) -> FlightTerms:
        """All terms at (q, v): M, h, both rotor maps, rotor axes and the end-effector task terms.

        Three Pinocchio passes — ``crba`` (M), ``computeJointJacobians`` (the joint placements and
        world-frame joint Jacobians) and ``nonLinearEffects`` (h, the joint velocities and
        accelerations at q̈ = 0) —, then one compiled call
        (:func:`~dynarm_cli.model.flight_kernels.flight_terms`) on views of their results. With
        ``base: fixed`` the axis map is Pinocchio's rotor-frame Jacobians' (the fixed-base
        :func:`~dynarm_cli.model.dynamics.thrust_map`, bit for bit).
        """
        model, data = self.model, self.data
        pin.crba(model, data, q)  # fills the upper triangle of data.M
        pin.computeJointJacobians(model, data, q)
        pin.nonLinearEffects(model, data, q, v)
        nv, nr = self.nv, self.nr
        M, h, B_vec, B_axis = (
            np.empty((nv, nv)),
            np.empty(nv),
            np.empty((nv, 3 * nr)),
            np.empty((nv, nr)),
        )
        axis, nominal, roll, pos = (
            np.empty((nr, 3)),
            np.empty((nr, 3)),
            np.empty((nr, 3)),
            np.empty((nr, 3)),
        )
        ee_pos, J_ee, drift = np.empty(3), np.empty((3, nv)), np.empty(3)
        flight_terms(  # type: ignore[call-arg]  # mypy cannot count the star-args
            *self._kernel_args, M, h, B_vec, B_axis, axis, nominal, roll, pos, ee_pos, J_ee, drift
        )
        if self.base == "fixed":
            local = pin.ReferenceFrame.LOCAL
            jacobians = tuple(
                np.asarray(pin.getFrameJacobian(model, data, fid, local)).reshape(6, self.nv)
                for fid in self._rotor_frames
            )
            B_axis = thrust_map_from_jacobians(jacobians, self.sigma)
        return FlightTerms(
            mass_matrix=M,
            bias=h,
            thrust_map_vector=B_vec,
            thrust_map_axis=B_axis,
            rotor_axis_world=axis,
            nominal_axis_world=nominal,
            roll_axis_world=roll,
            rotor_pos_world=pos,
            ee_pos_world=ee_pos,
            ee_jacobian_world=J_ee,
            ee_drift_world=drift,
        )

    def rnea(self, q: FloatArray, v: FloatArray, a: FloatArray) -> FloatArray:
        """M a + h [N, N·m] (Pinocchio RNEA)."""
        return np.array(pin.rnea(self.model, self.data, q, v, a))

    def hover_thrust(self) -> float:
        """Total thrust that balances gravity, m |g| [N]."""
        return self.mass * float(np.linalg.norm(self.gravity_world))
