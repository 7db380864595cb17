"""``dynarm plan``, ``dynarm simulate`` and ``dynarm run``: scenarios into logs and reports."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from dynarm_cli.cli.app import (
    Case,
    Controller,
    Form,
    ScenarioArg,
    _formats,
    _load,
    _progress,
    _write_report,
    app,
    default_out_dir,
)


@app.command()
def plan(
    scenario: ScenarioArg = None,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: out/<scenario name>/plan]."),
    ] = None,
    solver: Annotated[
        str | None,
        typer.Option(
            "--solver",
            metavar="<name>",
            help="QP backend (any installed one, see 'dynarm solvers').",
        ),
    ] = None,
    case: Annotated[Case | None, typer.Option("--case", help="Table III weight case.")] = None,
    form: Annotated[Form | None, typer.Option("--form", help="ID QP form.")] = None,
) -> None:
    """Plan joint torque and thrust for a scenario's task.

    Writes plan.mcap and summary.json to out/<scenario name>/plan/ unless -o is given, so a
    simulation of the same scenario (out/<scenario name>/sim/) does not replace them.
    """
    from dynarm_cli.pipeline.runs import plan_to_files

    s = _load(
        scenario,
        solver=solver,
        case=case.value if case else None,
        form=form.value if form else None,
    )
    out_dir = out if out is not None else default_out_dir(s.name, "plan")
    with _progress("plan") as bar:
        task = bar.add_task(s.name, total=None)
        files = plan_to_files(s, out_dir, lambda k, n: bar.update(task, completed=k, total=n))
    _print_plan_summary(files.summary, files.log, files.summary_path)


@app.command()
def simulate(
    scenario: ScenarioArg = None,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: out/<scenario name>/sim]."),
    ] = None,
    controller: Annotated[
        Controller | None, typer.Option("--controller", help="Override sim.controller.")
    ] = None,
    solver: Annotated[
        str | None,
        typer.Option(
            "--solver",
            metavar="<name>",
            help="QP backend (any installed one, see 'dynarm solvers').",
        ),
    ] = None,
    case: Annotated[Case | None, typer.Option("--case", help="Table III weight case.")] = None,
) -> None:
    """Simulate the closed loop in DART.

    Writes sim.mcap and summary.json to out/<scenario name>/sim/ unless -o is given.
    """
    from dynarm_cli.pipeline.runs import simulate_to_files

    s = _load(
        scenario,
        solver=solver,
        case=case.value if case else None,
        controller=controller.value if controller else None,
    )
    out_dir = out if out is not None else default_out_dir(s.name, "simulate")
    with _progress("simulate") as bar:
        task = bar.add_task(s.name, total=None)
        files = simulate_to_files(s, out_dir, lambda k, n: bar.update(task, completed=k, total=n))
    _print_sim_summary(files.summary, files.log, files.summary_path)


def _print_sim_summary(summary: dict[str, Any], log_path: Path, summary_path: Path) -> None:
    from rich.console import Console

    con = Console()
    tr, totals = summary["tracking"], summary["totals"]
    con.print(
        f"[bold]{summary['scenario_name']}[/] ({summary['settings'].get('controller')}): "
        f"ee error max {1e3 * tr['ee_pos_error_max']:.2f} mm, RMS "
        f"{1e3 * tr['ee_pos_error_rms']:.2f} mm; joint error max "
        f"{tr['skeleton_q_error_max']:.4f} rad (skeleton), "
        f"{tr['vectoring_q_error_max'] or 0:.4f} rad (gimbals); peak skeleton torque "
        f"{tr['peak_abs_tau_applied_skeleton']:.2f} N·m; max thrust {tr['max_thrust_applied']:.2f} N; "
        f"saturated steps: torque {tr.get('torque_saturated_steps')}, thrust "
        f"{tr.get('thrust_saturated_steps')}; real-time factor {totals['real_time_factor']:.2f}"
    )
    con.print(f"log: {log_path}\nsummary: {summary_path}")


def _print_plan_summary(summary: dict[str, Any], log_path: Path, summary_path: Path) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    con = Console()
    totals = summary["totals"]
    table = Table(title=f"{summary['scenario_name']}: peaks vs limits")
    for col in ("quantity", "unit", "peak", "at [s]", "limit", "steps at limit"):
        table.add_column(  # escaped: "[s]" is not Rich markup
            escape(col), justify="left" if col in ("quantity", "unit") else "right"
        )
    for name, j in summary["joints"].items():
        table.add_row(
            f"|tau| {name}",
            "N·m",
            f"{j['peak_abs_tau']:.3f}",
            f"{j['t_peak_abs_tau']:.3f}",
            f"{j['limit']['tau_max']:g}",
            str(j["steps_at_limit"]),
        )
    for name, r in summary["rotors"].items():
        table.add_row(
            f"thrust {name}",
            "N",
            f"{r['max_thrust']:.3f}",
            f"{r['t_max_thrust']:.3f}",
            f"{r['limit']['thrust_max']:g}",
            str(r["steps_at_max"]),
        )
    con.print(table)
    st = totals["solve_time_us"]
    con.print(
        f"{totals['steps']} steps, max residual {totals['max_residual']:.2e} N·m, "
        f"{totals['flagged_steps']} flagged, peak ee speed {totals['peak_ee_speed']:.3f} m/s, "
        f"ID solve median {st['median']:.1f} µs (p95 {st['p95']:.1f} µs)"
    )
    con.print(f"log: {log_path}\nsummary: {summary_path}")


@app.command()
def run(
    scenario: Annotated[
        Path | None,
        typer.Argument(
            help="Scenario YAML (plan + simulate + report); omitted: the paper suite "
            "(Figs. 5-9: cases A-D, both tasks, with the Table I baselines).",
            dir_okay=False,
        ),
    ] = None,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: reports/<name>]."),
    ] = None,
    fmt: Annotated[
        str, typer.Option("--format", help="Report formats: pdf, html or pdf,html.")
    ] = "pdf,html",
) -> None:
    """Plan, simulate and report in one command.

    Writes the logs and the report (report.pdf, report.html) to reports/<name>/ unless -o is given.
    """
    from dynarm_cli.log import read_log
    from dynarm_cli.pipeline.suite import load_suite, run_suite, scenario_suite
    from dynarm_cli.resources import paper_suite_file
    from dynarm_cli.scenario import load_scenario

    formats = _formats(fmt)
    name, runs = (
        load_suite(paper_suite_file())
        if scenario is None
        else scenario_suite(load_scenario(scenario))
    )
    out_dir = out if out is not None else Path("reports") / name
    with _progress("run") as bar:
        task = bar.add_task(name, total=len(runs))

        def step(i: int, n: int, label: str) -> None:
            bar.update(task, completed=i, total=n, description=f"{name}: {label}")

        files = run_suite(runs, out_dir, step)
    for f in files:
        typer.echo(f"log: {f.log}")
    _write_report([read_log(f.log) for f in files], out_dir, formats)
