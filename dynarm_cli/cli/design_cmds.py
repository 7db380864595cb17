"""``dynarm size``: how strong joints and rotors must be, and how fast the task can go."""

from __future__ import annotations

import enum
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from dynarm_cli.cli.app import ScenarioArg, _load, app, default_out_dir

if TYPE_CHECKING:
    from dynarm_cli.design.report import SizeReport
    from dynarm_cli.design.verify import LimitCheck


class Reference(str, enum.Enum):
    """Reference of the joint common scale."""

    rated = "rated"
    peak = "peak"
    absolute = "absolute"


class LimitChoice(str, enum.Enum):
    """A joint torque limit set."""

    rated = "rated"
    peak = "peak"


def _names(value: str | None) -> tuple[str, ...]:
    return tuple(n.strip() for n in (value or "").split(",") if n.strip())


@app.command()
def size(
    scenario: ScenarioArg = None,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: out/<scenario name>/size]."),
    ] = None,
    reference: Annotated[
        Reference,
        typer.Option(
            "--reference",
            help="Joint common scale relative to the joints' rated or peak torque, or absolute "
            "(1 N·m: the smallest largest torque).",
        ),
    ] = Reference.rated,
    joint_priority: Annotated[
        str | None,
        typer.Option(
            "--joint-priority",
            metavar="<j1,j2,...>",
            help="Skeleton joints whose peak torque is minimised first, in order (the rest "
            "follow in robot order).",
        ),
    ] = None,
    rotor_joint_limits: Annotated[
        LimitChoice,
        typer.Option("--rotor-joint-limits", help="Joint limits the rotors are sized for."),
    ] = LimitChoice.rated,
    rotor_priority: Annotated[
        str | None,
        typer.Option(
            "--rotor-priority",
            metavar="<r1,r2,...>",
            help="Rotors whose peak thrust is minimised first, in order.",
        ),
    ] = None,
    pareto_points: Annotated[
        int,
        typer.Option(
            "--pareto-points", min=2, max=200, metavar="<n>", help="Points of the trade-off curve."
        ),
    ] = 12,
    fastest: Annotated[
        str,
        typer.Option(
            "--fastest",
            metavar="<sets>",
            help="Limit sets of the fastest-duration search: rated, peak, rated,peak or none.",
        ),
    ] = "rated,peak",
    tolerance: Annotated[
        float,
        typer.Option(
            "--tolerance",
            min=1e-6,
            max=0.1,
            metavar="<rel>",
            help="Relative bracket width of the bisection.",
        ),
    ] = 1e-3,
    fmt: Annotated[
        str,
        typer.Option(
            "--format", metavar="<formats>", help="Figure formats: png, pdf, svg, comma-separated."
        ),
    ] = "png,pdf",
) -> None:
    """Size the joints and rotors for a scenario's task, and find its fastest duration.

    Joint ratings without thrust, with hover thrust only and with the thrust helping (one
    common scale, and by priority); the rotor rating for given joint limits; the trade-off
    between the two (figure); the shortest duration within the rated and the peak limits.
    Every answer is checked by a re-plan with the scenario's ID at the answer. Writes size.json
    and pareto.<format> to out/<scenario name>/size/ unless -o is given (docs/design.md).
    """
    from dynarm_cli.design.report import (
        FIGURE_FORMATS,
        SizeOptions,
        size_scenario,
        write_size_outputs,
    )
    from dynarm_cli.errors import ScenarioError
    from dynarm_cli.pipeline.outputs import check_output

    formats = _names(fmt)
    bad = [f for f in formats if f not in FIGURE_FORMATS]
    if bad or not formats:
        raise ScenarioError(
            f"--format {fmt}: unknown format {', '.join(bad) or '(none)'} "
            f"(allowed: {', '.join(FIGURE_FORMATS)}, comma-separated)"
        )
    sets = () if fastest.strip() == "none" else _names(fastest)
    if not set(sets) <= {"rated", "peak"} or len(set(sets)) != len(sets):
        raise ScenarioError(
            f"--fastest {fastest}: allowed: rated, peak, rated,peak or none (each once)"
        )
    s = _load(scenario)
    out_dir = check_output(out if out is not None else default_out_dir(s.name, "size"), "dir")
    options = SizeOptions(
        reference=reference.value,
        joint_priority=_names(joint_priority),
        rotor_joint_limits=rotor_joint_limits.value,
        rotor_priority=_names(rotor_priority),
        pareto_points=pareto_points,
        fastest=sets,  # type: ignore[arg-type]
        rel_tol=tolerance,
    )
    chatty = sys.stderr.isatty()
    report = size_scenario(
        s, options, (lambda line: typer.echo(line, err=True)) if chatty else None
    )
    files = write_size_outputs(report, out_dir, formats)
    _print_report(report)
    for path in files:
        typer.echo(f"wrote {path}")


def _check_line(check: LimitCheck, what: str) -> str:
    ratio = max(check.torque_ratio.values())
    thrust = max(check.thrust_ratio.values()) if check.thrust_ratio else 0.0
    flagged = f"{check.flagged_steps}/{check.steps} steps flagged"
    if check.first_flagged_time is not None:
        flagged += f" (first at t = {check.first_flagged_time:.3f} s)"
    return (
        f"{what}: {flagged}, max residual {check.max_residual:.1e} N·m, "
        f"max |τ|/limit {ratio:.4f}, max λ/λ_max {thrust:.4f}"
    )


def _print_report(report: SizeReport) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    con = Console(highlight=False, soft_wrap=True)
    js = report.joints
    today = "rated" if js.reference_kind == "absolute" else js.reference_kind
    title = (
        f"{report.scenario_name}: joint ratings [N·m] ({report.steps} steps, "
        f"{report.duration:g} s): today ({today}), without thrust, hover thrust only, with "
        f"thrust (common scale of {js.reference_kind}), with thrust by priority"
    )
    table = Table(title=escape(title))
    labels = {
        "without_thrust": "without thrust",
        "hover_only": "hover only",
        "with_thrust": "with thrust",
        "with_thrust_priority": "with thrust, priority",
    }
    heads = {
        "without_thrust": "no thrust",
        "hover_only": "hover",
        "with_thrust": "thrust",
        "with_thrust_priority": "priority",
    }
    table.add_column("joint", no_wrap=True)
    table.add_column("today", justify="right")
    for answer in js.answers:
        table.add_column(heads[answer.label], justify="right")
    for name in js.joints:
        table.add_row(
            name,
            f"{js.current[name]:g}",
            *(f"{a.needed[name]:.3f}" for a in js.answers),
        )
    con.print(table)
    heavy = max(js.joints, key=lambda n: js.without_thrust.needed[n])
    con.print(
        f"{heavy} needs {js.without_thrust.needed[heavy]:.2f} N·m without thrust, "
        f"{js.hover_only.needed[heavy]:.2f} N·m with hover thrust only, "
        f"{js.with_thrust.needed[heavy]:.2f} N·m with it (common scale s = "
        f"{js.with_thrust.scale:.4g}, set at t = {js.with_thrust.worst_time:.3f} s by "
        f"{', '.join(js.with_thrust.binding) or '-'})"
    )
    con.print(f"priority order: {', '.join(js.priority)}")
    for answer in js.answers:
        con.print("  " + _check_line(answer.check, f"re-plan check, {labels[answer.label]}"))
    rs = report.rotors
    title = (
        f"rotor ratings λ_max [N] for the {rs.joint_limit_kind} joint limits"
        f" (common scale relative to {rs.reference_kind})"
    )
    if rs.common_scale is None or rs.by_priority is None:
        why = rs.unmeetable
        assert why is not None
        con.print(
            f"{title}: no rotor rating suffices, whatever the thrust: from t = "
            f"{why.first_time:.3f} s; worst at t = {why.time:.3f} s, where "
            f"{', '.join(why.joints) or 'the joints'} need {why.ratio:.3g} x their "
            f"{rs.joint_limit_kind} limits"
        )
    else:
        table = Table(title=escape(title))
        for col in ("rotor", "today", "common scale", "priority"):
            table.add_column(col, justify="left" if col == "rotor" else "right", no_wrap=True)
        for name in rs.reference:
            table.add_row(
                name,
                f"{rs.current[name]:g}",
                f"{rs.common_scale.needed[name]:.3f}",
                f"{rs.by_priority.needed[name]:.3f}",
            )
        con.print(table)
        con.print(
            f"common scale t = {rs.common_scale.scale:.4g}, set at t = "
            f"{rs.common_scale.worst_time:.3f} s; priority order: {', '.join(rs.priority)}"
        )
        con.print("  " + _check_line(rs.common_scale.check, "re-plan check, common scale"))
        con.print("  " + _check_line(rs.by_priority.check, "re-plan check, priority"))
    pc = report.pareto
    first, last = pc.points[0], pc.points[-1]
    flagged = sum(p.check.flagged_steps for p in pc.points)
    con.print(
        f"trade-off ({len(pc.points)} points): joint scale {first.joint_scale:.4g} at rotor "
        f"scale {first.rotor_scale:.3g}, down to {last.joint_scale:.4g} from rotor scale "
        f"{pc.saturation_rotor_scale:.4g}; today's rotors (t = 1): {pc.joint_scale_at(1.0):.4g}; "
        f"re-plan checks: {flagged} flagged steps in all"
    )
    for f in report.fastest:
        rotors = ""
        if f.binding_rotors_max:
            rotors += f", at max thrust: {', '.join(f.binding_rotors_max)}"
        if f.binding_rotors_min:
            rotors += f", at min thrust: {', '.join(f.binding_rotors_min)}"
        con.print(
            f"fastest within the {f.limit_set} limits: {f.motion_time:.4f} s "
            f"({f.factor:.4f} x {f.nominal_motion_time:g} s; {f.faster_motion_time:.4f} s is "
            f"infeasible); binds: {', '.join(f.binding_joints) or 'no joint'} at t = "
            f"{f.binding_time:.3f} s ({100 * f.binding_fraction:.0f} % of the motion){rotors}"
        )
        con.print("  " + _check_line(f.plan_at_answer, f"plan at {f.motion_time:.4f} s"))
        con.print("  " + _check_line(f.plan_faster, f"plan at {f.faster_motion_time:.4f} s"))
