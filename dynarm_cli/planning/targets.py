"""The closed loop's joint planner, split into the plan ahead and the per-cycle part (Sec. IV-A).

The paper solves the IK for q_des from the end-effector target and computes eq. (8) "from the
target joint angles": neither depends on the measured state. :class:`TargetPlanner` computes that
part for a block of cycles before they run (the warm-started IK, the joint axes and the gimbals'
parent-link rotations at q_des) — the same IK sequence as ``dynarm plan``, whose predictor follows
the planned rates J(q_des)⁺ v — block by block in one compiled call
(:func:`~dynarm_cli.planning.target_kernels.plan_targets`). :class:`ClosedLoopPlanner` then does,
every cycle, only what depends on the measured state, in one compiled call
(:func:`~dynarm_cli.planning.loop_kernels.closed_loop_cycle`): the forward kinematics
(:mod:`dynarm_cli.model.chain`), J(q), J̇q̇, q̇_des = J⁺ v, q̈_ff, the gimbal rates of eq. (8),
eq. (7), B(q) and the end-effector state.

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

from dynarm_cli.model.chain import RevoluteChain, revolute_chain
from dynarm_cli.model.dynamics import as_6xn
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.planning.ik import PositionIK
from dynarm_cli.planning.joint_planner import PlannerSettings, lstsq_pinv
from dynarm_cli.planning.kernels import pinv_velocity, predict_configuration
from dynarm_cli.planning.loop_kernels import ROW_Q_DES, ROW_QD_DES, ROW_QDD_DES, closed_loop_cycle
from dynarm_cli.planning.target_kernels import (
    STATE_FIRST,
    STATE_HAS_RATES,
    STATE_T_PREV,
    plan_targets,
)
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
    from the world Jacobians (or held gimbals), revolute joints only (the compiled forward
    kinematics of :mod:`dynarm_cli.model.chain`), and neither the end effector nor a gimbal's
    parent link moved by a thrust-vectoring joint (so q_des of the skeleton decides them)."""
    if settings.acceleration != "pinv" or revolute_chain(robot.model) is None:
        return False
    rule = VerticalThrustRule(robot)
    if settings.vectoring == "vertical" and not rule.from_jacobians:
        return False
    vi = robot.vectoring_idx
    frames = [robot.ee_frame_id] + [r.parent_frame_id for r in robot.rotors if r.vectoring_idx]
    return not any(robot.support_mask(f)[vi].any() for f in frames)


class TargetPlanner:
    """The warm-started IK and the eq. (8) geometry at q_des, block by block, in cycle order.

    With a revolute chain (:func:`~dynarm_cli.model.chain.revolute_chain`) the cycles of a block
    are planned in one compiled call (:func:`~dynarm_cli.planning.target_kernels.plan_targets`);
    a cycle it cannot finish (a bounded IK step, an unreached target, singular planned rates) and
    every cycle of another robot go through :class:`~dynarm_cli.planning.ik.PositionIK` and
    Pinocchio, the same sequence as ``dynarm plan``.
    """

    def __init__(self, robot: RobotModel, settings: PlannerSettings, q_start: FloatArray) -> None:
        self.robot = robot
        self.settings = settings
        self.ik = PositionIK(robot, settings.ik)
        self.data = robot.model.createData()
        self._q_prev = np.array(q_start, dtype=float)
        self._qd_prev = np.zeros(robot.nq)
        #: [t_prev [s], has rates, first solve]: the warm start carried from cycle to cycle.
        self._state = np.zeros(3)
        self._state[STATE_FIRST] = 1.0
        gimbals = [r for r in robot.rotors if r.vectoring_idx]
        model = robot.model
        self._parent_joints = [int(model.frames[r.parent_frame_id].parentJoint) for r in gimbals]
        # Every gimbal's parent link moved by the end effector's joints only: the IK's last
        # Jacobian (world-aligned, at q_des) holds their axes and its data their placements.
        ee = robot.support_mask(robot.ee_frame_id)
        self._from_ik = all(not (robot.support_mask(r.parent_frame_id) > ee).any() for r in gimbals)
        self.chain: RevoluteChain | None = revolute_chain(model)
        ik = settings.ik
        self._kernel_settings = np.array(
            [
                ik.damping,
                ik.max_step,
                ik.tolerance * ik.tolerance,
                ik.max_iterations,
                settings.first_ik_iterations,
            ],
            dtype=float,
        )
        frame = model.frames[robot.ee_frame_id]
        self._ee_joint = int(frame.parentJoint)
        self._ee_offset = np.array(frame.placement.homogeneous)
        self._ee_mask = ee
        self._sk_lower = robot.q_lower[robot.skeleton_idx].copy()
        self._sk_upper = robot.q_upper[robot.skeleton_idx].copy()
        self._parent_joint_ids = np.array(self._parent_joints, dtype=np.intp)
        #: Cycles the compiled plan handed to the Pinocchio path (diagnostics, tests).
        self.python_cycles = 0

    def block(
        self, pos_world: FloatArray, vel_world: FloatArray, times: FloatArray
    ) -> PlannedTargets:
        """Targets of the cycles at ``times`` [s] (M,), targets ``pos_world``/``vel_world`` (M, 3).

        Raises :class:`~dynarm_cli.errors.UnreachableTargetError` like the planner's IK.
        """
        robot = self.robot
        m, nq, ng = len(times), robot.nq, len(self._parent_joints)
        out = PlannedTargets(
            np.empty((m, nq)),
            np.empty((m, 3, nq)),
            np.empty((m, ng, 3, 3)),
            np.empty(m, dtype=np.int64),
            np.empty(m),
        )
        pos = np.ascontiguousarray(pos_world, dtype=float)
        vel = np.ascontiguousarray(vel_world, dtype=float)
        t_all = np.ascontiguousarray(times, dtype=float)
        chain = self.chain
        j = 0
        while j < m:
            if chain is not None:
                j = plan_targets(
                    chain.parents,
                    chain.placements_parent,
                    chain.axes_local,
                    self._ee_joint,
                    self._ee_offset,
                    self._ee_mask,
                    robot.skeleton_idx,
                    self._sk_lower,
                    self._sk_upper,
                    self._parent_joint_ids,
                    self._kernel_settings,
                    pos,
                    vel,
                    t_all,
                    j,
                    self._q_prev,
                    self._qd_prev,
                    self._state,
                    out.q_des,
                    out.axes_world,
                    out.rotations_parent_world,
                    out.ik_iterations,
                    out.ik_error,
                )
                if j == m:
                    break
            self._plan_cycle(j, pos[j], vel[j], float(t_all[j]), out)
            j += 1
        return out

    def _plan_cycle(
        self, j: int, pos_world: FloatArray, vel_world: FloatArray, t: float, out: PlannedTargets
    ) -> None:
        """Row ``j`` of ``out`` through PositionIK and Pinocchio (the reference path)."""
        self.python_cycles += 1
        robot, s = self.robot, self.settings
        model, data = robot.model, self.data
        sk = robot.skeleton_idx
        state = self._state
        iters = s.first_ik_iterations if state[STATE_FIRST] else None
        if state[STATE_HAS_RATES]:
            seed = predict_configuration(self._q_prev, self._qd_prev, t - state[STATE_T_PREV])
            ik = self.ik.solve(pos_world, seed, t=t, max_iterations=iters, seed_is_scratch=True)
        else:
            ik = self.ik.solve(pos_world, self._q_prev, t=t, max_iterations=iters)
        qd_plan = np.zeros(robot.nq)
        pinv, y, ee_vel = np.empty((sk.size, 3)), np.empty(3), np.empty(3)
        if not pinv_velocity(
            ik.jacobian_ee_world, sk, s.ik.damping, vel_world, qd_plan, pinv, y, ee_vel
        ):
            J = ik.jacobian_ee_world[:3, sk]
            qd_plan[sk] = J.T @ lstsq_pinv(J, s.ik.damping, vel_world)[:, -1]
        out.q_des[j] = ik.q
        if self._from_ik:  # the IK's last pass at q_des holds the parent links' joints
            out.axes_world[j] = ik.jacobian_ee_world[3:]
            oMi = self.ik.data.oMi
        else:
            pin.computeJointJacobians(model, data, ik.q)
            out.axes_world[j] = as_6xn(data.J)[3:]
            oMi = data.oMi
        for g, joint in enumerate(self._parent_joints):
            out.rotations_parent_world[j, g] = oMi[joint].rotation
        out.ik_iterations[j] = ik.iterations
        out.ik_error[j] = ik.error
        self._q_prev[:] = ik.q
        self._qd_prev[:] = qd_plan
        state[STATE_T_PREV], state[STATE_HAS_RATES], state[STATE_FIRST] = t, 1.0, 0.0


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
        chain = self.targets.chain
        if chain is None:
            raise ValueError("ClosedLoopPlanner needs revolute joints (see revolute_chain)")
        self.chain = chain
        self.plan_time = 0.0
        self._pos, self._vel, self._times = pos_world, vel_world, times
        self._vel_acc = np.ascontiguousarray(np.stack([vel_world, acc_world], axis=1))
        self._block_size = block_size
        self._start = 0
        self._stop = 0
        self._block: PlannedTargets | None = None
        frame_ids = [robot.ee_frame_id, *robot.rotor_frame_ids]
        joints = [int(model.frames[f].parentJoint) for f in frame_ids]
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
                joints,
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
        chain = self.chain
        if not closed_loop_cycle(
            chain.parents,
            chain.placements_parent,
            chain.axes_local,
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
        refs, ee = self._refs[row], self._ee[row]
        return CycleReferences(
            refs[ROW_Q_DES],
            refs[ROW_QD_DES],
            refs[ROW_QDD_DES],
            self._thrust_map[row],
            ee[0],
            ee[1],
        )
