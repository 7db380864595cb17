"""``dynarm tune``: per-joint W1 and per-rotor W2 by a scipy optimiser (docs/design.md)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dynarm_cli.cli.app import Mode, ScenarioArg, _load, _progress, app, default_out_dir


@app.command()
def tune(
    scenario: ScenarioArg = None,
    objective: Annotated[
        str,
        typer.Option(
            "--objective",
            metavar="TERM[=W],…",
            help="What to minimise: energy, peak_torque, thrust_margin (maximised), "
            "tracking_error, or a weighted mix such as energy=1,peak_torque=50.",
        ),
    ] = "energy",
    mode: Annotated[
        Mode, typer.Option("--mode", help="Score each weight set by a plan or a simulation.")
    ] = Mode.plan,
    method: Annotated[
        str,
        typer.Option(
            "--method",
            metavar="METHOD",
            help="powell, nelder-mead, differential_evolution or tpe (optuna).",
        ),
    ] = "powell",
    max_evaluations: Annotated[
        int,
        typer.Option("--max-evaluations", metavar="N", help="Most runs (Table III's included)."),
    ] = 200,
    seed: Annotated[int, typer.Option("--seed", metavar="N", help="Optimiser seed.")] = 0,
    bounds: Annotated[
        tuple[float, float],
        typer.Option("--bounds", metavar="LOW HIGH", help="Range of every weight."),
    ] = (1e-4, 1e3),
    max_tracking_error: Annotated[
        float | None,
        typer.Option(
            "--max-tracking-error",
            metavar="M",
            help="Largest ee error allowed [m] [default: 0.001 plan, 0.01 simulate].",
        ),
    ] = None,
    mechanical_power: Annotated[
        bool, typer.Option(help="Add the positive joint mechanical power τ·q̇ to the energy.")
    ] = False,
    tune_torque: Annotated[bool, typer.Option(help="Search W1 of the skeleton joints.")] = True,
    tune_thrust: Annotated[bool, typer.Option(help="Search W2 of the rotors.")] = True,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: out/<scenario name>/tune]."),
    ] = None,
) -> None:
    """Choose the ID weights W1 (per joint) and W2 (per rotor) for a robot and task.

    Evaluates Table III's cases A–D and the scenario's weights, then searches from the best of
    them; prints the tuned weights against Table III and writes tune.json, tune_history.csv,
    tune_history.json, tune.svg/pdf and tuned.yaml; see docs/design.md.
    """
    from rich.console import Console
    from rich.table import Table

    from dynarm_cli.pipeline.outputs import check_output
    from dynarm_cli.sweep.tune import (
        comparison_rows,
        parse_objective,
        tune_settings,
        write_tune_outputs,
    )
    from dynarm_cli.sweep.tune import tune as tune_weights

    settings = tune_settings(
        {
            "objective": parse_objective(objective),
            "mode": mode.value,
            "method": method,
            "seed": seed,
            "max_evaluations": max_evaluations,
            "bounds": bounds,
            "max_tracking_error": max_tracking_error,
            "mechanical_power": mechanical_power,
            "tune_torque": tune_torque,
            "tune_thrust": tune_thrust,
        }
    )
    s = _load(scenario)
    out_dir = check_output(out if out is not None else default_out_dir(s.name, "tune"), "dir")
    with _progress("tune") as bar:
        task = bar.add_task(s.name, total=settings.max_evaluations)
        result = tune_weights(s, settings, progress=lambda _e: bar.advance(task))
    rows = comparison_rows(result)
    table = Table(
        title=f"{s.name}: {objective} ({settings.method}, {len(result.evaluations)} runs)"
    )
    for col in rows[0]:
        table.add_column(col)
    for row in rows[1:]:
        table.add_row(*row)
    Console().print(table)
    paths = write_tune_outputs(result, s, out_dir)
    if result.best is None:
        typer.echo(f"no feasible weights in [{bounds[0]:g}, {bounds[1]:g}]")
        raise typer.Exit(1)
    b = result.best
    w1 = ", ".join(f"{n} {b.torque[n]:.4g}" for n in result.tuned_joints) or "held"
    w2 = ", ".join(f"{n} {w:.4g}" for n, w in b.thrust.items())
    typer.echo(f"tuned W1: {w1}")
    typer.echo(f"tuned W2: {w2}")
    typer.echo(f"objective {b.objective:.6g} ({result.optimizer_message})")
    for path in paths.values():
        typer.echo(f"  {path}")
