"""The planned motion of a scenario: q, q̇, q̈, the RNEA torque and B(q) at every control step.

The states come from the real planner through its public entry point
(:func:`~dynarm_cli.pipeline.plan.run_plan`, open loop: q = q_des, q̇ = q̇_des, q̈ = q̈_ff), so the
design tools size the motion ``dynarm plan`` produces. The plan's own ID result is not used; it
runs with ``id.on_infeasible = least_violation`` so that a scenario whose limits are too small
(the question the design tools answer) still yields its motion.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.dynamics import rnea_batch, thrust_map_at
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import load_robot
from dynarm_cli.pipeline.limits import check_run_size
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.scenario import CircleTask, FigureEightTask, MinJerkTask, Scenario, with_edits

FloatArray = NDArray[np.float64]

__all__ = ["PlannedMotion", "plan_motion", "scaled_scenario"]


@dataclass(frozen=True, eq=False)
class PlannedMotion:
    """The motion of one plan, step by step (rows are control steps).

    Attributes:
        times: control instants [s], (N,).
        q: joint angles [rad], (N, Nq); ``qd`` [rad/s] and ``qdd`` [rad/s²] likewise.
        rnea: M q̈ + C q̇ + g [N·m], (N, Nq): the generalised force the motion needs.
        static: g(q) = rnea(q, 0, 0) [N·m], (N, Nq): the load of holding each posture still.
        thrust_map: B(q) [N·m/N], (N, Nq, Nr).
        duration: the scenario's duration [s] (task motion + ``hold_after``).
    """

    times: FloatArray
    q: FloatArray
    qd: FloatArray
    qdd: FloatArray
    rnea: FloatArray
    static: FloatArray
    thrust_map: FloatArray
    duration: float

    @property
    def steps(self) -> int:
        """Number of control steps N."""
        return int(self.times.size)


def plan_motion(s: Scenario, robot: RobotModel | None = None) -> PlannedMotion:
    """Plan ``s`` (the real planner, :func:`run_plan`) and collect its states and dynamics terms.

    Raises:
        the pipeline's errors (unreachable target, bad scenario, run too large: the run's size
        is checked first, :func:`~dynarm_cli.pipeline.limits.check_run_size`).
    """
    check_run_size(s)
    robot = robot if robot is not None else load_robot(s)
    records: list[StepRecord] = []
    lenient = with_edits(s, {"id.on_infeasible": "least_violation"}, label=" (size)")
    run_plan(lenient, records.append)
    times = np.array([r.t for r in records])
    q = np.array([r.q for r in records])
    qd = np.array([r.qd for r in records])
    qdd = np.array([r.qdd for r in records])
    data = robot.model.createData()
    thrust_map = np.array([thrust_map_at(robot, data, qk) for qk in q])
    zeros = np.zeros_like(q)
    return PlannedMotion(
        times=times,
        q=q,
        qd=qd,
        qdd=qdd,
        rnea=np.array([r.rnea for r in records]),
        static=rnea_batch(robot, q, zeros, zeros),
        thrust_map=thrust_map.reshape(len(records), robot.nq, robot.nr),
        duration=s.duration,
    )


def scaled_scenario(s: Scenario, factor: float) -> Scenario:
    """``s`` with its task's motion time scaled by ``factor`` (> 0), the path unchanged.

    Uniform time scaling t → factor·t of the task's own timing: min_jerk ``duration``, circle and
    figure-eight ``speed / factor`` and ``ramp_time · factor``, waypoint ``times · factor``.
    ``hold_after`` is kept (holding still does not depend on the speed).
    """
    task = s.task
    edits: dict[str, Any]
    if isinstance(task, MinJerkTask):
        edits = {"task.duration": task.duration * factor}
    elif isinstance(task, CircleTask | FigureEightTask):
        edits = {"task.speed": task.speed / factor, "task.ramp_time": task.ramp_time * factor}
    else:
        edits = {"task.times": [t * factor for t in task.times]}
    return with_edits(s, edits, label=f" (time scale {factor:.6g})")
