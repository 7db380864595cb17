"""The ``dynarm`` command.

The CLI owns output, logging and progress bars; library modules never print or exit. One error
boundary (:func:`main`) turns every :class:`~dynarm_cli.errors.DynarmError` into a single line on
stderr and a non-zero exit; any other exception is a bug and keeps its traceback. Heavy imports
(pinocchio, qpsolvers, dartpy, matplotlib) happen inside the commands so ``dynarm --help`` is fast.
"""

from __future__ import annotations

import enum
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from dynarm_cli import __version__
from dynarm_cli.errors import DynarmError

if TYPE_CHECKING:
    from dynarm_cli.scenario import Scenario

app = typer.Typer(
    name="dynarm",
    help="Torque-thrust integrated inverse dynamics for rotor-distributed manipulators.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


class Case(str, enum.Enum):
    """Weight cases of the paper's Table III."""

    A = "A"
    B = "B"
    C = "C"
    D = "D"


class Form(str, enum.Enum):
    """ID QP form."""

    reduced = "reduced"
    full = "full"


class ExportFormat(str, enum.Enum):
    """Export file formats."""

    csv = "csv"
    parquet = "parquet"
    rosbag1 = "rosbag1"
    rosbag2 = "rosbag2"


def _version(value: bool) -> None:
    if value:
        typer.echo(f"dynarm {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version, is_eager=True, help="Show the version."),
    ] = False,
) -> None:
    """Plan, simulate, log and report torque-thrust motions of rotor-distributed manipulators."""


def _load(scenario: Path | None, **overrides: Any) -> Scenario:
    from dynarm_cli.scenario import default_scenario, load_scenario, with_overrides

    s = default_scenario() if scenario is None else load_scenario(scenario)
    return with_overrides(s, **overrides)


ScenarioArg = Annotated[
    Path | None,
    typer.Argument(
        help="Scenario YAML; omitted: the embedded default (paper Fig. 5/6 task, case C).",
        dir_okay=False,
    ),
]


def _progress(label: str) -> Any:
    from rich.console import Console
    from rich.progress import BarColumn, Progress, TextColumn, TimeRemainingColumn

    console = Console(stderr=True)
    return Progress(
        TextColumn(f"[bold]{label}[/] {{task.description}}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total} steps"),
        TimeRemainingColumn(),
        console=console,
        transient=True,
        disable=not console.is_terminal,
    )


@app.command()
def plan(
    scenario: ScenarioArg = None,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: out/<scenario name>]."),
    ] = None,
    solver: Annotated[
        str | None, typer.Option("--solver", help="QP backend (any installed qpsolvers one).")
    ] = None,
    case: Annotated[Case | None, typer.Option("--case", help="Table III weight case.")] = None,
    form: Annotated[Form | None, typer.Option("--form", help="ID QP form.")] = None,
) -> None:
    """Plan joint torque and thrust for the scenario's task; write plan.mcap and summary.json."""
    from dynarm_cli.pipeline.runs import plan_to_files

    s = _load(
        scenario,
        solver=solver,
        case=case.value if case else None,
        form=form.value if form else None,
    )
    out_dir = out if out is not None else Path("out") / s.name
    with _progress("plan") as bar:
        task = bar.add_task(s.name, total=None)
        files = plan_to_files(s, out_dir, lambda k, n: bar.update(task, completed=k, total=n))
    _print_plan_summary(files.summary, files.log, files.summary_path)


class Controller(str, enum.Enum):
    """Controllers of the paper's Table I."""

    integrated = "integrated"
    separated = "separated"
    quasi_static = "quasi_static"


@app.command()
def simulate(
    scenario: ScenarioArg = None,
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output directory [default: out/<scenario name>]."),
    ] = None,
    controller: Annotated[
        Controller | None, typer.Option("--controller", help="Override sim.controller.")
    ] = None,
    solver: Annotated[str | None, typer.Option("--solver", help="QP backend.")] = None,
    case: Annotated[Case | None, typer.Option("--case", help="Table III weight case.")] = None,
) -> None:
    """Closed-loop simulation in DART; write sim.mcap and summary.json."""
    from dynarm_cli.pipeline.runs import simulate_to_files

    s = _load(
        scenario,
        solver=solver,
        case=case.value if case else None,
        controller=controller.value if controller else None,
    )
    out_dir = out if out is not None else Path("out") / s.name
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
    from rich.table import Table

    con = Console()
    totals = summary["totals"]
    table = Table(title=f"{summary['scenario_name']}: peaks vs limits")
    for col in ("quantity", "peak", "at [s]", "limit", "steps at limit"):
        table.add_column(col, justify="right" if col != "quantity" else "left")
    for name, j in summary["joints"].items():
        table.add_row(
            f"|tau| {name}",
            f"{j['peak_abs_tau']:.3f} N·m",
            f"{j['t_peak_abs_tau']:.3f}",
            f"{j['limit']['tau_max']:g}",
            str(j["steps_at_limit"]),
        )
    for name, r in summary["rotors"].items():
        table.add_row(
            f"thrust {name}",
            f"{r['max_thrust']:.3f} N",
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


def _is_dynarm_log(path: Path) -> bool:
    from dynarm_cli.ingest.reader import detect_format

    return bool(detect_format(path) == "dynarm")


def _runs(logs: list[Path]) -> list[list[Path]]:
    """Each argument is one run; ``a.bag,b.bag`` joins the files of one split run."""
    return [[Path(p) for p in str(arg).split(",") if p] for arg in logs]


@app.command()
def export(
    logs: Annotated[
        list[Path],
        typer.Argument(help="A dynarm MCAP log, or the bag file(s) of one run (ROS 1 / ROS 2)."),
    ],
    fmt: Annotated[
        ExportFormat, typer.Option("--format", help="Output format.")
    ] = ExportFormat.csv,
    out: Annotated[
        Path | None, typer.Option("-o", "--out", help="Output file [default: LOG with suffix].")
    ] = None,
    topics: Annotated[
        Path | None, typer.Option("--topics", help="Topic-map YAML for bags (default: authors').")
    ] = None,
) -> None:
    """Export a log as one row per control step (columns in docs/log-format.md)."""
    first = logs[0]
    if len(logs) == 1 and _is_dynarm_log(first):
        from dynarm_cli.log import read_log

        data = read_log(first)
        suffix = {"rosbag1": ".bag", "rosbag2": "_bag"}.get(fmt.value, f".{fmt.value}")
        target = out if out is not None else first.with_name(first.stem + suffix)
        if fmt is ExportFormat.csv:
            from dynarm_cli.log import export_csv

            export_csv(data, target)
        elif fmt is ExportFormat.parquet:
            from dynarm_cli.log.export import export_parquet

            export_parquet(data, target)
        else:
            from dynarm_cli.ingest import dynarm_log_to_bag

            dynarm_log_to_bag(data, target, 1 if fmt is ExportFormat.rosbag1 else 2)
        typer.echo(str(target))
        return
    if fmt not in (ExportFormat.csv, ExportFormat.parquet):
        from dynarm_cli.errors import LogFormatError

        raise LogFormatError(f"--format {fmt.value}: bags export to csv or parquet only")
    from dynarm_cli.ingest import export_dataset, load_dataset

    dataset = load_dataset(logs, topic_map=topics)
    target = out if out is not None else first.with_name(first.stem + f".{fmt.value}")
    export_dataset(dataset, target, fmt.value)
    typer.echo(str(target))


@app.command()
def info(
    logs: Annotated[list[Path], typer.Argument(help="A dynarm log or the bag file(s) of one run.")],
) -> None:
    """Topics, types, message counts, duration and rates of a log (like ``rosbag info``)."""
    from dynarm_cli.ingest import bag_info, format_info

    typer.echo(format_info(bag_info(logs)))


def _robot_for(robot: str | None, urdf: Path | None = None) -> Any:
    """The robot model of ``--robot`` (file or built-in name), with ``--urdf`` replacing its URDF."""
    if robot is None:
        return None
    from dynarm_cli.errors import RobotModelError
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.model.robot_spec import load_robot_spec
    from dynarm_cli.scenario import REPO_ROOT, resolve_robot_file

    path = resolve_robot_file(robot, Path.cwd())
    if path is None:
        path = resolve_robot_file(robot, REPO_ROOT)
    if path is None:
        raise RobotModelError(
            f"--robot {robot}: no such robot file or built-in robot (built-in: dynarm3, dynarm4x2)"
        )
    if urdf is None:
        return RobotModel.from_file(path)
    if not urdf.is_file():
        raise RobotModelError(f"--urdf {urdf}: file not found")
    spec = load_robot_spec(path).model_copy(update={"urdf": str(urdf.resolve())})
    return RobotModel(spec, path.resolve())


@app.command()
def analyze(
    logs: Annotated[
        list[Path],
        typer.Argument(
            help="Runs to analyse: each a dynarm log, a bag, or 'a.bag,b.bag' for a split run."
        ),
    ],
    topics: Annotated[
        Path | None, typer.Option("--topics", help="Topic-map YAML (default: the authors' map).")
    ] = None,
    robot: Annotated[
        str | None,
        typer.Option("--robot", help="Robot YAML or built-in name for FK and the ID check."),
    ] = "dynarm3",
    urdf: Annotated[
        Path | None,
        typer.Option("--urdf", help="URDF to use instead of the robot file's (same joint names)."),
    ] = None,
    out: Annotated[Path, typer.Option("-o", "--out", help="Output directory.")] = Path(
        "out/analysis"
    ),
    msg_dir: Annotated[
        list[Path] | None, typer.Option("--msg-dir", help="Extra .msg definitions (repeatable).")
    ] = None,
    namespace: Annotated[
        str | None, typer.Option("--namespace", help="Robot namespace of the topics.")
    ] = None,
    rate: Annotated[
        float | None, typer.Option("--rate", help="Resample onto this rate [Hz].")
    ] = None,
    id_case: Annotated[
        Case | None, typer.Option("--id-case", help="Weights for the ID consistency check.")
    ] = None,
    report: Annotated[bool, typer.Option(help="Also draw the report.")] = True,
) -> None:
    """Metrics (summary.json) and the report for robot logs: ROS 1/2 bags or dynarm MCAP."""
    import json

    from dynarm_cli.analysis.summary import write_summary
    from dynarm_cli.ingest import analyze as analyze_dataset
    from dynarm_cli.ingest import compare_runs, dataset_to_log, load_dataset
    from dynarm_cli.log.atomic import atomic_write

    model = _robot_for(robot, urdf)
    results, log_datas = [], []
    for files in _runs(logs):
        dataset = load_dataset(
            files, topic_map=topics, msg_dirs=msg_dir or (), rate_hz=rate, namespace=namespace
        )
        result = analyze_dataset(dataset, model, id_case=id_case.value if id_case else None)
        results.append(result)
        log_datas.append(dataset_to_log(dataset, model))
    out.mkdir(parents=True, exist_ok=True)
    summary: dict[str, Any] = results[0] if len(results) == 1 else {"runs": results}
    write_summary(summary, out / "summary.json")
    if len(results) > 1:
        rows = compare_runs(results)
        with atomic_write(out / "comparison.json") as tmp:
            tmp.write_text(json.dumps(rows, indent=2, default=str) + "\n")
        _print_rows(rows)
    for result in results:
        for item in result.get("skipped", []):
            what = item.get("what", "") if isinstance(item, dict) else str(item)
            why = item.get("reason", "") if isinstance(item, dict) else ""
            typer.echo(f"skipped {what}: {why}", err=True)
    if report:
        _write_report(log_datas, out, ("pdf", "html"))
    typer.echo(f"summary: {out / 'summary.json'}")


def _print_rows(rows: list[dict[str, Any]]) -> None:
    """The multi-run comparison: one column per run, one row per metric."""
    from rich.console import Console
    from rich.table import Table

    if not rows:
        return
    table = Table(title="runs compared")
    table.add_column("metric")
    for i, row in enumerate(rows):
        table.add_column(str(row.get("run", i)))
    for key in rows[0]:
        if key in ("run", "files", "skipped"):
            continue
        cells = [row.get(key) for row in rows]
        table.add_row(key, *(f"{c:.4g}" if isinstance(c, float) else str(c) for c in cells))
    Console().print(table)


def _write_report(logs: list[Any], out: Path, formats: tuple[str, ...]) -> None:
    """Draw the report of ``logs`` into ``out``; say which figures were skipped and why."""
    from dynarm_cli.report import build_report

    result = build_report(logs, out, formats)
    for skipped in result.skipped:
        typer.echo(f"figure {skipped.figure} not drawn: {skipped.reason}", err=True)
    for path in result.files:
        typer.echo(f"report: {path}")


def _formats(value: str) -> tuple[str, ...]:
    from dynarm_cli.report import FORMATS
    from dynarm_cli.report.errors import ReportError

    formats = tuple(f.strip() for f in value.split(",") if f.strip())
    bad = [f for f in formats if f not in FORMATS]
    if bad or not formats:
        raise ReportError(
            f"--format {value}: unknown format {', '.join(bad) or '(none)'} "
            f"(allowed: {', '.join(FORMATS)}, comma-separated)"
        )
    return formats


@app.command()
def report(
    logs: Annotated[list[Path], typer.Argument(help="dynarm MCAP logs (plan and/or sim).")],
    out: Annotated[Path, typer.Option("-o", "--out", help="Output directory.")] = Path(
        "reports/report"
    ),
    fmt: Annotated[str, typer.Option("--format", help="pdf, html or pdf,html.")] = "pdf,html",
) -> None:
    """Draw the paper's figures from logs: one PDF (a figure a page) and one self-contained HTML."""
    from dynarm_cli.log import read_log

    formats = _formats(fmt)
    _write_report([read_log(p) for p in logs], out, formats)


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
    fmt: Annotated[str, typer.Option("--format", help="pdf, html or pdf,html.")] = "pdf,html",
) -> None:
    """Plan → simulate → report in one command."""
    from dynarm_cli.log import read_log
    from dynarm_cli.pipeline.suite import PAPER_SUITE, load_suite, run_suite, scenario_suite
    from dynarm_cli.scenario import load_scenario

    formats = _formats(fmt)
    name, runs = (
        load_suite(PAPER_SUITE) if scenario is None else scenario_suite(load_scenario(scenario))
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
    rerun_failed: Annotated[bool, typer.Option(help="Run failed points again.")] = False,
    report: Annotated[bool, typer.Option(help="Write the sweep report.")] = True,
) -> None:
    """Run a batch of scenario variants (plan or simulate), locally or on Dask."""
    from dynarm_cli.sweep import load_sweep, make_engine, run_sweep

    sw = load_sweep(sweep_file)
    engine = make_engine(workers=workers, scheduler=scheduler, dask_local=dask_local)
    out_dir = out if out is not None else Path("out") / sw.name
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


class Objective(str, enum.Enum):
    """Objectives of ``dynarm tune``."""

    peak_torque_ratio = "peak_torque_ratio"
    electric_power = "electric_power"
    peak_thrust_ratio = "peak_thrust_ratio"


class Mode(str, enum.Enum):
    """Plan or simulate."""

    plan = "plan"
    simulate = "simulate"


@app.command()
def tune(
    scenario: ScenarioArg = None,
    objective: Annotated[Objective, typer.Option("--objective")] = Objective.peak_torque_ratio,
    mode: Annotated[Mode, typer.Option("--mode")] = Mode.plan,
    bounds: Annotated[
        tuple[float, float], typer.Option("--bounds", help="W2 search range LOW HIGH.")
    ] = (1e-3, 1e2),
    grid_points: Annotated[int, typer.Option("--grid-points", min=2)] = 11,
    max_tracking_error: Annotated[
        float | None, typer.Option("--max-tracking-error", help="Bound in simulate mode [m].")
    ] = None,
    refine: Annotated[bool, typer.Option(help="Refine around the best grid point.")] = True,
    out: Annotated[
        Path | None, typer.Option("-o", "--out", help="Output dir [default: out/<name>/tune].")
    ] = None,
) -> None:
    """Choose the ID weights W1/W2 automatically for a robot and task (docs/sweeps.md)."""
    from rich.console import Console
    from rich.table import Table

    from dynarm_cli.sweep.tune import curve_table, write_tune_outputs
    from dynarm_cli.sweep.tune import tune as tune_weights

    s = _load(scenario)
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
    paths = write_tune_outputs(result, s, out if out is not None else Path("out") / s.name / "tune")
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


@app.command()
def solvers() -> None:
    """List the installed QP backends."""
    from dynarm_cli.control.solvers import installed_solvers

    for name in installed_solvers():
        typer.echo(name)


def _click_errors() -> tuple[type[Exception], ...]:
    """Click's usage-error class(es): typer may vendor its own copy of click."""
    found: list[type[Exception]] = []
    try:
        from typer._click.exceptions import ClickException as Vendored

        found.append(Vendored)
    except ImportError:
        pass
    try:
        import click

        found.append(click.ClickException)
    except ImportError:
        pass
    return tuple(found)


def main(argv: list[str] | None = None) -> int:
    """Entry point with the single error boundary; returns the exit code."""
    try:
        app(args=argv, standalone_mode=False)
    except DynarmError as exc:
        print(f"dynarm: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except typer.Exit as exc:
        return int(exc.exit_code or 0)
    except typer.Abort:
        print("dynarm: aborted", file=sys.stderr)
        return 130
    except _click_errors() as exc:
        exc.show()  # type: ignore[attr-defined]
        return int(getattr(exc, "exit_code", 2))
    return 0


def entry() -> None:
    """Console-script entry point."""
    sys.exit(main())
