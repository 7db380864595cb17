"""Actuator commands each control cycle: the paper's method and the Table I baselines.

All three take the joint references of the planner (eq. 7) and return the feed-forward joint torque
and thrust; :class:`JointTorqueController` then adds the joint PD of Sec. IV-B and saturates.

* ``integrated`` — the torque-thrust ID QP (eqs. 3-6): τ_ff, λ from one optimisation.
* ``separated`` — joint and thrust control apart: each rotor holds a fixed thrust that hovers its
  own link (λ_i = m_i g / rotors on that link), and the joints run the rigid-body ID alone,
  τ_ff = M q̈ + C q̇ + g, unaware of the thrust (as in controllers that treat thrust as external).
* ``quasi_static`` — thrust compensates gravity only (earlier rotor-distributed arms): λ from the
  ID QP with q̇ = q̈ = 0, τ_ff = M q̈ + C q̇ + g − B λ, so the joints carry every dynamic load.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.control.id_qp import TorqueThrustID
from dynarm_cli.control.id_result import IDResult, evaluated_result
from dynarm_cli.control.kernels import joint_pd_torque
from dynarm_cli.model.dynamics import DynamicsTerms, compute_dynamics_terms
from dynarm_cli.model.robot import RobotModel

FloatArray = NDArray[np.float64]
ControllerKind = Literal["integrated", "separated", "quasi_static"]


def hover_thrust(robot: RobotModel) -> FloatArray:
    """λ_i [N] with which every rotor carries its share of its own link's weight.

    The link's weight is the body its gimbal sits on plus the gimbals of the rotors on it, shared
    equally by those rotors; clipped to the thrust limits.
    """
    model = robot.model
    g = float(np.linalg.norm(robot.gravity_world))
    by_parent: dict[int, list[int]] = {}
    for i, rotor in enumerate(robot.rotors):
        by_parent.setdefault(model.frames[rotor.parent_frame_id].parentJoint, []).append(i)
    out = np.zeros(robot.nr)
    for joint, rotors in by_parent.items():
        mass = model.inertias[joint].mass
        mass += sum(
            model.inertias[j + 1].mass for i in rotors for j in robot.rotors[i].vectoring_idx
        )
        out[rotors] = mass * g / len(rotors)
    return np.clip(out, robot.thrust_min, robot.thrust_max)


@dataclass(slots=True)  # per-cycle object: not frozen, which costs ~0.3 µs per field
class Feedforward:
    """Feed-forward of one cycle and the ID result behind it (for the log)."""

    tau: FloatArray  # [N·m] (Nq,)
    thrust: FloatArray  # [N] (Nr,)
    result: IDResult


class FeedforwardPolicy:
    """Feed-forward torque and thrust of one controller kind."""

    def __init__(self, robot: RobotModel, kind: ControllerKind, ident: TorqueThrustID) -> None:
        self.robot = robot
        self.kind: ControllerKind = kind
        self.ident = ident
        self._hover = hover_thrust(robot)
        self._data = robot.model.createData()
        self._zeros = np.zeros(robot.nq)

    def compute(self, terms: DynamicsTerms, q: FloatArray, t: float) -> Feedforward:
        """Feed-forward for the desired motion ``terms`` (built at the measured q, q̇, q̈_des)."""
        if self.kind == "integrated":
            out = self.ident.solve(terms, t)
            return Feedforward(out.tau, out.thrust, out)
        if self.kind == "separated":
            thrust = self._hover
            tau = terms.rnea.copy()
            status = "separated"
        else:
            static = compute_dynamics_terms(self.robot, self._data, q, self._zeros, self._zeros)
            static = DynamicsTerms(rnea=static.rnea, thrust_map=terms.thrust_map)
            thrust = self.ident.solve(static, t).thrust
            tau = terms.rnea - terms.thrust_map @ thrust
            status = "quasi_static"
        result = evaluated_result(
            terms, tau, thrust, status, objective=float("nan"), solve_time=0.0
        )
        return Feedforward(tau, thrust, result)


@dataclass(frozen=True)
class JointPDGains:
    """Joint torque PD of Sec. IV-B per joint: kp [N·m/rad], kd [N·m·s/rad]."""

    kp: FloatArray
    kd: FloatArray


class JointTorqueController:
    """τ_cmd = τ_ff + Kp (q_des − q) + Kd (q̇_des − q̇), saturated at the actuator limits.

    Skeleton joints get the feed-forward; thrust-vectoring joints are PD only, as in the paper,
    unless ``gimbal_feedforward`` adds the ID's torque for them too.
    """

    def __init__(
        self,
        robot: RobotModel,
        gains: JointPDGains,
        tau_limit: FloatArray,
        gimbal_feedforward: bool = False,
    ) -> None:
        self.robot = robot
        self.gains = gains
        self.tau_limit = np.ascontiguousarray(tau_limit, dtype=float)
        self._ff_mask = np.ones(robot.nq)
        if not gimbal_feedforward:
            self._ff_mask[robot.vectoring_idx] = 0.0

    def command(
        self,
        tau_ff: FloatArray,
        q_des: FloatArray,
        qd_des: FloatArray,
        q: FloatArray,
        qd: FloatArray,
    ) -> tuple[FloatArray, FloatArray]:
        """(commanded τ before saturation, saturated τ) [N·m]."""
        g = self.gains
        out = np.empty((2, self.robot.nq))
        joint_pd_torque(
            tau_ff, self._ff_mask, g.kp, g.kd, q_des, qd_des, q, qd, self.tau_limit, out
        )
        return out[0], out[1]


def ee_state(
    robot: RobotModel, data: pin.Data, q: FloatArray, qd: FloatArray
) -> tuple[FloatArray, FloatArray]:
    """End-effector position [m] and linear velocity [m/s] in the world frame."""
    pin.forwardKinematics(robot.model, data, q, qd)
    pos = pin.updateFramePlacement(robot.model, data, robot.ee_frame_id).translation.copy()
    vel = pin.getFrameVelocity(
        robot.model, data, robot.ee_frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    ).linear.copy()
    return pos, vel
