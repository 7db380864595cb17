"""Open-loop joint references planned ahead, block by block (the flight plan, issue 15).

:class:`OpenLoopReferences` gives, for a block of cycles, the references
:meth:`~dynarm_cli.planning.joint_planner.JointPlanner.step` gives without a measured state
(q_des, q̇_des, q̈_ff, gimbals included), in one compiled call per block
(:func:`~dynarm_cli.planning.reference_kernels.plan_open_loop_references`) where the options allow
it (:func:`open_loop_references_supported`). A cycle the kernel cannot finish (the IK's bounded
step, an unreached target, singular rates) and every cycle of other options go through the planner
itself, which carries the warm start on (:meth:`JointPlanner.resume`).

Same numbers as the planner stepped cycle by cycle to round-off (tests: 1e-12): the arithmetic is
the planner's kernel for kernel, the forward kinematics those of :mod:`dynarm_cli.model.chain`
instead of Pinocchio's (the same placements and Jacobians, summed in another order).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.model.chain import RevoluteChain, revolute_chain
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.planning.joint_planner import JointPlanner, PlannerSettings
from dynarm_cli.planning.reference_kernels import (
    GIMBALS_HOLD,
    GIMBALS_VERTICAL,
    REF_Q_DES,
    REF_QD_DES,
    REF_QDD_FF,
    plan_open_loop_references,
)
from dynarm_cli.planning.vectoring import VerticalThrustRule
from dynarm_cli.trajectory import EEReference

FloatArray = NDArray[np.float64]


def open_loop_references_supported(robot: RobotModel, settings: PlannerSettings) -> bool:
    """True when the compiled plan covers the planner's open-loop options: ``acceleration: pinv``,
    revolute joints only (:func:`~dynarm_cli.model.chain.revolute_chain`), and the gimbals'
    parent links at their joints' frames (:attr:`VerticalThrustRule.from_jacobians`: the planner's
    J̇q̇ and eq. (8) from the world Jacobians)."""
    return (
        settings.acceleration == "pinv"
        and VerticalThrustRule(robot).from_jacobians
        and revolute_chain(robot.model) is not None
    )


class OpenLoopReferences:
    """The open-loop references of ``planner``'s next cycles, a block at a time, in cycle order.

    ``planner`` is stepped by this object only (its warm start is carried between blocks, so
    after a block it continues where the block stopped). ``compiled=False`` steps the planner in
    every cycle (the reference path).
    """

    def __init__(self, planner: JointPlanner, compiled: bool = True) -> None:
        self.planner = planner
        robot, settings = planner.robot, planner.settings
        supported = compiled and open_loop_references_supported(robot, settings)
        #: The chain of the compiled plan; None: every cycle through the planner.
        self.chain: RevoluteChain | None = revolute_chain(robot.model) if supported else None
        #: Cycles planned through :meth:`JointPlanner.step` (the first, fallbacks; diagnostics).
        self.python_cycles = 0
        model = robot.model
        frame = model.frames[robot.ee_frame_id]
        self._ee_joint = int(frame.parentJoint)
        self._ee_offset = np.array(frame.placement.homogeneous)
        self._ee_mask = robot.support_mask(robot.ee_frame_id)
        sk = robot.skeleton_idx
        self._sk = np.asarray(sk, dtype=np.intp)
        self._sk_lower = robot.q_lower[sk].copy()
        self._sk_upper = robot.q_upper[sk].copy()
        self._vi = np.asarray(robot.vectoring_idx, dtype=np.intp)
        gimbals = [r for r in robot.rotors if r.vectoring_idx]
        self._parent_joints = np.array(
            [int(model.frames[r.parent_frame_id].parentJoint) for r in gimbals], dtype=np.intp
        )
        self._support = np.array([robot.support_mask(r.parent_frame_id) for r in gimbals]).reshape(
            len(gimbals), robot.nq
        )
        rule = VerticalThrustRule(robot)
        self._slots = np.ascontiguousarray(rule.slots, dtype=np.intp)
        self._mode = GIMBALS_VERTICAL if settings.vectoring == "vertical" else GIMBALS_HOLD
        self._q_hold = planner.held_vectoring_angles
        ik = settings.ik
        self._settings = np.array(
            [ik.damping, ik.max_step, ik.tolerance * ik.tolerance, ik.max_iterations, 0.0]
        )

    def block(
        self, pos_world: FloatArray, vel_world: FloatArray, acc_world: FloatArray, times: FloatArray
    ) -> FloatArray:
        """References (M, 3, Nq) of the cycles at ``times`` (M,) [s]: rows q_des [rad], q̇_des
        [rad/s], q̈_ff [rad/s²] (REF_* of :mod:`~dynarm_cli.planning.reference_kernels`), for the
        targets ``pos_world``, ``vel_world``, ``acc_world`` (M, 3) [m, m/s, m/s²] (the planner's
        frame). Raises :class:`~dynarm_cli.errors.UnreachableTargetError` like the planner's IK.
        """
        m, nq = len(times), self.planner.robot.nq
        refs = np.empty((m, 3, nq))  # fresh: callers may keep the rows
        pos = np.ascontiguousarray(pos_world, dtype=float)
        vel = np.ascontiguousarray(vel_world, dtype=float)
        acc = np.ascontiguousarray(acc_world, dtype=float)
        t_all = np.ascontiguousarray(times, dtype=float)
        chain = self.chain
        q_prev, qd_prev, t_prev = self.planner.warm_start
        state_t = np.array([t_prev])
        j = 0
        while j < m:
            if chain is not None and qd_prev is not None:
                j = plan_open_loop_references(
                    chain.parents,
                    chain.placements_parent,
                    chain.axes_local,
                    self._ee_joint,
                    self._ee_offset,
                    self._ee_mask,
                    self._sk,
                    self._sk_lower,
                    self._sk_upper,
                    self._vi,
                    self._parent_joints,
                    self._support,
                    self._slots,
                    self._mode,
                    self._q_hold,
                    self._settings,
                    pos,
                    vel,
                    acc,
                    t_all,
                    0,
                    j,
                    m,
                    q_prev,
                    qd_prev,
                    state_t,
                    refs,
                )
                if j == m:
                    break
                self.planner.resume(q_prev, qd_prev, state_t[0])
            t = float(t_all[j])
            jr = self.planner.step(EEReference(pos[j], vel[j], acc[j]), t)
            self.python_cycles += 1
            refs[j, REF_Q_DES], refs[j, REF_QD_DES], refs[j, REF_QDD_FF] = (
                jr.q_des,
                jr.qd_des,
                jr.qdd_ff,
            )
            q_prev, qd_prev, state_t[0] = jr.q_des.copy(), jr.qd_des.copy(), t
            j += 1
        if chain is not None and qd_prev is not None and m:
            self.planner.resume(q_prev, qd_prev, state_t[0])
        return refs
