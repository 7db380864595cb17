"""``dynarm export``, ``info``, ``analyze`` and ``report``: logs of dynarm and of robots."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from dynarm_cli.cli.app import (
    AnimateOpt,
    BagCompression,
    Case,
    ExportFormat,
    MsgDirOpt,
    NamespaceOpt,
    RobotOpt,
    RunsArg,
    TopicsOpt,
    UrdfOpt,
    _formats,
    _runs,
    _write_report,
    app,
)

if TYPE_CHECKING:
    from dynarm_cli.runs.dataset import Dataset


def _is_dynarm_log(path: Path) -> bool:
    from dynarm_cli.runs.sources.detect import detect_format

    return bool(detect_format(path) == "dynarm")


@app.command()
def export(
    logs: Annotated[
        list[Path],
        typer.Argument(
            help="A dynarm MCAP log, or the bag file(s) of one run (ROS 1 / ROS 2).",
        ),
    ],
    fmt: Annotated[
        ExportFormat, typer.Option("--format", help="Output format.")
    ] = ExportFormat.csv,
    out: Annotated[
        Path | None,
        typer.Option(
            "-o", "--out", help="Output file [default: the log's name with the format's suffix]."
        ),
    ] = None,
    topics: Annotated[
        Path | None, typer.Option("--topics", help="Topic-map YAML for bags (default: authors').")
    ] = None,
    compression: Annotated[
        BagCompression,
        typer.Option("--compression", help="Chunk compression of a rosbag1 export."),
    ] = BagCompression.none,
) -> None:
    """Export a log as one row per control step.

    CSV and Parquet columns are listed in docs/log-format.md; a dynarm log also exports to a ROS 1
    bag or a ROS 2 bag in the authors' topic layout.
    """
    from dynarm_cli.pipeline.outputs import check_output

    first = logs[0]
    if compression is not BagCompression.none and fmt is not ExportFormat.rosbag1:
        from dynarm_cli.errors import LogFormatError

        raise LogFormatError(
            f"--compression {compression.value}: applies to --format rosbag1 only "
            f"(got --format {fmt.value})"
        )
    if len(logs) == 1 and _is_dynarm_log(first):
        from dynarm_cli.log import read_log

        suffix = {"rosbag1": ".bag", "rosbag2": "_bag"}.get(fmt.value, f".{fmt.value}")
        target = out if out is not None else first.with_name(first.stem + suffix)
        check_output(target, "new_dir" if fmt is ExportFormat.rosbag2 else "file")
        data = read_log(first)
        if fmt in (ExportFormat.csv, ExportFormat.parquet):
            from dynarm_cli.runs.export import export_log

            export_log(data, target, fmt.value)
        else:
            from dynarm_cli.ingest import dynarm_log_to_bag

            dynarm_log_to_bag(
                data,
                target,
                1 if fmt is ExportFormat.rosbag1 else 2,
                compression=compression.value,
            )
        typer.echo(str(target))
        return
    if fmt not in (ExportFormat.csv, ExportFormat.parquet):
        from dynarm_cli.errors import LogFormatError

        raise LogFormatError(f"--format {fmt.value}: bags export to csv or parquet only")
    from dynarm_cli.runs.export import export_dataset
    from dynarm_cli.runs.load import load_dataset

    target = check_output(
        out if out is not None else first.with_name(first.stem + f".{fmt.value}"), "file"
    )
    dataset = load_dataset(logs, topic_map=topics)
    export_dataset(dataset, target, fmt.value)
    typer.echo(str(target))


@app.command()
def info(
    logs: Annotated[
        list[Path],
        typer.Argument(help="A dynarm log or the bag file(s) of one run."),
    ],
    verify: Annotated[
        bool,
        typer.Option(
            "--verify",
            help="Read every chunk of a dynarm log and check its CRCs, counts and scenario "
            "hash; exit 1 if anything is wrong.",
        ),
    ] = False,
) -> None:
    """Topics, types, counts, duration and rates of a log.

    Like 'rosbag info', for ROS 1 bags, ROS 2 bags and MCAP files. With --verify, one line per
    problem found and exit 1, or exit 0 for a healthy log (docs/log-format.md).
    """
    if verify:
        _verify(logs)
        return
    from dynarm_cli.ingest import bag_info, format_info

    typer.echo(format_info(bag_info(logs)))


def _verify(logs: list[Path]) -> None:
    """``info --verify``: print the checks of each dynarm log; exit 1 on any problem."""
    from dynarm_cli.log.verify import verify_log

    bad = 0
    for path in logs:
        result = verify_log(path)
        typer.echo(
            f"{path}: {result.chunks} chunks, {result.messages} messages on "
            f"{len(result.counts)} channels, steps {result.steps}, complete {result.complete}"
        )
        for note in result.notes:
            typer.echo(f"{path}: note: {note}")
        for problem in result.problems:
            typer.echo(f"{path}: problem: {problem}")
        typer.echo(f"{path}: {'ok' if result.ok else f'{len(result.problems)} problem(s)'}")
        bad += not result.ok
    if bad:
        raise typer.Exit(1)


def _robot_for(robot: str | None, urdf: Path | None = None) -> Any:
    """The robot model of ``--robot`` (file or built-in name), with ``--urdf`` replacing its URDF."""
    from dynarm_cli.errors import RobotModelError

    if robot is None:
        if urdf is not None:
            raise RobotModelError(
                f"--urdf {urdf}: needs --robot (the robot file whose URDF it replaces)"
            )
        return None
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.model.robot_spec import load_robot_spec
    from dynarm_cli.scenario import builtin_robots, resolve_robot_file

    path = resolve_robot_file(robot, Path.cwd())
    if path is None:
        raise RobotModelError(
            f"--robot {robot}: no such robot file or built-in robot "
            f"(allowed: a robot YAML or one of {', '.join(builtin_robots()) or 'none installed'})"
        )
    if urdf is None:
        return RobotModel.from_file(path)
    if not urdf.is_file():
        raise RobotModelError(f"--urdf {urdf}: file not found")
    spec = load_robot_spec(path).model_copy(update={"urdf": str(urdf.resolve())})
    return RobotModel(spec, path.resolve())


def _load_runs(
    logs: list[Path],
    topics: Path | None,
    msg_dir: list[Path] | None,
    namespace: str | None,
    rate: float | None = None,
) -> list[Dataset]:
    """Each run of ``logs`` (``a.bag,b.bag`` joins a split run) through the adapter of its
    source."""
    from dynarm_cli.runs.load import load_dataset

    return [
        load_dataset(
            files, topic_map=topics, msg_dirs=msg_dir or (), rate_hz=rate, namespace=namespace
        )
        for files in _runs(logs)
    ]


#: The robot a bag is analysed with when ``--robot`` is not given (the authors' arm).
BAG_ROBOT = "dynarm3"


def _log_robot(dataset: Dataset, urdf: Path | None) -> tuple[Any, str]:
    """A dynarm log's own robot (the robot file it was made with, else the built-in robot of its
    name; ``--urdf`` replacing its URDF), or ``(None, why)`` when it does not load."""
    from dynarm_cli.errors import DynarmError
    from dynarm_cli.report.kinematics import SnapshotUnavailableError, robot_file_of

    assert dataset.log_meta is not None
    try:
        return _robot_for(str(robot_file_of(dataset.log_meta)), urdf), ""
    except (SnapshotUnavailableError, DynarmError) as exc:
        return None, str(exc)


@app.command()
def analyze(
    logs: RunsArg,
    topics: TopicsOpt = None,
    robot: RobotOpt = None,
    urdf: UrdfOpt = None,
    out: Annotated[Path, typer.Option("-o", "--out", help="Output directory.")] = Path(
        "out/analysis"
    ),
    msg_dir: MsgDirOpt = None,
    namespace: NamespaceOpt = None,
    rate: Annotated[
        float | None, typer.Option("--rate", help="Resample onto this rate [Hz].")
    ] = None,
    id_case: Annotated[
        Case | None, typer.Option("--id-case", help="Weights for the ID consistency check.")
    ] = None,
    report: Annotated[bool, typer.Option(help="Also draw the report.")] = True,
    animate: AnimateOpt = False,
) -> None:
    """Metrics and report of recorded runs.

    Reads ROS 1/2 bags (topics mapped by the authors' layout or --topics) or dynarm MCAP logs;
    writes summary.json and the report to out/analysis/ unless -o is given. Without --robot, a
    dynarm log is analysed with its own robot (a flight log: its flying variant, as the run was
    made) and a bag with dynarm3.
    """
    import json

    from dynarm_cli.log.atomic import atomic_write
    from dynarm_cli.metrics.analysis import analyze as analyze_dataset
    from dynarm_cli.metrics.compare import compare_runs
    from dynarm_cli.metrics.summary import SUMMARY_VERSION, RunSummaries, write_summary
    from dynarm_cli.pipeline.outputs import check_output

    check_output(out, "dir")
    given = _robot_for(robot, urdf) if robot is not None else None
    if urdf is not None and not urdf.is_file():
        from dynarm_cli.errors import RobotModelError

        raise RobotModelError(f"--urdf {urdf}: file not found")
    datasets = _load_runs(logs, topics, msg_dir, namespace, rate)
    bag_model = given
    if given is None and any(d.log_meta is None for d in datasets):
        bag_model = _robot_for(BAG_ROBOT, urdf)
    models = []
    for dataset in datasets:
        if given is not None or dataset.log_meta is None:
            models.append(bag_model)  # --robot, else a bag's dynarm3
            continue
        model, why = _log_robot(dataset, urdf)
        if model is None:
            typer.echo(
                f"{dataset.files[0] if dataset.files else dataset.name}: the log's robot: "
                f"{why}: analysed without a robot model (give --robot)",
                err=True,
            )
        models.append(model)
    case = id_case.value if id_case else None
    results = [
        analyze_dataset(dataset, model, id_case=case)
        for dataset, model in zip(datasets, models, strict=True)
    ]
    out.mkdir(parents=True, exist_ok=True)
    if len(results) == 1:
        write_summary(results[0], out / "summary.json")
    else:
        write_summary(RunSummaries(SUMMARY_VERSION, tuple(results)), out / "summary.json")
        rows = [row.flat() for row in compare_runs(results)]
        with atomic_write(out / "comparison.json") as tmp:
            tmp.write_text(json.dumps(rows, indent=2, default=str) + "\n")
        _print_rows(rows)
    for result in results:
        for item in result.analysis.skipped if result.analysis is not None else ():
            typer.echo(f"skipped {item.what}: {item.reason}", err=True)
    if report:
        _write_report(_flight_own_steps(datasets), out, ("pdf", "html"), bag_model, animate)
    typer.echo(f"summary: {out / 'summary.json'}")


def _flight_own_steps(datasets: list[Dataset]) -> list[Dataset]:
    """The runs the report draws: a flight log resampled by ``--rate`` on its own steps again
    (its flight figures read the flight channels, which are on those steps)."""
    from dynarm_cli.metrics.flight_analysis import is_flight_run
    from dynarm_cli.runs.load import load_dataset

    return [
        load_dataset([Path(d.files[0])]) if d.log is None and is_flight_run(d) else d
        for d in datasets
    ]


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


@app.command()
def report(
    logs: RunsArg,
    out: Annotated[Path, typer.Option("-o", "--out", help="Output directory.")] = Path(
        "reports/report"
    ),
    fmt: Annotated[
        str, typer.Option("--format", help="Report formats: pdf, html or pdf,html.")
    ] = "pdf,html",
    topics: TopicsOpt = None,
    robot: RobotOpt = None,
    urdf: UrdfOpt = None,
    msg_dir: MsgDirOpt = None,
    namespace: NamespaceOpt = None,
    animate: AnimateOpt = False,
) -> None:
    """Draw the paper's figures from recorded runs: dynarm logs and robot bags.

    A dynarm log is drawn with its own scenario, robot and limits; a bag with the limits and FK of
    --robot (none by default). One PDF (a figure a page) and one self-contained HTML, in
    reports/report/ unless -o is given.
    """
    from dynarm_cli.pipeline.outputs import check_output

    formats = _formats(fmt)
    check_output(out, "dir")
    model = _robot_for(robot, urdf)
    _write_report(_load_runs(logs, topics, msg_dir, namespace), out, formats, model, animate)
