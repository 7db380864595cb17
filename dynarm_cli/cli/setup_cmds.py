"""``dynarm robots`` and ``dynarm init``: what is built in, and a starter set to edit."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from dynarm_cli.cli.app import app

if TYPE_CHECKING:
    from dynarm_cli.model.summary import RobotSummary


def _robot_files(robots: list[str]) -> list[Path]:
    """Robot files of the arguments (built-in names or paths); all built-ins if none."""
    from dynarm_cli.errors import RobotModelError
    from dynarm_cli.resources import builtin_robot_file, builtin_robot_names
    from dynarm_cli.scenario import resolve_robot_file

    if not robots:
        names = builtin_robot_names()
        if not names:
            raise RobotModelError("no built-in robots installed; reinstall dynarm")
        return [p for p in map(builtin_robot_file, names) if p is not None]
    files = []
    for robot in robots:
        path = resolve_robot_file(robot, Path.cwd())
        if path is None:
            raise RobotModelError(
                f"{robot}: no such robot file or built-in robot (allowed: a robot YAML, a folder "
                f"with a robot.yaml, or one of {', '.join(builtin_robot_names()) or 'none installed'})"
            )
        files.append(path)
    return files


@app.command()
def robots(
    robot: Annotated[
        list[str] | None,
        typer.Argument(
            help="Built-in robot names or robot files (robot.yaml or its folder); "
            "omitted: every built-in robot."
        ),
    ] = None,
    as_json: Annotated[
        bool, typer.Option("--json", help="Print JSON (units in its 'units' key).")
    ] = False,
) -> None:
    """Joints, rotors, limits, mass and thrust-to-weight of robots.

    Mass is that of the links the joints move (the fixed root link apart), from the URDF;
    thrust-to-weight is the rotors' summed maximum thrust over that weight.
    """
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.model.summary import UNITS, summarize_robot

    summaries = [summarize_robot(RobotModel.from_file(p)) for p in _robot_files(robot or [])]
    if as_json:
        doc = {"units": UNITS, "robots": [s.to_json() for s in summaries]}
        typer.echo(json.dumps(doc, indent=2, ensure_ascii=False))
        return
    _print_robots(summaries, "built-in robots" if not robot else "robots")


def _fmt(value: float) -> str:
    return f"{value:.4g}"


def _range(low: float, high: float, digits: int = 4) -> str:
    """``±h`` for a symmetric range, else ``low … high``."""
    if low == -high:
        return f"±{high:.{digits}g}"
    return f"{low:.{digits}g} … {high:.{digits}g}"


def _print_robots(summaries: list[RobotSummary], title: str) -> None:
    """An overview table, then each robot's joints and rotors (fits 80 columns).

    Joints are counted as skeleton + vectoring; mass is the moving mass. Position ranges are in
    the URDF and in ``--json``.
    """
    from rich import box
    from rich.console import Console
    from rich.markup import escape
    from rich.table import Table

    def table(title: str, columns: tuple[str, ...], left: int) -> Table:
        t = Table(title=escape(title), title_justify="left", box=box.SIMPLE_HEAD, pad_edge=False)
        for i, col in enumerate(columns):
            t.add_column(escape(col), justify="left" if i < left else "right", min_width=len(col))
        return t

    con = Console()
    overview = table(
        title,
        ("robot", "joints", "rotors", "thrust [N]", "mass [kg]", "thrust/weight"),
        1,
    )
    for s in summaries:
        ranges = sorted({(r.thrust_min, r.thrust_max) for r in s.rotors})
        overview.add_row(
            escape(s.name),
            f"{len(s.skeleton_joints)} + {len(s.vectoring_joints)}",
            str(len(s.rotors)),
            ", ".join(_range(lo, hi) for lo, hi in ranges),
            f"{s.moving_mass:.3f}",
            "-" if s.thrust_to_weight is None else f"{s.thrust_to_weight:.2f}",
        )
    con.print(overview)
    for s in summaries:
        ratio = "-" if s.thrust_to_weight is None else f"{s.thrust_to_weight:.2f}"
        root = (
            "floating base"
            if s.fixed_base_mass == 0.0
            else f"+ {s.fixed_base_mass:.3f} kg fixed root"
        )
        con.print(
            f"\n[bold]{escape(s.name)}[/] ({escape(s.robot_file)})\n"
            f"end effector: frame {escape(s.end_effector_frame)}; mass {s.moving_mass:.3f} kg "
            f"moving ({root}); Σ thrust max "
            f"{_fmt(s.thrust_max_total)} N = {ratio} × weight (g = {s.gravity:.4g} m/s²)"
        )
        joints = table(
            f"{s.name}: joints (torque limits rated and peak)",
            ("joint", "role", "rated [N·m]", "peak [N·m]", "velocity [rad/s]"),
            2,
        )
        for j in s.joints:
            joints.add_row(
                escape(j.name),
                "skeleton" if j.rotor is None else f"tilts {escape(j.rotor)}",
                _fmt(j.rated_torque),
                _fmt(j.peak_torque),
                _fmt(j.velocity),
            )
        con.print(joints)
        rotors = table(
            f"{s.name}: rotors", ("rotor", "frame", "thrust [N]", "σ [m]", "vectoring joints"), 2
        )
        rotors.columns[-1].justify = "left"
        for r in s.rotors:
            rotors.add_row(
                escape(r.name),
                escape(r.frame),
                _range(r.thrust_min, r.thrust_max),
                f"{r.sigma:+.4g}",
                escape(", ".join(r.vectoring_joints) or "none (fixed)"),
            )
        con.print(rotors)


@app.command()
def init(
    directory: Annotated[Path, typer.Argument(help="Folder to write into (created if missing).")],
    force: Annotated[
        bool, typer.Option("--force", help="Replace files of the set that already exist.")
    ] = False,
) -> None:
    """Write a starter set: scenarios, a robot template, a sample bag.

    The folder gets the paper's scenarios and sweeps (scenarios/), a robot template with every key
    explained (robots/my_robot/), a scenario on it (my_robot_swing.yaml), the sample robot bag
    (samples/robot_run.bag) and README.txt saying what to run. Existing files are never
    replaced unless --force is given.
    """
    from dynarm_cli.pipeline.outputs import check_output
    from dynarm_cli.pipeline.starter import write_starter_set

    check_output(directory, "dir")
    written = write_starter_set(directory, force=force)
    for path in written:
        typer.echo(str(path))
    typer.echo(f"{len(written)} files in {directory}; next: see {directory / 'README.txt'}")
