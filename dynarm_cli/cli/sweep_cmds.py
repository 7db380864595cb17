"""``dynarm sweep``: batches of scenario variants (``dynarm tune`` is in :mod:`.tune_cmds`)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from dynarm_cli.cli.app import _progress, app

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
