"""``dynarm size`` as one call: every answer for a scenario, and its files (``size.json``, figure).

:func:`size_scenario` plans the scenario once for the answers and once more for their checks
(:mod:`~dynarm_cli.design.verify`), then computes the joint ratings, the rotor ratings, the
Pareto curve and the fastest durations; :func:`write_size_outputs` writes them atomically.
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli import __version__
from dynarm_cli.design.fastest import FastestDuration, fastest_duration
from dynarm_cli.design.motion import plan_motion
from dynarm_cli.design.pareto import ParetoCurve, pareto_curve
from dynarm_cli.design.rotors import RotorSizing, size_rotors
from dynarm_cli.design.sizing import JointSizing, Reference, size_joints
from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.model.robot import LimitSet
from dynarm_cli.pipeline.build import load_robot
from dynarm_cli.pipeline.limits import check_run_size
from dynarm_cli.scenario import Scenario

if TYPE_CHECKING:
    from matplotlib.figure import Figure

__all__ = [
    "SIZE_JSON",
    "SizeOptions",
    "SizeReport",
    "size_figure",
    "size_scenario",
    "write_size_outputs",
]

SIZE_JSON = "size.json"
FIGURE_STEM = "pareto"
FIGURE_FORMATS = ("png", "pdf", "svg")


@dataclass(frozen=True)
class SizeOptions:
    """What ``dynarm size`` computes.

    Attributes:
        reference: r_j of the joint common scale (``rated``, ``peak``, ``absolute``: 1 N·m).
        joint_priority: sized joints minimised first in the priority answer.
        rotor_joint_limits: the joint bounds the rotors are sized for (``rated`` or ``peak``).
        rotor_absolute: size rotors on 1 N instead of their current λ_max.
        rotor_priority: rotors minimised first in the priority answer.
        pareto_points: points of the trade-off curve (>= 2).
        fastest: the limit sets of the fastest-duration search (empty: none).
        rel_tol: the bisection's relative bracket width [-].
    """

    reference: Reference = "rated"
    joint_priority: tuple[str, ...] = ()
    rotor_joint_limits: LimitSet = "rated"
    rotor_absolute: bool = False
    rotor_priority: tuple[str, ...] = ()
    pareto_points: int = 12
    fastest: tuple[LimitSet, ...] = ("rated", "peak")
    rel_tol: float = 1e-3


@dataclass(frozen=True)
class SizeReport:
    """Every answer of ``dynarm size`` for one scenario."""

    scenario_name: str
    robot_name: str
    source: str
    steps: int
    duration: float  # [s]
    joints: JointSizing
    rotors: RotorSizing
    pareto: ParetoCurve
    fastest: tuple[FastestDuration, ...]

    def to_json(self) -> dict[str, object]:
        """JSON-ready mapping (``size.json``)."""
        return {
            "dynarm": __version__,
            "scenario_name": self.scenario_name,
            "robot_name": self.robot_name,
            "source": self.source,
            "steps": self.steps,
            "duration": self.duration,
            "joints": self.joints.to_json(),
            "rotors": self.rotors.to_json(),
            "pareto": self.pareto.to_json(),
            "fastest": [f.to_json() for f in self.fastest],
        }


def size_scenario(
    s: Scenario, options: SizeOptions, progress: Callable[[str], None] | None = None
) -> SizeReport:
    """Every answer of ``dynarm size`` for ``s`` (module docstring).

    Raises:
        the pipeline's errors, :class:`~dynarm_cli.design.sizing.DesignInputError`,
        :class:`~dynarm_cli.design.lp.InfeasibleDesignError`,
        :class:`~dynarm_cli.design.fastest.NoFeasibleDurationError`.
    """

    def say(line: str) -> None:
        if progress is not None:
            progress(line)

    check_run_size(s)
    robot = load_robot(s)
    say("planning")
    motion = plan_motion(s, robot)
    replan = plan_motion(s, robot)
    say("joint ratings")
    joints = size_joints(s, robot, motion, replan, options.reference, options.joint_priority)
    say("rotor ratings")
    _, limits = robot.torque_limits(options.rotor_joint_limits)
    rotors = size_rotors(
        s,
        robot,
        motion,
        replan,
        limits,
        options.rotor_joint_limits,
        options.rotor_absolute,
        options.rotor_priority,
    )
    say("trade-off")
    pareto = pareto_curve(s, robot, motion, replan, options.reference, options.pareto_points)
    fastest = tuple(
        fastest_duration(s, robot, limit_set, options.rel_tol, progress=progress)
        for limit_set in options.fastest
    )
    return SizeReport(
        scenario_name=s.name,
        robot_name=robot.name,
        source=s.source,
        steps=motion.steps,
        duration=motion.duration,
        joints=joints,
        rotors=rotors,
        pareto=pareto,
        fastest=fastest,
    )


def size_figure(report: SizeReport) -> Figure:
    """The Pareto curve: joint scale s against rotor scale t, with today's robot marked."""
    from matplotlib.figure import Figure

    curve = report.pareto
    fig = Figure(figsize=(6.4, 4.4), layout="constrained")
    ax = fig.subplots()
    t = np.array([p.rotor_scale for p in curve.points])
    s = np.array([p.joint_scale for p in curve.points])
    ax.plot(t, s, "o-", color="C0", ms=4, label="smallest joint scale for the rotors")
    t_now = 1.0
    s_now = curve.joint_scale_at(t_now)
    ax.plot([t_now], [s_now], "*", color="C2", ms=12, label=f"today's rotors: s = {s_now:.3g}")
    ax.axhline(curve.unlimited_joint_scale, color="0.6", lw=0.8, ls="--", label="unlimited thrust")
    if curve.joint_reference_kind != "absolute":
        ax.axhline(
            1.0, color="C3", lw=0.8, ls=":", label=f"today's joints ({curve.joint_reference_kind})"
        )
    ref_j = sorted(set(curve.joint_reference.values()))
    ref_r = sorted(set(curve.rotor_reference.values()))
    unit_j = (
        "1 N·m"
        if curve.joint_reference_kind == "absolute"
        else (f"{curve.joint_reference_kind} torque ({', '.join(f'{v:g}' for v in ref_j)} N·m)")
    )
    ax.set(
        xlabel=f"rotor scale t: λ_max = t × today's ({', '.join(f'{v:g}' for v in ref_r)} N)",
        ylabel=f"joint scale s: rating = s × {unit_j}",
        xlim=(0.0, max(1.1, 1.05 * float(t.max()))),
        ylim=(0.0, None),
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle(f"dynarm size {report.scenario_name}: joint vs rotor rating", fontsize=10)
    return fig


def write_size_outputs(
    report: SizeReport, out_dir: Path, formats: Sequence[str] = ("png", "pdf")
) -> list[Path]:
    """Write the figure(s) ``pareto.<fmt>`` and ``size.json`` into ``out_dir``, each atomically.

    Raises:
        ValueError: an unknown format (allowed: :data:`FIGURE_FORMATS`).
        OutputWriteError / OutputPathError: see :func:`~dynarm_cli.log.atomic.atomic_write`.
    """
    bad = [f for f in formats if f not in FIGURE_FORMATS]
    if bad:
        raise ValueError(f"unknown figure format {bad[0]!r}")
    out_dir = Path(out_dir)
    written: list[Path] = []
    fig = size_figure(report)
    for kind in formats:
        path = out_dir / f"{FIGURE_STEM}.{kind}"
        with atomic_write(path) as tmp:
            fig.savefig(tmp, format=kind, metadata={"Date": None} if kind == "svg" else None)
        written.append(path)
    path = out_dir / SIZE_JSON
    with atomic_write(path) as tmp:
        text = json.dumps(report.to_json(), indent=2, allow_nan=False, ensure_ascii=False)
        tmp.write_text(text + "\n", encoding="utf-8")
    written.append(path)
    return written
