"""Joint and rotor ratings for a scenario's fixed motion (``dynarm size``; docs/design.md).

Joint ratings (the skeleton joints; the thrust-vectoring joints keep their own ratings as fixed
bounds), four answers:

* **without thrust** (λ = 0): joint j needs max_k |rnea_k,j|;
* **hover only**: λ_k = λ_hover(q_k), the thrust the scenario's ID (eqs. 3, 4, 6: its W1, W2
  and thrust limits, no torque limits) gives for the static load g(q_k) = rnea(q_k, 0, 0), i.e.
  the thrust of the Table I ``quasi_static`` controller; joint j needs max_k |rnea_k,j − B_k,j λ_k|;
* **with thrust, common scale**: per step min s s.t. |rnea − Bλ|_j ≤ s·r_j, λ within its
  limits; s* = max_k s_k; joint j needs s*·r_j (r_j: the joints' current ratings, or 1 N·m);
* **with thrust, by priority**: lexicographic peaks; joint p_1's peak is minimised first (the
  other sized joints free), then joint p_2's with |τ_p1| ≤ P_1 at every step, and so on.

Rotor ratings, the converse, are in :mod:`~dynarm_cli.design.rotors`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.control.id_qp import TorqueThrustID
from dynarm_cli.control.id_result import IDLimits
from dynarm_cli.design.lp import ACTIVE_TOL, StepLP, StepLPSolution, solve_step_lps
from dynarm_cli.design.motion import PlannedMotion
from dynarm_cli.design.verify import LimitCheck, check_fixed_thrust, check_limits
from dynarm_cli.errors import DynarmError
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.build import id_weights
from dynarm_cli.scenario import Scenario

FloatArray = NDArray[np.float64]
Reference = Literal["rated", "peak", "absolute"]

__all__ = [
    "JointRatings",
    "JointSizing",
    "Reference",
    "hover_thrust_schedule",
    "names_map",
    "priority_order",
    "size_joints",
]

#: Slack kept on a higher-priority peak when the next one is minimised [-] (relative), so that
#: HiGHS's tolerance does not make the next stage infeasible.
PRIORITY_SLACK = 1e-6
#: The same, absolute [N·m] or [N].
PRIORITY_SLACK_ABS = 1e-6


class DesignInputError(DynarmError):
    """A design option names an unknown joint or rotor, or repeats one."""


def priority_order(given: Sequence[str], names: Sequence[str], what: str) -> tuple[str, ...]:
    """The names in ``given`` first (in that order), then the others in ``names`` order.

    Raises:
        DesignInputError: an unknown or repeated name.
    """
    seen: list[str] = []
    for name in given:
        if name not in names:
            raise DesignInputError(
                f"--{what}-priority: unknown {what} {name!r} (allowed: {', '.join(names)})"
            )
        if name in seen:
            raise DesignInputError(f"--{what}-priority: {what} {name!r} listed twice")
        seen.append(name)
    return tuple(seen) + tuple(n for n in names if n not in seen)


@dataclass(frozen=True)
class JointRatings:
    """One answer: the torque rating each sized joint needs.

    Attributes:
        label: which answer (``without_thrust``, ``hover_only``, ``with_thrust``,
            ``with_thrust_priority``).
        needed: rating per sized joint [N·m].
        scale: the common scale s* [-] (``with_thrust``), else None.
        worst_time: instant of the step that sets the answer [s] (the common scale's, or the
            largest ratio needed/reference).
        binding: the joints at their bound at that step.
        check: the re-plan check at the answer (:mod:`~dynarm_cli.design.verify`).
    """

    label: str
    needed: dict[str, float]
    scale: float | None
    worst_time: float
    binding: tuple[str, ...]
    check: LimitCheck

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "label": self.label,
            "needed": self.needed,
            "scale": self.scale,
            "worst_time": self.worst_time,
            "binding": list(self.binding),
            "check": self.check.to_json(),
        }


@dataclass(frozen=True)
class JointSizing:
    """Joint ratings of a motion (module docstring).

    Attributes:
        joints: the sized (skeleton) joints.
        reference_kind: ``rated``, ``peak`` (r_j = the joint's current rating) or ``absolute``
            (r_j = 1 N·m).
        reference: r_j per sized joint [N·m].
        current: the joints' current rating of ``reference_kind`` (rated for absolute) [N·m].
        fixed_joints: the vectoring joints' fixed bounds [N·m].
        thrust_min, thrust_max: the thrust limits used [N] per rotor.
        priority: the order of the lexicographic answer.
    """

    joints: tuple[str, ...]
    reference_kind: str
    reference: dict[str, float]
    current: dict[str, float]
    fixed_joints: dict[str, float]
    thrust_min: dict[str, float]
    thrust_max: dict[str, float]
    priority: tuple[str, ...]
    without_thrust: JointRatings
    hover_only: JointRatings
    with_thrust: JointRatings
    with_thrust_priority: JointRatings

    @property
    def answers(self) -> tuple[JointRatings, ...]:
        """The four answers, in table order."""
        return (self.without_thrust, self.hover_only, self.with_thrust, self.with_thrust_priority)

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "joints": list(self.joints),
            "reference_kind": self.reference_kind,
            "reference": self.reference,
            "current": self.current,
            "fixed_joints": self.fixed_joints,
            "thrust_min": self.thrust_min,
            "thrust_max": self.thrust_max,
            "priority": list(self.priority),
            **{a.label: a.to_json() for a in self.answers},
        }


def names_map(names: Sequence[str], values: FloatArray) -> dict[str, float]:
    """``{name: float(value)}`` over matching sequences."""
    return {n: float(v) for n, v in zip(names, values, strict=True)}


def _reference(robot: RobotModel, kind: Reference) -> tuple[FloatArray, FloatArray]:
    """(r over all joints, the current limits of the matching set) [N·m]."""
    current = robot.torque_peak if kind == "peak" else robot.torque_rated
    r = np.ones(robot.nq) if kind == "absolute" else current.copy()
    return r, current.copy()


def hover_thrust_schedule(s: Scenario, robot: RobotModel, motion: PlannedMotion) -> FloatArray:
    """λ_hover(q_k) [N] (N, Nr): the scenario's ID (its W1, W2, thrust limits, no torque
    limits) for the static load g(q_k) of every step."""
    free = np.full(robot.nq, 1e9)
    ident = TorqueThrustID(
        robot,
        id_weights(s, robot),
        IDLimits(-free, free, robot.thrust_min.copy(), robot.thrust_max.copy()),
        form=s.id.form,
        solver=s.id.solver,
        options=dict(s.id.solver_options),
        on_infeasible="least_violation",
    )
    return ident.solve_batch(motion.static, motion.thrust_map, motion.times).thrust


def _binding(
    tau_row: FloatArray, bound: FloatArray, idx: Sequence[int], names: Sequence[str]
) -> tuple[str, ...]:
    return tuple(
        names[j] for j in idx if abs(tau_row[j]) >= bound[j] - ACTIVE_TOL * max(1.0, bound[j])
    )


def _peak_answer(
    label: str,
    tau: FloatArray,
    sized: Sequence[int],
    r: FloatArray,
    robot: RobotModel,
    motion: PlannedMotion,
    check: LimitCheck,
) -> JointRatings:
    """Per-joint peaks |τ| over the steps as an answer (no common scale)."""
    peaks = np.abs(tau).max(axis=0)
    ratio = np.abs(tau[:, sized]) / r[sized]
    k = int(np.argmax(ratio.max(axis=1)))
    return JointRatings(
        label=label,
        needed=names_map([robot.joint_names[j] for j in sized], peaks[sized]),
        scale=None,
        worst_time=float(motion.times[k]),
        binding=_binding(tau[k], peaks, sized, robot.joint_names),
        check=check,
    )


def size_joints(
    s: Scenario,
    robot: RobotModel,
    motion: PlannedMotion,
    replan: PlannedMotion,
    reference: Reference = "rated",
    priority: Sequence[str] = (),
) -> JointSizing:
    """The four joint-rating answers of ``motion`` (module docstring), each checked on ``replan``.

    Args:
        s: the scenario (its ID weights and backend for hover-only and the checks).
        robot: its robot.
        motion: the planned motion (:func:`~dynarm_cli.design.motion.plan_motion`).
        replan: an independent re-plan of it, for the checks.
        reference: r_j of the common scale: the joints' ``rated`` or ``peak`` ratings, or
            ``absolute`` (1 N·m: the smallest largest torque); the vectoring joints are held to
            their rated (``peak``: peak) ratings.
        priority: sized joints to minimise first, in order (the rest follow in robot order).

    Raises:
        DesignInputError: ``priority`` names an unknown joint.
        InfeasibleDesignError: the vectoring joints' bounds cannot be met at some step.
    """
    names = robot.joint_names
    sized = [int(j) for j in robot.skeleton_idx]
    fixed = [int(j) for j in robot.vectoring_idx]
    order = priority_order(priority, robot.skeleton_joints, "joint")
    r, current = _reference(robot, reference)
    lo, hi = robot.thrust_min.copy(), robot.thrust_max.copy()
    fixed_bound = np.full(robot.nq, np.inf)
    fixed_bound[fixed] = current[fixed]

    def joint_lp(scale_idx: Sequence[int], scale: FloatArray, bounds: FloatArray) -> StepLP:
        a = np.zeros(robot.nq)
        a[list(scale_idx)] = scale[list(scale_idx)]
        c = bounds.copy()
        c[list(scale_idx)] = 0.0
        return StepLP(a, c, lo, np.zeros(robot.nr), hi)

    def answer_limits(needed: FloatArray) -> FloatArray:
        out = fixed_bound.copy()
        out[sized] = needed
        return out

    # Without thrust: τ = rnea.
    zero = np.zeros(robot.nr)
    no_thrust = np.abs(motion.rnea).max(axis=0)
    without = _peak_answer(
        "without_thrust",
        motion.rnea,
        sized,
        r,
        robot,
        motion,
        check_limits(s, robot, replan, answer_limits(no_thrust[sized]), zero, zero),
    )
    # Hover only.
    hover = hover_thrust_schedule(s, robot, motion)
    tau_hover = motion.rnea - np.einsum("kjr,kr->kj", motion.thrust_map, hover)
    hover_replan = hover_thrust_schedule(s, robot, replan)
    hover_answer = _peak_answer(
        "hover_only",
        tau_hover,
        sized,
        r,
        robot,
        motion,
        check_fixed_thrust(
            robot,
            replan,
            hover_replan,
            answer_limits(np.abs(tau_hover).max(axis=0)[sized]),
        ),
    )
    # With thrust, one common scale.
    sol = solve_step_lps(
        motion.rnea, motion.thrust_map, joint_lp(sized, r, fixed_bound), motion.times
    )
    scale = float(sol.z.max())
    k = sol.worst_step
    needed = scale * r
    with_thrust = JointRatings(
        label="with_thrust",
        needed=names_map([names[j] for j in sized], needed[sized]),
        scale=scale,
        worst_time=float(motion.times[k]),
        binding=_binding(sol.tau[k], needed, sized, names),
        check=check_limits(s, robot, replan, answer_limits(needed[sized]), lo, hi),
    )
    # With thrust, lexicographic peaks.
    unit = np.ones(robot.nq)
    bounds = fixed_bound.copy()  # the sized joints not yet minimised are free (inf)
    peaks = np.zeros(robot.nq)
    last: StepLPSolution | None = None
    for name in order:
        j = robot.index[name]
        last = solve_step_lps(
            motion.rnea, motion.thrust_map, joint_lp([j], unit, bounds), motion.times
        )
        peaks[j] = float(last.z.max())
        bounds[j] = peaks[j] * (1.0 + PRIORITY_SLACK) + PRIORITY_SLACK_ABS
    assert last is not None  # a robot has at least one skeleton joint
    first = robot.index[order[0]]
    k0 = int(np.argmax(np.abs(last.tau[:, first])))
    with_priority = JointRatings(
        label="with_thrust_priority",
        needed=names_map([names[j] for j in sized], peaks[sized]),
        scale=None,
        worst_time=float(motion.times[k0]),
        binding=_binding(
            last.tau[k0], peaks * (1.0 + PRIORITY_SLACK) + PRIORITY_SLACK_ABS, sized, names
        ),
        check=check_limits(s, robot, replan, answer_limits(bounds[sized]), lo, hi),
    )
    return JointSizing(
        joints=tuple(names[j] for j in sized),
        reference_kind=reference,
        reference=names_map([names[j] for j in sized], r[sized]),
        current=names_map([names[j] for j in sized], current[sized]),
        fixed_joints=names_map([names[j] for j in fixed], current[fixed]),
        thrust_min=names_map(robot.rotor_names, lo),
        thrust_max=names_map(robot.rotor_names, hi),
        priority=order,
        without_thrust=without,
        hover_only=hover_answer,
        with_thrust=with_thrust,
        with_thrust_priority=with_priority,
    )
