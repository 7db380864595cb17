"""``dynarm sweep``: batches of scenario variants (``dynarm tune`` is in :mod:`.tune_cmds`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

import typer

from dynarm_cli.cli.app import _progress, app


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
