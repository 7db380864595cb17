"""`dynarm plan`: joint planner + torque-thrust ID at the scenario rate (paper Sec. V-B).

Open loop: the state at each cycle is the planned one (q = q_des, q̇ = q̇_des), so eq. (7)'s
feedback terms vanish and q̈ = q̈_ff. Every step becomes a :class:`StepRecord` handed to ``sink``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from dynarm_cli.log.records import LogMeta, StepRecord
from dynarm_cli.model.dynamics import rnea_batch, thrust_map_at
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import (
    build_id,
    build_trajectory,
    initial_posture,
    load_robot,
    log_meta,
    planner_settings,
)
from dynarm_cli.pipeline.limits import check_run_size
from dynarm_cli.planning.joint_planner import JointPlanner
from dynarm_cli.scenario import Scenario
from dynarm_cli.trajectory import EEReference, Trajectory

StepSink = Callable[[StepRecord], None]
Progress = Callable[[int, int], None]


@dataclass(frozen=True)
class PlanOutcome:
    """What a plan run did: its metadata and step count."""

    meta: LogMeta
    steps: int
    flagged_steps: int


def step_times(s: Scenario, traj: Trajectory) -> np.ndarray:
    """Control instants 0, dt, …, T [s] with T = trajectory duration + ``task.hold_after``."""
    duration = traj.duration + s.task.hold_after
    n = int(np.ceil(duration * s.rate_hz - 1e-9)) + 1
    return np.arange(n) / s.rate_hz


def check_plan_inputs(s: Scenario) -> RobotModel:
    """Build and check everything a plan needs (robot, names, solver, planner gains, initial
    posture, trajectory) without running it; the scenario's robot.

    The run's estimated size is checked first (:func:`~dynarm_cli.pipeline.limits.check_run_size`),
    so a run too large for ``limits.max_memory_mib`` is refused before anything is allocated.
    """
    check_run_size(s)
    robot = load_robot(s)
    build_id(s, robot)
    planner_settings(s, robot)
    initial_posture(s, robot)
    build_trajectory(s)
    return robot


def prepare_plan(s: Scenario) -> LogMeta:
    """Build and check everything a plan needs (robot, names, solver) without running it."""
    return log_meta(s, check_plan_inputs(s), "plan")


def run_plan(s: Scenario, sink: StepSink, progress: Progress | None = None) -> PlanOutcome:
    """Plan the scenario's task and push one record per control step into ``sink``.

    Raises the pipeline's :class:`DynarmError` subclasses (unreachable target, infeasible ID under
    the ``stop`` policy) with the time of the failing step.
    """
    robot = load_robot(s)
    ident = build_id(s, robot)
    planner = JointPlanner(robot, planner_settings(s, robot), initial_posture(s, robot))
    traj = build_trajectory(s)
    meta = log_meta(s, robot, "plan")
    times = step_times(s, traj)
    pos, vel, acc = traj.sample_many(times)
    data = robot.model.createData()
    nq, nr, n = robot.nq, robot.nr, len(times)
    refs, thrust_map = [], np.empty((n, nq, nr))
    q, qd, qdd = np.empty((n, nq)), np.empty((n, nq)), np.empty((n, nq))
    ee_pos, ee_vel = np.empty((n, 3)), np.empty((n, 3))
    # Pass 1: joint references and dynamics terms of every step (sequential: warm-started IK).
    for k, t in enumerate(times):
        jr = planner.step(EEReference(pos[k], vel[k], acc[k]), float(t))
        thrust_map[k] = thrust_map_at(robot, data, jr.q)
        q[k], qd[k], qdd[k] = jr.q, jr.qd, jr.qdd_des
        # Actual end-effector state of the planned motion (open loop: actual = planned; the end
        # effector sits on the skeleton, so the vectoring joints do not move it).
        ee_pos[k] = jr.ee_pos_des_world
        ee_vel[k] = jr.ee_vel_world
        refs.append(jr)
        if progress is not None:
            progress(k + 1, 2 * n)
    # Pass 2: RNEA of all steps in one call, then the ID of all steps at once (QP only where a
    # limit binds).
    rnea = rnea_batch(robot, q, qd, qdd)
    batch = ident.solve_batch(rnea, thrust_map, times)
    for k, jr in enumerate(refs):
        sink(
            StepRecord(
                t=float(times[k]),
                q=jr.q,
                qd=jr.qd,
                qdd=jr.qdd_des,
                q_des=jr.q_des,
                qd_des=jr.qd_des,
                tau=batch.tau[k],
                tau_by_thrust=batch.tau_by_thrust[k],
                rnea=batch.rnea[k],
                thrust=batch.thrust[k],
                ee_pos=ee_pos[k],
                ee_vel=ee_vel[k],
                ee_pos_target=pos[k],
                ee_vel_target=vel[k],
                ee_acc_target=acc[k],
                status=batch.status[k],
                solve_time=float(batch.solve_time[k]),
                residual=float(batch.residual[k]),
                active_limits=batch.active_limits[k],
                flagged=bool(batch.flagged[k]),
            )
        )
        if progress is not None:
            progress(n + k + 1, 2 * n)
    flagged = int(batch.flagged.sum())
    return PlanOutcome(meta=meta, steps=len(times), flagged_steps=flagged)
