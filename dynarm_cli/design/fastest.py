"""The shortest duration of a scenario's task within the joint and thrust limits (bisection).

The task's own time profile is scaled uniformly, t → c·t (:func:`~dynarm_cli.design.motion.scaled_scenario`:
the path and the shape of its speed profile stay, the motion time becomes c·T). A duration is
*feasible* when at every step of the real plan at that duration some λ within the thrust limits
keeps every joint (skeleton and vectoring) within the torque limit set (``rated`` or ``peak``):
the per-step LP of :mod:`~dynarm_cli.design.lp` with z = max_j |τ_j| / limit_j gives
max_k z_k ≤ 1.

Under uniform scaling the load of a step is affine in u = 1/c² (τ = g(q) + u·h(q, q', q''),
with q' and q'' the path derivatives), and the set of u for which some λ meets the limits is
convex and contains 0 when the postures can be held still; so feasibility is monotone in the
duration (up to the sampling of the steps at the control rate) and bisection finds the bound.
The answer is the bracket's feasible end; both ends are then planned with ``dynarm plan``'s
pipeline (:func:`~dynarm_cli.pipeline.plan.run_plan`, the scenario's ID QP at that limit set): the
answer must have no flagged step, the faster end must have some.

toppra is not used: its constraints are functions of (q, q̇, q̈) only, while here the thrust λ
is a decision variable of every step (the feasible torques are a projection that toppra's
canonical linear form does not take), and the question is the task's own time profile, scaled.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.design.lp import StepLP, StepLPSolution, solve_step_lps
from dynarm_cli.design.motion import PlannedMotion, plan_motion, scaled_scenario
from dynarm_cli.design.verify import LimitCheck, check_plan_records
from dynarm_cli.errors import DynarmError
from dynarm_cli.log.records import StepRecord
from dynarm_cli.model.robot import LimitSet, RobotModel
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.scenario import Scenario, with_edits
from dynarm_cli.scenario.schema import MAX_DURATION_S

FloatArray = NDArray[np.float64]

__all__ = ["FastestDuration", "NoFeasibleDurationError", "fastest_duration"]

#: A joint or rotor counts as binding at the answer within this of its limit [-] (relative).
BINDING_TOL = 1e-3


class NoFeasibleDurationError(DynarmError):
    """No duration (or every duration) of the task's path is feasible within the limits."""


@dataclass(frozen=True)
class FastestDuration:
    """The shortest feasible motion time of the task for one limit set.

    Attributes:
        limit_set: ``rated`` or ``peak`` joint torques (the thrust limits are the robot's).
        nominal_motion_time: the scenario's motion time T [s] (without ``hold_after``).
        motion_time: the answer, c·T [s]: the feasible end of the final bracket.
        faster_motion_time: the infeasible end of the bracket [s].
        factor: c [-] (< 1: faster than the scenario).
        evaluations: plans + LPs run by the search.
        load_ratio: max_k z_k at the answer [-] (≤ 1).
        binding_time: the step of the answer where the limit binds [s], and ``binding_fraction``
            its fraction of the motion time [-].
        binding_joints: joints at their limit there; ``binding_rotors_max`` / ``_min``: rotors
            at their thrust limits there.
        plan_at_answer: the plan at the answer with the limit set (no flagged step).
        plan_faster: the plan at the faster end (flagged steps > 0).
    """

    limit_set: str
    nominal_motion_time: float
    motion_time: float
    faster_motion_time: float
    factor: float
    evaluations: int
    load_ratio: float
    binding_time: float
    binding_fraction: float
    binding_joints: tuple[str, ...]
    binding_rotors_max: tuple[str, ...]
    binding_rotors_min: tuple[str, ...]
    plan_at_answer: LimitCheck
    plan_faster: LimitCheck

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "limit_set": self.limit_set,
            "nominal_motion_time": self.nominal_motion_time,
            "motion_time": self.motion_time,
            "faster_motion_time": self.faster_motion_time,
            "factor": self.factor,
            "evaluations": self.evaluations,
            "load_ratio": self.load_ratio,
            "binding_time": self.binding_time,
            "binding_fraction": self.binding_fraction,
            "binding_joints": list(self.binding_joints),
            "binding_rotors_max": list(self.binding_rotors_max),
            "binding_rotors_min": list(self.binding_rotors_min),
            "plan_at_answer": self.plan_at_answer.to_json(),
            "plan_faster": self.plan_faster.to_json(),
        }


def limit_lp(robot: RobotModel, limit_set: LimitSet) -> StepLP:
    """z = max_j |τ_j| / limit_j over every joint, λ within the robot's thrust limits."""
    _, hi = robot.torque_limits(limit_set)
    return StepLP(
        hi.copy(),
        np.zeros(robot.nq),
        robot.thrust_min.copy(),
        np.zeros(robot.nr),
        robot.thrust_max.copy(),
    )


def _plan_check(s: Scenario, robot: RobotModel, limit_set: LimitSet) -> LimitCheck:
    records: list[StepRecord] = []
    checked = with_edits(
        s, {"id.torque_limits": limit_set, "id.on_infeasible": "least_violation"}, label=" (size)"
    )
    run_plan(checked, records.append)
    return check_plan_records(robot, records, robot.torque_limits(limit_set)[1], robot.thrust_max)


def fastest_duration(
    s: Scenario,
    robot: RobotModel,
    limit_set: LimitSet,
    rel_tol: float = 1e-3,
    min_factor: float = 1e-3,
    progress: Callable[[str], None] | None = None,
) -> FastestDuration:
    """The shortest motion time of the task within ``limit_set`` (module docstring).

    Args:
        rel_tol: bracket width at which the bisection stops, relative to the answer [-].
        min_factor: the smallest factor c tried [-].
        progress: called with a line per evaluation.

    Raises:
        NoFeasibleDurationError: the postures of the path cannot be held still within the
            limits (no duration is feasible), or even c = ``min_factor`` is feasible.
    """
    lp = limit_lp(robot, limit_set)
    nominal = s.task.motion_time()
    evaluations = 0
    cache: dict[float, tuple[PlannedMotion, StepLPSolution]] = {}

    def evaluate(c: float) -> tuple[bool, PlannedMotion, StepLPSolution]:
        nonlocal evaluations
        if c not in cache:
            evaluations += 1
            motion = plan_motion(scaled_scenario(s, c), robot)
            cache[c] = (motion, solve_step_lps(motion.rnea, motion.thrust_map, lp, motion.times))
            if progress is not None:
                progress(
                    f"{limit_set}: motion time {c * nominal:.4f} s, load {cache[c][1].z.max():.4f}"
                )
        motion, sol = cache[c]
        return bool(sol.z.max() <= 1.0), motion, sol

    # Holding still (c → ∞) must be feasible, else no duration is.
    base = plan_motion(s, robot)
    static = solve_step_lps(base.static, base.thrust_map, lp, base.times)
    if static.z.max() > 1.0:
        k = static.worst_step
        raise NoFeasibleDurationError(
            f"{s.source}: no duration is feasible within the {limit_set} limits: holding the "
            f"posture of t = {base.times[k]:.4f} s still already needs {static.z.max():.4g} x "
            "the limits"
        )
    feasible, *_ = evaluate(1.0)
    if feasible:
        hi, lo = 1.0, 0.5
        while evaluate(lo)[0]:
            hi, lo = lo, lo / 2.0
            if lo < min_factor:
                raise NoFeasibleDurationError(
                    f"{s.source}: the task is feasible within the {limit_set} limits even at "
                    f"{hi * nominal:.4g} s ({hi:.3g} x its motion time); no shorter bound searched"
                )
    else:
        lo, hi = 1.0, 2.0
        while not evaluate(hi)[0]:
            lo, hi = hi, hi * 2.0
            if hi * nominal + s.task.hold_after > MAX_DURATION_S:  # pragma: no cover - static ok
                raise NoFeasibleDurationError(
                    f"{s.source}: not feasible within the {limit_set} limits at any motion time "
                    f"up to {MAX_DURATION_S:g} s"
                )
    while hi - lo > rel_tol * hi:
        mid = 0.5 * (lo + hi)
        if evaluate(mid)[0]:
            hi = mid
        else:
            lo = mid
    _, motion, sol = evaluate(hi)
    k = sol.worst_step
    _, limit = robot.torque_limits(limit_set)
    tau, thrust = sol.tau[k], sol.thrust[k]
    z = float(sol.z.max())
    joints = tuple(
        n
        for n, t, b in zip(robot.joint_names, tau, limit, strict=True)
        if abs(t) >= (z - BINDING_TOL) * b
    )
    at_max = tuple(
        n
        for n, v, b in zip(robot.rotor_names, thrust, robot.thrust_max, strict=True)
        if v >= b * (1.0 - BINDING_TOL)
    )
    at_min = tuple(
        n
        for n, v, b in zip(robot.rotor_names, thrust, robot.thrust_min, strict=True)
        if v <= b + BINDING_TOL * max(1.0, abs(b))
    )
    motion_time = hi * nominal
    return FastestDuration(
        limit_set=limit_set,
        nominal_motion_time=nominal,
        motion_time=motion_time,
        faster_motion_time=lo * nominal,
        factor=hi,
        evaluations=evaluations,
        load_ratio=z,
        binding_time=float(motion.times[k]),
        binding_fraction=float(motion.times[k] / motion_time),
        binding_joints=joints,
        binding_rotors_max=at_max,
        binding_rotors_min=at_min,
        plan_at_answer=_plan_check(scaled_scenario(s, hi), robot, limit_set),
        plan_faster=_plan_check(scaled_scenario(s, lo), robot, limit_set),
    )
