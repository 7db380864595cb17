"""The ``dynarm`` application object and what its commands share.

Commands live in one module per group (``cli/run_cmds.py``, ``cli/log_cmds.py``,
``cli/sweep_cmds.py``, ``cli/misc_cmds.py``, ``cli/setup_cmds.py``) and register on :data:`app`; ``cli/main.py`` imports
them and holds the single error boundary.
"""

from __future__ import annotations

import enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from dynarm_cli import __version__

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.report.select import ReportResult
    from dynarm_cli.runs.dataset import Dataset
    from dynarm_cli.scenario import Scenario


def command_group(name: str, help_text: str) -> typer.Typer:
    """A typer application with dynarm's settings: help when called bare, no shell completion,
    plain tracebacks (the error boundary in ``cli/main.py`` prints expected errors) and plain
    click help. Rich markup mode ate "[default: ...]" in help strings, showed flags as
    "--help <bool>" and folded choices mid-word at 80 columns (tests/test_cli_help.py)."""
    return typer.Typer(
        name=name,
        help=help_text,
        no_args_is_help=True,
        add_completion=False,
        pretty_exceptions_enable=False,
        rich_markup_mode=None,
    )


app = command_group(
    "dynarm", "Torque-thrust integrated inverse dynamics for rotor-distributed manipulators."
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


class BagCompression(str, enum.Enum):
    """Chunk compression of ROS 1 bags (as ``rosbag record --lz4`` / ``--bz2``)."""

    none = "none"
    lz4 = "lz4"
    bz2 = "bz2"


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


def _load(scenario: Path | None, **overrides: enum.Enum | str | None) -> Scenario:
    """``scenario`` (default: the embedded one) with command-line ``overrides``; a choice option
    (an enum) overrides by its value."""
    from dynarm_cli.scenario import default_scenario, load_scenario, with_overrides

    s = default_scenario() if scenario is None else load_scenario(scenario)
    values = {k: v.value if isinstance(v, enum.Enum) else v for k, v in overrides.items()}
    return with_overrides(s, **values)


ScenarioArg = Annotated[
    Path | None,
    typer.Argument(
        help="Scenario YAML; omitted: the embedded default (paper Fig. 5/6 task, case C).",
        dir_okay=False,
    ),
]

#: ``--solver``, as ``plan`` and ``simulate`` take it.
SolverOpt = Annotated[
    str | None,
    typer.Option(
        "--solver",
        metavar="<name>",
        help="QP backend (any installed one, see 'dynarm solvers').",
    ),
]

#: ``--case``, as ``plan`` and ``simulate`` take it.
CaseOpt = Annotated[Case | None, typer.Option("--case", help="Table III weight case.")]


#: The options of a command that reads recorded runs (``analyze``, ``report``): how bags map to
#: quantities and which robot model they are read with. ``--robot``'s default is the command's.
TopicsOpt = Annotated[
    Path | None,
    typer.Option("--topics", help="Topic-map YAML for bags (default: the authors' map)."),
]
RobotOpt = Annotated[
    str | None,
    typer.Option(
        "--robot",
        help="Robot YAML or built-in name the bags are read with (FK, limits; analyze: the ID "
        "check).",
    ),
]
UrdfOpt = Annotated[
    Path | None,
    typer.Option("--urdf", help="URDF to use instead of the robot file's (same joint names)."),
]
NamespaceOpt = Annotated[
    str | None, typer.Option("--namespace", help="Robot namespace of the bag topics.")
]
MsgDirOpt = Annotated[
    list[Path] | None,
    typer.Option("--msg-dir", metavar="<dir>", help="Extra .msg definitions (repeatable)."),
]
#: ``--animate`` of the commands that draw a report.
AnimateOpt = Annotated[
    bool,
    typer.Option(
        "--animate", help="Embed the first run's arm in motion (OUT/arm.gif) in the HTML."
    ),
]
#: ``logs`` of a command that reads recorded runs.
RunsArg = Annotated[
    list[Path],
    typer.Argument(
        help="Runs: each a dynarm MCAP log, a bag (ROS 1 .bag, ROS 2 directory, .mcap or .db3), "
        "or 'a.bag,b.bag' for a split run.",
    ),
]


#: Default output folder of each mode under ``out/<scenario name>/``: a plan and a simulation of
#: one scenario keep their own ``summary.json``.
MODE_OUT_DIRS = {"plan": "plan", "simulate": "sim", "tune": "tune", "size": "size"}


def default_out_dir(scenario_name: str, mode: str) -> Path:
    """``out/<scenario name>/<plan|sim|tune|size>``, relative to the working directory."""
    return Path("out") / scenario_name / MODE_OUT_DIRS.get(mode, mode)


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


class Controller(str, enum.Enum):
    """Controllers of the paper's Table I."""

    integrated = "integrated"
    separated = "separated"
    quasi_static = "quasi_static"


class Mode(str, enum.Enum):
    """Plan or simulate."""

    plan = "plan"
    simulate = "simulate"


def _write_report(
    runs: list[Dataset],
    out: Path,
    formats: tuple[str, ...],
    robot: RobotModel | None = None,
    animate: bool = False,
) -> None:
    """Draw the report of ``runs`` into ``out``; say which figures were skipped and why.
    ``animate``: the HTML also embeds ``out/arm.gif``, the first run's arm in motion."""
    from dynarm_cli.report import build_report

    sections = []
    if animate and "html" in formats:
        from dynarm_cli.cli.animate_cmds import animate_run, run_robot
        from dynarm_cli.report.animation import AnimationError, animation_section

        first = runs[0]
        shown = robot if robot is not None and first.log is None else run_robot(first, None)
        try:
            animation = animate_run(first, out / "arm.gif", shown, fps=12.0, dpi=72.0).path
            sections.append(animation_section(animation))
        except AnimationError as exc:
            typer.echo(f"animation not drawn: {exc}", err=True)
        else:
            typer.echo(f"animation: {animation}")
    _print_report_result(build_report(runs, out, formats, robot=robot, extra_sections=sections))


def _print_report_result(result: ReportResult) -> None:
    """Say which figures were skipped and why (stderr), and the report files written."""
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


def _runs(logs: list[Path]) -> list[list[Path]]:
    """Each argument is one run; ``a.bag,b.bag`` joins the files of one split run."""
    return [[Path(p) for p in str(arg).split(",") if p] for arg in logs]
