"""``dynarm sweep`` and ``dynarm tune``: batches of scenario variants, weight tuning."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from dynarm_cli.cli.app import Mode, Objective, ScenarioArg, _load, _progress, app, default_out_dir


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
) -> None:
    """Run a batch of scenario variants, locally or on Dask.

    Each point is planned or simulated as the sweep file says; the table (table.csv,
    table.parquet) and the sweep report go to out/<sweep name>/ unless -o is given.
    """
    from dynarm_cli.pipeline.outputs import check_output
    from dynarm_cli.sweep import load_sweep, make_engine, run_sweep

    sw = load_sweep(sweep_file)
    out_dir = check_output(out if out is not None else Path("out") / sw.name, "dir")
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
    if result.failed:
        raise typer.Exit(1)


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
