"""The closed loop's joint planner, split into the plan ahead and the per-cycle part (Sec. IV-A).

The paper solves the IK for q_des from the end-effector target and computes eq. (8) "from the
target joint angles": neither depends on the measured state. :class:`TargetPlanner` computes that
part for a block of cycles before they run (the warm-started IK, the joint axes and the gimbals'
parent-link rotations at q_des) — the same IK sequence as ``dynarm plan``, whose predictor follows
the planned rates J(q_des)⁺ v. :class:`ClosedLoopPlanner` then does, every cycle, only what
depends on the measured state, in one Pinocchio pass and one compiled call
(:func:`~dynarm_cli.planning.loop_kernels.closed_loop_cycle`): J(q), J̇q̇, q̇_des = J⁺ v, q̈_ff,
the gimbal rates of eq. (8), eq. (7), B(q) and the end-effector state.

It gives the same references as :meth:`JointPlanner.step` with a measured state (tests: 1e-9),
which stays the reference and the path of options it does not cover
(:func:`closed_loop_planner_supported`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.model.dynamics import as_6xn
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.planning.ik import PositionIK
from dynarm_cli.planning.joint_planner import PlannerSettings, lstsq_pinv
from dynarm_cli.planning.kernels import pinv_velocity, predict_configuration
from dynarm_cli.planning.loop_kernels import closed_loop_cycle
from dynarm_cli.planning.vectoring import VerticalThrustRule

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class PlannedTargets:
    """The measured-state-independent targets of a block of M control cycles."""

    q_des: FloatArray  # (M, Nq) [rad]: skeleton joints from the IK; gimbals as the IK left them
    axes_world: FloatArray  # (M, 3, Nq): world joint axes at q_des (angular Jacobian columns)
    rotations_parent_world: FloatArray  # (M, G, 3, 3): ᵂR of each gimbal's parent link at q_des
    ik_iterations: NDArray[np.int64]  # (M,)
    ik_error: FloatArray  # (M,) [m]


def closed_loop_planner_supported(robot: RobotModel, settings: PlannerSettings) -> bool:
    """True when :class:`ClosedLoopPlanner` covers the options: ``acceleration: pinv``, eq. (8)
    from the world Jacobians (or held gimbals), and neither the end effector nor a gimbal's parent
    link moved by a thrust-vectoring joint (so q_des of the skeleton decides them)."""
    if settings.acceleration != "pinv":
        return False
    rule = VerticalThrustRule(robot)
    if settings.vectoring == "vertical" and not rule.from_jacobians:
        return False
    vi = robot.vectoring_idx
    frames = [robot.ee_frame_id] + [r.parent_frame_id for r in robot.rotors if r.vectoring_idx]
    return not any(robot.support_mask(f)[vi].any() for f in frames)


class TargetPlanner:
    """The warm-started IK and the eq. (8) geometry at q_des, block by block, in cycle order."""

    def __init__(self, robot: RobotModel, settings: PlannerSettings, q_start: FloatArray) -> None:
        self.robot = robot
        self.settings = settings
        self.ik = PositionIK(robot, settings.ik)
        self.data = robot.model.createData()
        self._q_prev = q_start.copy()
        self._qd_prev: FloatArray | None = None
        self._t_prev = 0.0
        self._first = True
        gimbals = [r for r in robot.rotors if r.vectoring_idx]
        self._parent_joints = [
            int(robot.model.frames[r.parent_frame_id].parentJoint) for r in gimbals
        ]
        # Every gimbal's parent link moved by the end effector's joints only: the IK's last
        # Jacobian (world-aligned, at q_des) holds their axes and its data their placements.
        ee = robot.support_mask(robot.ee_frame_id)
        self._from_ik = all(not (robot.support_mask(r.parent_frame_id) > ee).any() for r in gimbals)

    def block(
        self, pos_world: FloatArray, vel_world: FloatArray, times: FloatArray
    ) -> PlannedTargets:
        """Targets of the cycles at ``times`` [s] (M,), targets ``pos_world``/``vel_world`` (M, 3).

        Raises :class:`~dynarm_cli.errors.UnreachableTargetError` like the planner's IK.
        """
        robot, s = self.robot, self.settings
        model, data = robot.model, self.data
        sk = robot.skeleton_idx
        m, nq, ng = len(times), robot.nq, len(self._parent_joints)
        q_des = np.empty((m, nq))
        axes = np.empty((m, 3, nq))
        rotations = np.empty((m, ng, 3, 3))
        iterations = np.empty(m, dtype=np.int64)
        errors = np.empty(m)
        pinv, y, ee_vel = np.empty((sk.size, 3)), np.empty(3), np.empty(3)
        for j in range(m):
            t = float(times[j])
            iters = s.first_ik_iterations if self._first else None
            if self._qd_prev is not None:
                seed = predict_configuration(self._q_prev, self._qd_prev, t - self._t_prev)
                ik = self.ik.solve(
                    pos_world[j], seed, t=t, max_iterations=iters, seed_is_scratch=True
                )
            else:
                ik = self.ik.solve(pos_world[j], self._q_prev, t=t, max_iterations=iters)
            self._first = False
            qd_plan = np.zeros(nq)
            if not pinv_velocity(
                ik.jacobian_ee_world, sk, s.ik.damping, vel_world[j], qd_plan, pinv, y, ee_vel
            ):
                J = ik.jacobian_ee_world[:3, sk]
                qd_plan[sk] = J.T @ lstsq_pinv(J, s.ik.damping, vel_world[j])[:, -1]
            q_des[j] = ik.q
            if self._from_ik:  # the IK's last pass at q_des holds the parent links' joints
                axes[j] = ik.jacobian_ee_world[3:]
                oMi = self.ik.data.oMi
            else:
                pin.computeJointJacobians(model, data, ik.q)
                axes[j] = as_6xn(data.J)[3:]
                oMi = data.oMi
            for g, joint in enumerate(self._parent_joints):
                rotations[j, g] = oMi[joint].rotation
            iterations[j] = ik.iterations
            errors[j] = ik.error
            self._q_prev, self._qd_prev, self._t_prev = ik.q, qd_plan, t
        return PlannedTargets(q_des, axes, rotations, iterations, errors)


@dataclass(slots=True)  # per-cycle object: not frozen, which costs ~0.3 µs per field
class CycleReferences:
    """What :meth:`ClosedLoopPlanner.cycle` computed for one control cycle (views, fresh per cycle)."""

    q_des: FloatArray  # [rad] (Nq,)
    qd_des: FloatArray  # [rad/s]
    qdd_des: FloatArray  # eq. (7) [rad/s²]
    thrust_map: FloatArray  # B(q) at the measured q [N·m/N] (Nq, Nr)
    ee_pos_world: FloatArray  # end effector at the measured q [m] (3,)
    ee_vel_world: FloatArray  # [m/s] (3,)


class ClosedLoopPlanner:
    """The closed loop's planner: targets planned ahead in blocks, the rest per cycle.

    ``pos_world``, ``vel_world``, ``acc_world`` (N, 3): the end-effector targets at ``times`` (N,)
    [s]; cycle k must be asked in order. ``block_size`` cycles are planned ahead at once (memory
    stays bounded on long runs); :attr:`plan_time` [s] is the time spent planning ahead.
    """

    def __init__(
        self,
        robot: RobotModel,
        settings: PlannerSettings,
        q_start: FloatArray,
        pos_world: FloatArray,
        vel_world: FloatArray,
        acc_world: FloatArray,
        times: FloatArray,
        block_size: int = 500,
    ) -> None:
        model = robot.model
        self.robot = robot
        self.targets = TargetPlanner(robot, settings, q_start)
        self.data = model.createData()
        self.plan_time = 0.0
        self._pos, self._vel, self._times = pos_world, vel_world, times
        self._vel_acc = np.ascontiguousarray(np.stack([vel_world, acc_world], axis=1))
        self._block_size = block_size
        self._start = 0
        self._stop = 0
        self._block: PlannedTargets | None = None
        frame_ids = [robot.ee_frame_id, *robot.rotor_frame_ids]
        self._joints = [int(model.frames[f].parentJoint) for f in frame_ids]
        self._offsets = np.array([model.frames[f].placement.homogeneous for f in frame_ids])
        gimbals = [r for r in robot.rotors if r.vectoring_idx]
        joint_supports = np.zeros((robot.nq, robot.nq))
        for k in range(robot.nq):
            for j in model.supports[k + 1]:
                if j > 0:
                    joint_supports[k, j - 1] = 1.0
        self._masks = np.vstack(
            [
                robot.support_mask(robot.ee_frame_id),
                *[robot.support_mask(f) for f in robot.rotor_frame_ids],
                *[robot.support_mask(r.parent_frame_id) for r in gimbals],
                joint_supports,
            ]
        ).reshape(-1, robot.nq)
        slots = VerticalThrustRule(robot).slots
        vertical = 1 if settings.vectoring == "vertical" else 0
        self._index = np.concatenate(
            [
                [robot.skeleton_idx.size, len(gimbals), vertical],
                robot.skeleton_idx,
                slots.ravel(),
                robot.vectoring_idx,
            ]
        ).astype(np.intp)
        self._gains = np.ascontiguousarray(np.vstack([settings.kp, settings.kd]), dtype=float)
        self._params = np.concatenate(
            [[settings.ik.damping], robot.sigma, q_start[robot.vectoring_idx]]
        ).astype(float)
        self._refs = np.empty((0, 4, robot.nq))
        self._thrust_map = np.empty((0, robot.nq, robot.nr))
        self._ee = np.empty((0, 2, 3))
        self.singular_cycles = 0

    def _plan_block(self, k: int) -> None:
        t0 = time.perf_counter()
        stop = min(k + self._block_size, len(self._times))
        self._block = self.targets.block(self._pos[k:stop], self._vel[k:stop], self._times[k:stop])
        m, nq, nr = stop - k, self.robot.nq, self.robot.nr
        # Fresh output rows per cycle: the log records keep references to them.
        self._refs = np.empty((m, 4, nq))
        self._thrust_map = np.empty((m, nq, nr))
        self._ee = np.empty((m, 2, 3))
        self._start, self._stop = k, stop
        self.plan_time += time.perf_counter() - t0

    def cycle(self, k: int, q: FloatArray, qd: FloatArray) -> CycleReferences:
        """References, B(q) and the end-effector state of cycle k at the measured q [rad], q̇ [rad/s]."""
        if k >= self._stop:
            self._plan_block(k)
        block = self._block
        assert block is not None
        row = k - self._start
        model, data = self.robot.model, self.data
        pin.computeJointJacobiansTimeVariation(model, data, q, qd)
        oMi = data.oMi
        placements = tuple([oMi[j].homogeneous for j in self._joints])
        if not closed_loop_cycle(
            as_6xn(data.J),
            as_6xn(data.dJ),
            placements,
            self._offsets,
            self._masks,
            self._index,
            self._gains,
            self._params,
            q,
            qd,
            self._vel_acc,
            k,
            block.q_des,
            block.axes_world,
            block.rotations_parent_world,
            row,
            self._refs,
            self._thrust_map,
            self._ee,
        ):
            self.singular_cycles += 1
        q_des, qd_des, _, qdd_des = self._refs[row]
        ee_pos, ee_vel = self._ee[row]
        return CycleReferences(q_des, qd_des, qdd_des, self._thrust_map[row], ee_pos, ee_vel)
