"""``dynarm plan``, ``dynarm simulate`` and ``dynarm run``: scenarios into logs and reports."""

from __future__ import annotations

import enum
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from dynarm_cli.cli.app import (
    CaseOpt,
    Controller,
    Form,
    ScenarioArg,
    SolverOpt,
    _formats,
    _load,
    _print_report_result,
    _progress,
    app,
    default_out_dir,
)

if TYPE_CHECKING:
    from dynarm_cli.metrics.expect import Expectation
    from dynarm_cli.metrics.summary import RunSummary
    from dynarm_cli.pipeline.runs import Progress, RunFiles
    from dynarm_cli.pipeline.suite import PlannedRun
    from dynarm_cli.scenario import Scenario


@app.command()
def plan(
    scenario: ScenarioArg = None,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: out/<scenario name>/plan]."),
    ] = None,
    solver: SolverOpt = None,
    case: CaseOpt = None,
    form: Annotated[Form | None, typer.Option("--form", help="ID QP form.")] = None,
) -> None:
    """Plan joint torque and thrust for a scenario's task.

    Writes plan.mcap and summary.json to out/<scenario name>/plan/ unless -o is given, so a
    simulation of the same scenario (out/<scenario name>/sim/) does not replace them. Bad input
    writes nothing; a plan stopped while it writes its steps (Ctrl-C, SIGTERM) keeps them as
    plan.partial.mcap (complete = false) and writes no summary.json.
    """
    from dynarm_cli.pipeline.runs import plan_to_files

    files, expect = _scenario_to_files(
        "plan", plan_to_files, scenario, out, solver=solver, case=case, form=form
    )
    _print_plan_summary(files.summary, files.log, files.summary_path)
    _check_expectations(expect, files.summary)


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
    solver: SolverOpt = None,
    case: CaseOpt = None,
) -> None:
    """Simulate the closed loop in DART.

    Writes sim.mcap and summary.json to out/<scenario name>/sim/ unless -o is given. Bad input
    writes nothing; a run that diverges, fails or is interrupted (Ctrl-C: exit 130, SIGTERM:
    143) after its first step keeps the steps so far as sim.partial.mcap (complete = false)
    and writes no summary.json (dynarm analyze gives one).
    """
    from dynarm_cli.pipeline.runs import simulate_to_files

    files, expect = _scenario_to_files(
        "simulate",
        simulate_to_files,
        scenario,
        out,
        solver=solver,
        case=case,
        controller=controller,
    )
    _print_sim_summary(files.summary, files.log, files.summary_path)
    _check_expectations(expect, files.summary)


def _check_expectations(expectations: tuple[Expectation, ...], summary: RunSummary) -> None:
    """Check the scenario's ``expect:`` block on the run's summary; print one line per failed
    expectation (the metric, the bound, the value) and exit 1 if any failed."""
    if not expectations:
        return
    from dynarm_cli.metrics.expect import check_expectation

    checks = [check_expectation(e, summary) for e in expectations]
    failed = [c for c in checks if not c.ok]
    for c in failed:
        typer.echo(f"  FAIL {c.message()}")
    typer.echo(f"expect: {len(checks)} expectations, {len(failed)} failed")
    if failed:
        raise typer.Exit(1)


def _scenario_to_files(
    mode: str,
    write: Callable[[Scenario, Path, Progress], RunFiles],
    scenario: Path | None,
    out: Path | None,
    **overrides: enum.Enum | str | None,
) -> tuple[RunFiles, tuple[Expectation, ...]]:
    """Load ``scenario`` with ``overrides``, resolve its ``expect:`` block (before anything
    runs) and ``write`` its run to ``out`` (default: the mode's folder under
    ``out/<scenario name>/``), with a progress bar."""
    from dynarm_cli.metrics.expect import scenario_expectations
    from dynarm_cli.pipeline.outputs import check_output

    s = _load(scenario, **overrides)
    expectations = scenario_expectations(s, "simulate" if mode == "simulate" else "plan")
    out_dir = check_output(out if out is not None else default_out_dir(s.name, mode), "dir")
    with _progress(mode) as bar:
        task = bar.add_task(s.name, total=None)
        files = write(s, out_dir, lambda k, n: bar.update(task, completed=k, total=n))
    return files, expectations


def _mm(value: float | None) -> str:
    return "–" if value is None else f"{1e3 * value:.2f}"


def _num(value: float | None, fmt: str) -> str:
    return "–" if value is None else format(value, fmt)


def _print_sim_summary(summary: RunSummary, log_path: Path, summary_path: Path) -> None:
    from rich.console import Console

    con = Console()
    tr, sat, timing = summary.tracking, summary.saturation, summary.timing
    rtf = timing.real_time_factor if timing is not None else None
    line = f"[bold]{summary.scenario_name}[/] ({summary.settings.get('controller')}): "
    meas = summary.tracking_measured
    if tr is not None:
        line += (
            f"ee error max {_mm(tr.ee_pos_error_max)} mm, RMS {_mm(tr.ee_pos_error_rms)} mm "
            f"({'true' if tr.state == 'true' else 'measured: the log has no true'} state"
        )
        if tr.state == "true" and meas is not None:
            same = (meas.ee_pos_error_max, meas.ee_pos_error_rms) == (
                tr.ee_pos_error_max,
                tr.ee_pos_error_rms,
            )
            line += (
                " = measured state"
                if same
                else f"; measured state: max {_mm(meas.ee_pos_error_max)} mm, "
                f"RMS {_mm(meas.ee_pos_error_rms)} mm"
            )
        line += (
            "); "
            f"joint error max {_num(tr.skeleton_q_error_max, '.4f')} rad (skeleton), "
            f"{tr.vectoring_q_error_max or 0:.4f} rad (gimbals); peak skeleton torque "
            f"{_num(tr.peak_abs_tau_applied_skeleton, '.2f')} N·m; max thrust "
            f"{_num(tr.max_thrust_applied, '.2f')} N; "
        )
    line += (
        f"saturated steps (command / applied): torque {sat.torque.command} / "
        f"{sat.torque.applied}, thrust {sat.thrust.command} / {sat.thrust.applied}; "
        f"real-time factor {_num(rtf, '.2f')}"
    )
    con.print(line)
    con.print(f"log: {log_path}\nsummary: {summary_path}")


def _print_plan_summary(summary: RunSummary, log_path: Path, summary_path: Path) -> None:
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    con = Console()
    totals = summary.totals
    table = Table(title=f"{summary.scenario_name}: peaks vs limits")
    for col in ("quantity", "unit", "peak", "at [s]", "limit", "steps at limit"):
        table.add_column(  # escaped: "[s]" is not Rich markup
            escape(col), justify="left" if col in ("quantity", "unit") else "right"
        )
    rows = [
        (
            f"|tau| {name}",
            "N·m",
            j.peak_abs_tau,
            j.t_peak_abs_tau,
            j.limit.tau_max,
            j.steps_at_limit,
        )
        for name, j in summary.joints.items()
    ] + [
        (f"thrust {name}", "N", r.max_thrust, r.t_max_thrust, r.limit.thrust_max, r.steps_at_max)
        for name, r in summary.rotors.items()
    ]
    for quantity, unit, peak, t_peak, limit, steps_at_limit in rows:
        table.add_row(
            quantity,
            unit,
            _num(peak, ".3f"),
            _num(t_peak, ".3f"),
            _num(limit, "g"),
            str(steps_at_limit),
        )
    con.print(table)
    st = totals.solve_time_us
    con.print(
        f"{totals.steps} steps, max residual {_num(totals.max_residual, '.2e')} N·m, "
        f"{totals.flagged_steps} flagged, peak ee speed {_num(totals.peak_ee_speed, '.3f')} m/s, "
        f"ID solve median {_num(st.median, '.1f')} µs (p95 {_num(st.p95, '.1f')} µs)"
        f"{_reference_steps_text(summary)}"
    )
    con.print(f"log: {log_path}\nsummary: {summary_path}")


def _reference_steps_text(summary: RunSummary) -> str:
    """``, reference acceleration steps > 1 m/s²: 1 (largest 31.25 m/s² at t = 1.256 s)``."""
    steps = summary.reference_steps
    if steps is None:
        return ""
    text = f", reference acceleration steps > {steps.threshold:g} m/s²: {steps.count}"
    if steps.largest is not None and steps.t_largest is not None:
        text += f" (largest {steps.largest:.2f} m/s² at t = {steps.t_largest:.3f} s)"
    return text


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
    from dynarm_cli.local_pool import start_forkserver, stop_early_forkserver

    # The paper suite runs on the local pool: its forkserver imports and warms up the pipeline
    # while this process imports, validates the suite and loads the drawing code.
    early = scenario is None and start_forkserver()
    try:
        formats, name, runs, out_dir = _run_input(scenario, out, fmt)
        _run_and_report(name, runs, out_dir, formats)
    except BaseException:
        if early:  # e.g. bad input or a Ctrl-C before the pool forked from it
            stop_early_forkserver()
        raise


def _run_input(
    scenario: Path | None, out: Path | None, fmt: str
) -> tuple[tuple[str, ...], str, list[PlannedRun], Path]:
    """The report formats, the suite's name and runs, and the checked output folder."""
    from dynarm_cli.pipeline.outputs import check_output
    from dynarm_cli.pipeline.suite import load_suite, scenario_suite
    from dynarm_cli.resources import paper_suite_file
    from dynarm_cli.scenario import load_scenario

    formats = _formats(fmt)
    name, runs = (
        load_suite(paper_suite_file())
        if scenario is None
        else scenario_suite(load_scenario(scenario))
    )
    out_dir = check_output(out if out is not None else Path("reports") / name, "dir")
    return formats, name, runs, out_dir


def _run_and_report(
    name: str, runs: list[PlannedRun], out_dir: Path, formats: tuple[str, ...]
) -> None:
    """Run the suite and write its report; the figures of the runs that are done are drawn
    while the others run (:class:`~dynarm_cli.report.suite_report.SuiteReport`)."""
    from dynarm_cli.pipeline.suite import flight_runs, report_groups
    from dynarm_cli.report.suite_report import SuiteReport
    from dynarm_cli.runs.sources.dynarm import load_log
    from dynarm_cli.sweep.suite_pool import run_suite_parallel

    groups, flies = report_groups(runs), flight_runs(runs)
    with SuiteReport(out_dir, formats, len(runs), groups=groups, flies=flies) as report:
        report.prepare()  # matplotlib and the figures, while the forkserver warms up

        def add(i: int, files: RunFiles) -> None:
            # the log as its summary read it back (the same as load_log of the file)
            report.add(i, files.dataset if files.dataset is not None else load_log(files.log))

        with _progress("run") as bar:
            task = bar.add_task(name, total=len(runs))

            def step(i: int, n: int, label: str) -> None:
                bar.update(task, completed=i, total=n, description=f"{name}: {label}")

            # the runs side by side on the cores (the paper suite; plan + simulate of one
            # scenario stay in order)
            files = run_suite_parallel(runs, out_dir, step, on_result=add)
        for f in files:
            typer.echo(f"log: {f.log}")
        result = report.finish()
    _print_report_result(result)
