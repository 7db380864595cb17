"""``dynarm sweep`` and ``dynarm tune``: batches of scenario variants, weight tuning."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from dynarm_cli.cli.app import Mode, Objective, ScenarioArg, _load, _progress, app, default_out_dir

if TYPE_CHECKING:
    from dynarm_cli.sweep import Sweep, SweepResult
    from dynarm_cli.sweep.baseline import BaselineTable, Tolerances
    from dynarm_cli.sweep.gate import GatePlan


@app.command()
def sweep(
    sweep_file: Annotated[
        Path, typer.Argument(help="Sweep YAML (docs/sweeps.md).", dir_okay=False)
    ],
    out: Annotated[
        Path | None, typer.Option("-o", "--out", help="Output directory [default: out/<name>].")
    ] = None,
    workers: Annotated[
        int | None, typer.Option("--workers", help="Local worker processes [default: all cores].")
    ] = None,
    scheduler: Annotated[
        str | None, typer.Option("--scheduler", help="Join a Dask cluster: tcp://HOST:PORT.")
    ] = None,
    dask_local: Annotated[
        int | None, typer.Option("--dask-local", help="Start a Dask LocalCluster of N workers.")
    ] = None,
    resume: Annotated[bool, typer.Option(help="Skip points already finished.")] = True,
    rerun_failed: Annotated[
        bool, typer.Option(help="Run failed points again (off by default).", show_default=False)
    ] = False,
    report: Annotated[bool, typer.Option(help="Write the sweep report.")] = True,
    baseline: Annotated[
        Path | None,
        typer.Option(
            "--baseline",
            help="Compare every point's metrics with a recorded run: DIR or table.parquet.",
        ),
    ] = None,
    rtol: Annotated[
        float | None,
        typer.Option("--rtol", min=0.0, help="Relative tolerance of --baseline [default: 0]."),
    ] = None,
    atol: Annotated[
        float | None,
        typer.Option("--atol", min=0.0, help="Absolute tolerance of --baseline [default: 0]."),
    ] = None,
    update_baseline: Annotated[
        bool,
        typer.Option(
            "--update-baseline", help="Write this run as the new --baseline (on purpose)."
        ),
    ] = False,
    junit: Annotated[
        Path | None,
        typer.Option("--junit", help="Write a JUnit XML file: one test per point × expectation."),
    ] = None,
    summary_md: Annotated[
        Path | None,
        typer.Option("--summary-md", help="Write a Markdown summary of failures and margins."),
    ] = None,
) -> None:
    """Run a batch of scenario variants, locally or on Dask; gate on expectations and baselines.

    Each point is planned or simulated as the sweep file says; the table (table.csv,
    table.parquet) and the sweep report go to out/<sweep name>/ unless -o is given. Exit code
    (docs/sweeps.md, "Gates in CI"): 0 all points ran and all expectations held, 1 an
    expectation or the baseline failed, 2 usage or input error, 3 points crashed.
    """
    from dynarm_cli.pipeline.outputs import check_output
    from dynarm_cli.sweep import expand_points, load_sweep, make_engine, run_sweep
    from dynarm_cli.sweep.baseline import Tolerances, read_baseline
    from dynarm_cli.sweep.gate import prepare_gate

    if baseline is None:
        for given, name in (
            (update_baseline, "--update-baseline"),
            (rtol, "--rtol"),
            (atol, "--atol"),
        ):
            if given not in (None, False):
                raise typer.BadParameter("needs --baseline DIR|table.parquet", param_hint=name)
    sw = load_sweep(sweep_file)
    out_dir = check_output(out if out is not None else Path("out") / sw.name, "dir")
    for path in (junit, summary_md):
        if path is not None:
            check_output(path, "file")
    plan = prepare_gate(sw, expand_points(sw, deep_check=False))
    recorded = None
    if baseline is not None and not update_baseline:
        recorded = read_baseline(baseline)
    elif baseline is not None:
        check_output(baseline, "file" if baseline.suffix == ".parquet" else "dir")
    engine = make_engine(workers=workers, scheduler=scheduler, dask_local=dask_local)
    with _progress("sweep") as bar:
        task = bar.add_task(sw.name, total=None)

        def step(p: Any) -> None:
            bar.update(
                task,
                completed=p.done + p.failed,
                total=p.total,
                description=f"{sw.name}: done {p.done} · failed {p.failed} · remaining {p.remaining}",
            )

        result = run_sweep(
            sw,
            out_dir,
            engine=engine,
            progress=step,
            resume=resume,
            rerun_failed=rerun_failed,
            report=report,
        )
    typer.echo(
        f"sweep {result.name} ({result.mode}, {result.engine}): {result.total} points — "
        f"{result.ok} ok, {result.failed} failed, {result.reused} reused — {result.wall_time:.1f} s"
    )
    for r in result.failures():
        typer.echo(
            f"  #{r.index} {r.point_id} ({result.points[r.index].label()}): {r.error_type}: {r.error}"
        )
    for path in (result.table_csv, result.table_parquet, result.report_html, result.report_pdf):
        if path is not None:
            typer.echo(f"  {path}")
    code = _gate(
        sw,
        plan,
        result,
        recorded,
        Tolerances.of(sw.spec.baseline, rtol=rtol, atol=atol),
        baseline=baseline if update_baseline else None,
        junit=junit,
        summary_md=summary_md,
    )
    if code:
        raise typer.Exit(code)


def _gate(
    sw: Sweep,
    plan: GatePlan,
    result: SweepResult,
    recorded: BaselineTable | None,
    tolerances: Tolerances,
    *,
    baseline: Path | None,
    junit: Path | None,
    summary_md: Path | None,
) -> int:
    """Check the expectations and the baseline, write the CI reports, print the verdict; the
    exit code (0 passed, 1 failed, 3 points crashed)."""
    from dynarm_cli.sweep.baseline import write_baseline
    from dynarm_cli.sweep.ci_reports import write_junit, write_summary_md
    from dynarm_cli.sweep.gate import evaluate_gate

    gate = evaluate_gate(
        plan,
        result.points,
        result.results,
        result.out_dir,
        table_parquet=result.table_parquet,
        baseline=recorded,
        tolerances=tolerances,
    )
    for line in gate.failure_lines():
        typer.echo(f"  FAIL {line}")
    if plan.count or recorded is not None:
        compared = (
            f"; baseline {recorded.path}: {len(gate.baseline_changes())} point(s) differ"
            if recorded is not None
            else ""
        )
        typer.echo(
            f"gate {gate.verdict()}: {gate.checks} expectation checks, "
            f"{len(gate.failed_checks())} failed{compared}"
        )
    for path, write in ((junit, write_junit), (summary_md, write_summary_md)):
        if path is not None:
            write(gate, path)
            typer.echo(f"  {path}")
    if baseline is not None:
        if gate.crashed():
            typer.echo(f"baseline not written: {len(gate.crashed())} point(s) crashed")
        else:
            provenance = {"sweep": sw.name, "sweep_hash": sw.sweep_hash, "source": sw.source}
            typer.echo(
                f"baseline written: {write_baseline(result.table_parquet, baseline, provenance)}"
            )
    return gate.exit_code


@app.command()
def tune(
    scenario: ScenarioArg = None,
    objective: Annotated[
        Objective, typer.Option("--objective", help="What to minimise (docs/sweeps.md).")
    ] = Objective.peak_torque_ratio,
    mode: Annotated[
        Mode, typer.Option("--mode", help="Score each W2 by a plan or a simulation.")
    ] = Mode.plan,
    bounds: Annotated[
        tuple[float, float], typer.Option("--bounds", help="W2 search range LOW HIGH.")
    ] = (1e-3, 1e2),
    grid_points: Annotated[
        int, typer.Option("--grid-points", min=2, help="W2 values tried (log-spaced).")
    ] = 11,
    max_tracking_error: Annotated[
        float | None,
        typer.Option("--max-tracking-error", help="Largest ee error allowed in simulate mode [m]."),
    ] = None,
    refine: Annotated[bool, typer.Option(help="Refine around the best grid point.")] = True,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: out/<scenario name>/tune]."),
    ] = None,
) -> None:
    """Choose the ID weights W1/W2 for a robot and task.

    Tries W2 over a log grid (then refines), scores each by the objective and writes the curve
    and tuned.yaml (the scenario with the chosen weights); see docs/sweeps.md.
    """
    from rich.console import Console
    from rich.table import Table

    from dynarm_cli.pipeline.outputs import check_output
    from dynarm_cli.sweep.tune import curve_table, write_tune_outputs
    from dynarm_cli.sweep.tune import tune as tune_weights

    s = _load(scenario)
    out_dir = check_output(out if out is not None else default_out_dir(s.name, "tune"), "dir")
    with _progress("tune") as bar:
        task = bar.add_task(s.name, total=grid_points + (8 if refine else 0))
        result = tune_weights(
            s,
            objective.value,
            mode=mode.value,
            bounds=bounds,
            grid_points=grid_points,
            refine=refine,
            max_tracking_error=max_tracking_error,
            progress=lambda _e: bar.advance(task),
        )
    rows = curve_table(result)
    table = Table(title=f"{s.name}: {objective.value} over W2")
    for col in rows[0]:
        table.add_column(col)
    for row in rows[1:]:
        table.add_row(*row)
    Console().print(table)
    paths = write_tune_outputs(result, s, out_dir)
    if result.w2 is None or result.best is None:
        typer.echo(f"no feasible W2 in [{bounds[0]:g}, {bounds[1]:g}]")
        raise typer.Exit(1)
    b = result.best
    typer.echo(
        f"chosen: W1 = {result.w1} E, W2 = {result.w2:.4g} E — {objective.value} "
        f"{b.objective:.4g} (peak |τ| {b.peak_skeleton_abs_tau:.3g} N·m, max λ {b.max_thrust:.3g} N)"
    )
    for path in paths.values():
        typer.echo(f"  {path}")
