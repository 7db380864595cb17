"""The trade-off between joint rating and rotor rating (both as common scales).

For a rotor scale t (every rotor's λ_max = t·m_i, m_i its current λ_max), the joint scale
s(t) = max_k min {s : |rnea_k − B_k λ|_j ≤ s·r_j, λ_min ≤ λ ≤ t·m} is the joint-rating answer
of :mod:`~dynarm_cli.design.sizing` with those rotors. Each step's optimum is a convex,
non-increasing function of t (a parametric LP in its right-hand side), so s(t) is too: every
point of the curve is Pareto-optimal until it flattens at t_sat, the smallest rotor scale that
reaches s_∞ (the joint scale with unbounded thrust). The curve runs from t_0 = max_i λ_min,i/m_i
(no thrust beyond the minimum) to t_sat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from dynarm_cli.design.lp import StepLP, solve_step_lps
from dynarm_cli.design.motion import PlannedMotion
from dynarm_cli.design.rotors import rotor_lp
from dynarm_cli.design.sizing import PRIORITY_SLACK, PRIORITY_SLACK_ABS, Reference
from dynarm_cli.design.verify import LimitCheck, check_limits
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.scenario import Scenario

__all__ = ["ParetoCurve", "ParetoPoint", "pareto_curve"]


@dataclass(frozen=True)
class ParetoPoint:
    """One point: rotors at ``rotor_scale`` t need joints at ``joint_scale`` s [-]; the step that
    sets s is at ``worst_time`` [s]; ``check`` is the re-plan at (s, t)."""

    rotor_scale: float
    joint_scale: float
    worst_time: float
    check: LimitCheck

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "rotor_scale": self.rotor_scale,
            "joint_scale": self.joint_scale,
            "worst_time": self.worst_time,
            "check": self.check.to_json(),
        }


@dataclass(frozen=True)
class ParetoCurve:
    """The curve s(t) (module docstring).

    Attributes:
        joint_reference_kind: r_j of the joint scale (``rated``, ``peak`` or ``absolute``).
        joint_reference: r_j per sized joint [N·m].
        rotor_reference: m_i per rotor [N] (the current λ_max).
        unlimited_joint_scale: s_∞ [-], the joint scale with unbounded thrust.
        saturation_rotor_scale: t_sat [-].
        points: the curve, by increasing t.
    """

    joint_reference_kind: str
    joint_reference: dict[str, float]
    rotor_reference: dict[str, float]
    unlimited_joint_scale: float
    saturation_rotor_scale: float
    points: tuple[ParetoPoint, ...]

    def joint_scale_at(self, rotor_scale: float) -> float:
        """s(t) by linear interpolation (flat beyond t_sat) [-]."""
        t = np.array([p.rotor_scale for p in self.points])
        s = np.array([p.joint_scale for p in self.points])
        return float(np.interp(rotor_scale, t, s))

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping."""
        return {
            "joint_reference_kind": self.joint_reference_kind,
            "joint_reference": self.joint_reference,
            "rotor_reference": self.rotor_reference,
            "unlimited_joint_scale": self.unlimited_joint_scale,
            "saturation_rotor_scale": self.saturation_rotor_scale,
            "points": [p.to_json() for p in self.points],
        }


def pareto_curve(
    s: Scenario,
    robot: RobotModel,
    motion: PlannedMotion,
    replan: PlannedMotion,
    reference: Reference = "rated",
    points: int = 12,
) -> ParetoCurve:
    """s(t) at ``points`` rotor scales from t_0 to t_sat (and at t = 1, today's rotors, when it
    lies between), each checked on ``replan``.

    Raises:
        ValueError: ``points`` < 2.
        InfeasibleDesignError: the vectoring joints' bounds cannot be met at some step.
    """
    if points < 2:
        raise ValueError("a Pareto curve needs at least 2 points")
    sized, fixed = list(robot.skeleton_idx), list(robot.vectoring_idx)
    current = robot.torque_peak if reference == "peak" else robot.torque_rated
    r = np.ones(robot.nq) if reference == "absolute" else current.copy()
    a = np.zeros(robot.nq)
    a[sized] = r[sized]
    c = np.zeros(robot.nq)
    c[fixed] = current[fixed]
    m = robot.thrust_max.copy()

    def joint_scale(t: float | None) -> tuple[float, float]:
        scale = np.zeros(robot.nr)
        upper = np.full(robot.nr, np.inf) if t is None else t * m
        sol = solve_step_lps(
            motion.rnea,
            motion.thrust_map,
            StepLP(a, c, robot.thrust_min, scale, upper),
            motion.times,
        )
        return float(sol.z.max()), float(motion.times[sol.worst_step])

    s_inf, _ = joint_scale(None)
    bound = c.copy()
    bound[sized] = s_inf * r[sized] * (1.0 + PRIORITY_SLACK) + PRIORITY_SLACK_ABS
    sat = solve_step_lps(motion.rnea, motion.thrust_map, rotor_lp(robot, bound, m), motion.times)
    t_sat = float(sat.z.max())
    t0 = float(np.max(np.where(m > 0, robot.thrust_min / np.where(m > 0, m, 1.0), 0.0)))
    curve = []
    grid = np.linspace(t0, max(t_sat, t0), points)
    if t0 < 1.0 < t_sat:  # today's rotors, exactly
        grid = np.sort(np.append(grid, 1.0))
    for t in grid:
        s_t, when = joint_scale(float(t))
        limits = c.copy()
        limits[sized] = s_t * r[sized]
        check = check_limits(s, robot, replan, limits, robot.thrust_min, float(t) * m)
        curve.append(ParetoPoint(float(t), s_t, when, check))
    return ParetoCurve(
        joint_reference_kind=reference,
        joint_reference={robot.joint_names[j]: float(r[j]) for j in sized},
        rotor_reference=dict(zip(robot.rotor_names, map(float, m), strict=True)),
        unlimited_joint_scale=s_inf,
        saturation_rotor_scale=t_sat,
        points=tuple(curve),
    )
