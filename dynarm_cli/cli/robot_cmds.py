"""``dynarm robot import``: a URDF/xacro robot file in the jsk_aerial_robot convention → robot.yaml."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from dynarm_cli.cli.app import app, command_group

robot_app = command_group("robot", "Import a URDF or xacro robot as a dynarm robot file.")
app.add_typer(robot_app, name="robot")


def default_output(source: Path) -> Path:
    """``<stem>.robot.yaml`` in the current directory (stem: the name before its first dot)."""
    return Path(f"{source.name.split('.')[0] or 'robot'}.robot.yaml")


@robot_app.command("import")
def import_(
    file: Annotated[
        Path,
        typer.Argument(help="URDF or xacro file (rotors: continuous joints rotorN → thrustN)."),
    ],
    arg: Annotated[
        list[str] | None,
        typer.Option("--arg", help="xacro argument NAME:=VALUE; repeat for more.", metavar="K:=V"),
    ] = None,
    moment_ratio: Annotated[
        float | None,
        typer.Option(
            help="Counter-torque per newton of thrust, m > 0, in metres; sigma = -m * sign(rotor "
            "axis z). Default: the file's <m_f_rate>, else 0.0156 (dynarm3).",
            show_default=False,
        ),
    ] = None,
    ee: Annotated[
        str | None,
        typer.Option(
            "--ee",
            help="End-effector link. Default: the link fixed to the tip of the skeleton chain.",
            show_default=False,
        ),
    ] = None,
    name: Annotated[
        str | None,
        typer.Option(help="Robot name. Default: the URDF's robot name.", show_default=False),
    ] = None,
    output: Annotated[
        Path | None,
        typer.Option(
            "-o",
            "--output",
            help="Robot file to write. Default: ./<file stem>.robot.yaml.",
            show_default=False,
        ),
    ] = None,
) -> None:
    """Write a dynarm robot file for a robot file in the jsk_aerial_robot convention.

    Rotors, their vectoring joints and the skeleton joints are found by the convention; what was
    guessed is written as comments in the robot file.
    """
    from dynarm_cli.log.atomic import atomic_write
    from dynarm_cli.model.robot_import import import_robot
    from dynarm_cli.model.robot_yaml import render_robot_yaml
    from dynarm_cli.model.xacro_file import parse_xacro_args
    from dynarm_cli.pipeline.outputs import check_output

    target = check_output(output if output is not None else default_output(file), "file")
    result = import_robot(
        file,
        target,
        xacro_args=parse_xacro_args(arg or []),
        moment_ratio=moment_ratio,
        end_effector=ee,
        name=name,
    )
    for warning in result.description.warnings:
        typer.echo(f"xacro: {warning}", err=True)
    text = render_robot_yaml(result)
    with atomic_write(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    spec = result.spec
    n_vec = sum(len(r.vectoring_joints) for r in spec.rotors)
    typer.echo(
        f"robot {spec.name}: {len(spec.skeleton_joints)} skeleton joints, {len(spec.rotors)} "
        f"rotors ({', '.join(r.name for r in spec.rotors)}), {n_vec} vectoring joints, "
        f"{len(spec.locked_joints)} locked rotor joints"
    )
    typer.echo(f"end effector: {result.end_effector_reason}")
    typer.echo(f"rotor counter-torque: {result.sigma_rule}")
    typer.echo(f"wrote {target}")
