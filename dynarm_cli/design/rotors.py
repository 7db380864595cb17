"""Rotor ratings for a scenario's fixed motion (``dynarm size``; docs/design.md).

The converse of the joint ratings (:mod:`~dynarm_cli.design.sizing`), for given joint bounds
R_j: per step min t s.t. |rnea − Bλ| ≤ R, λ_min ≤ λ ≤ t·m (m_i: the rotors' current λ_max, or
1 N), t* = max_k t_k; and by priority, the rotors' peak thrusts lexicographically. When no
thrust meets R at some step, the answer says where, by how much and which joints.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.design.lp import (
    ACTIVE_TOL,
    InfeasibleDesignError,
    StepLP,
    StepLPSolution,
    solve_step_lps,
)
from dynarm_cli.design.motion import PlannedMotion
from dynarm_cli.design.sizing import (
    PRIORITY_SLACK,
    PRIORITY_SLACK_ABS,
    names_map,
    priority_order,
)
from dynarm_cli.design.verify import LimitCheck, check_limits
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.scenario import Scenario

FloatArray = NDArray[np.float64]

__all__ = [
    "RotorRatings",
    "RotorSizing",
    "UnmeetableJointLimits",
    "rotor_lp",
    "size_rotors",
    "unmeetable_joint_limits",
]


@dataclass(frozen=True)
class RotorRatings:
    """One rotor answer: the λ_max each rotor needs [N].

    Attributes:
        label: ``common_scale`` or ``priority``.
        needed: λ_max per rotor [N].
        scale: the common scale t* [-] (``common_scale``), else None.
        worst_time: instant of the step that sets the answer [s].
        binding: the rotors at their bound there.
        check: the re-plan check at the answer.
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
class UnmeetableJointLimits:
    """Why no rotor rating suffices for some joint bounds, whatever the thrust (λ ≥ λ_min,
    unbounded above).

    Attributes:
        first_time: the first step where the bounds cannot be met [s].
        time: the step where they are missed most [s]; ``ratio`` [-]: there the joints need
            at least ``ratio`` x their bounds (all joints scaled together).
        joints: the joints at ``ratio`` x their bound in every optimum there (each cannot do
            better while the others keep ``ratio`` x theirs): the bottleneck.
    """

    first_time: float
    time: float
    ratio: float
    joints: tuple[str, ...]

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "first_time": self.first_time,
            "time": self.time,
            "ratio": self.ratio,
            "joints": list(self.joints),
        }


def unmeetable_joint_limits(
    robot: RobotModel, motion: PlannedMotion, joint_limits: FloatArray, first_step: int
) -> UnmeetableJointLimits:
    """Where and by how much the joints of ``motion`` miss ``joint_limits`` [N·m] with
    unbounded thrust: min over λ ≥ λ_min of max_j |τ_j| / limit_j = z at every step, its worst
    step, and there the joints that cannot go below z while the others stay within z x their
    bounds (a zero limit counts as 1e-9 N·m)."""
    limits = np.maximum(joint_limits, 1e-9)
    free = np.full(robot.nr, np.inf)
    no_scale = np.zeros(robot.nr)

    def lp(scale: FloatArray, fixed: FloatArray) -> StepLP:
        return StepLP(scale, fixed, robot.thrust_min, no_scale, free)

    sol = solve_step_lps(
        motion.rnea, motion.thrust_map, lp(limits, np.zeros(robot.nq)), motion.times
    )
    k = sol.worst_step
    z = float(sol.z[k])
    one = slice(k, k + 1)
    binding: list[str] = []
    for j, name in enumerate(robot.joint_names):
        scale = np.zeros(robot.nq)
        scale[j] = limits[j]
        fixed = z * limits * (1.0 + PRIORITY_SLACK) + PRIORITY_SLACK_ABS
        fixed[j] = 0.0
        alone = solve_step_lps(
            motion.rnea[one], motion.thrust_map[one], lp(scale, fixed), motion.times[one]
        )
        if alone.z[0] >= z * (1.0 - 1e-4):
            binding.append(name)
    return UnmeetableJointLimits(
        first_time=float(motion.times[first_step]),
        time=float(motion.times[k]),
        ratio=z,
        joints=tuple(binding),
    )


@dataclass(frozen=True)
class RotorSizing:
    """Rotor ratings for given joint bounds (module docstring).

    Attributes:
        joint_limits: the joint bounds R_j [N·m] (every joint).
        joint_limit_kind: where they come from (``rated``, ``peak`` or ``with_thrust``: the
            common-scale joint answer).
        reference_kind: ``current`` (m_i = the rotor's λ_max) or ``absolute`` (1 N).
        reference: m_i [N].
        thrust_min: λ_min [N] per rotor (kept).
        priority: the order of the lexicographic answer.
        common_scale, by_priority: the answers; ``None`` when no rotor rating suffices, and
        then ``unmeetable`` says where and why.
    """

    joint_limits: dict[str, float]
    joint_limit_kind: str
    reference_kind: str
    reference: dict[str, float]
    thrust_min: dict[str, float]
    current: dict[str, float]
    priority: tuple[str, ...]
    common_scale: RotorRatings | None
    by_priority: RotorRatings | None
    unmeetable: UnmeetableJointLimits | None = None

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "joint_limits": self.joint_limits,
            "joint_limit_kind": self.joint_limit_kind,
            "reference_kind": self.reference_kind,
            "reference": self.reference,
            "thrust_min": self.thrust_min,
            "current": self.current,
            "priority": list(self.priority),
            "common_scale": None if self.common_scale is None else self.common_scale.to_json(),
            "priority_answer": None if self.by_priority is None else self.by_priority.to_json(),
            "unmeetable": None if self.unmeetable is None else self.unmeetable.to_json(),
        }


def rotor_lp(robot: RobotModel, joint_limits: FloatArray, m: FloatArray) -> StepLP:
    """min t s.t. |τ| ≤ joint_limits, λ_min ≤ λ ≤ t·m."""
    z_min = float(np.max(np.where(m > 0, robot.thrust_min / np.where(m > 0, m, 1.0), 0.0)))
    return StepLP(
        np.zeros(robot.nq),
        joint_limits.copy(),
        robot.thrust_min.copy(),
        m.copy(),
        np.zeros(robot.nr),
        z_min=z_min,
    )


def size_rotors(
    s: Scenario,
    robot: RobotModel,
    motion: PlannedMotion,
    replan: PlannedMotion,
    joint_limits: FloatArray,
    joint_limit_kind: str,
    absolute: bool = False,
    priority: Sequence[str] = (),
) -> RotorSizing:
    """The smallest λ_max per rotor for the joint bounds ``joint_limits`` [N·m] (every joint).

    Args:
        absolute: m_i = 1 N (the smallest largest thrust) instead of the rotors' current λ_max.
        priority: rotors to minimise first, in order (the rest follow in robot order).

    When the joint bounds cannot be met at some step with any thrust, both answers are
    ``None`` and ``unmeetable`` names the step, the joints and by how much.

    Raises:
        DesignInputError: ``priority`` names an unknown rotor.
    """
    order = priority_order(priority, robot.rotor_names, "rotor")
    m = np.ones(robot.nr) if absolute else robot.thrust_max.copy()
    common_info = dict(
        joint_limits=names_map(robot.joint_names, joint_limits),
        joint_limit_kind=joint_limit_kind,
        reference_kind="absolute" if absolute else "current",
        reference=names_map(robot.rotor_names, m),
        thrust_min=names_map(robot.rotor_names, robot.thrust_min),
        current=names_map(robot.rotor_names, robot.thrust_max),
        priority=order,
    )
    try:
        sol = solve_step_lps(
            motion.rnea, motion.thrust_map, rotor_lp(robot, joint_limits, m), motion.times
        )
    except InfeasibleDesignError as exc:
        return RotorSizing(
            **common_info,  # type: ignore[arg-type]
            common_scale=None,
            by_priority=None,
            unmeetable=unmeetable_joint_limits(robot, motion, joint_limits, exc.step),
        )
    t = float(sol.z.max())
    k = sol.worst_step
    needed = t * m
    tol = ACTIVE_TOL * np.maximum(1.0, needed)
    common = RotorRatings(
        label="common_scale",
        needed=names_map(robot.rotor_names, needed),
        scale=t,
        worst_time=float(motion.times[k]),
        binding=tuple(
            n
            for n, v, b, e in zip(robot.rotor_names, sol.thrust[k], needed, tol, strict=True)
            if v >= b - e
        ),
        check=check_limits(s, robot, replan, joint_limits, robot.thrust_min, needed),
    )
    # Lexicographic: minimise rotor p_1's peak thrust (others unbounded), then p_2's, ...
    upper = np.full(robot.nr, np.inf)
    peaks = np.zeros(robot.nr)
    last: StepLPSolution | None = None
    for name in order:
        i = robot.rotor_names.index(name)
        scale = np.zeros(robot.nr)
        scale[i] = 1.0
        fixed = upper.copy()
        fixed[i] = 0.0
        lp = StepLP(
            np.zeros(robot.nq),
            joint_limits.copy(),
            robot.thrust_min.copy(),
            scale,
            fixed,
            z_min=float(robot.thrust_min[i]),
        )
        last = solve_step_lps(motion.rnea, motion.thrust_map, lp, motion.times)
        peaks[i] = float(last.z.max())
        upper[i] = peaks[i] * (1.0 + PRIORITY_SLACK) + PRIORITY_SLACK_ABS
    assert last is not None
    i0 = robot.rotor_names.index(order[0])
    k0 = int(np.argmax(last.thrust[:, i0]))
    by_priority = RotorRatings(
        label="priority",
        needed=names_map(robot.rotor_names, peaks),
        scale=None,
        worst_time=float(motion.times[k0]),
        binding=tuple(
            n
            for n, v, b in zip(robot.rotor_names, last.thrust[k0], upper, strict=True)
            if v >= b - ACTIVE_TOL * max(1.0, b)
        ),
        check=check_limits(s, robot, replan, joint_limits, robot.thrust_min, upper),
    )
    return RotorSizing(
        **common_info,  # type: ignore[arg-type]
        common_scale=common,
        by_priority=by_priority,
    )
