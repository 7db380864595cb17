"""``dynarm animate``: the arm in motion as an MP4 or GIF, from any recorded run."""

from __future__ import annotations

import enum
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any

import typer

from dynarm_cli.cli.app import MsgDirOpt, NamespaceOpt, TopicsOpt, app

if TYPE_CHECKING:
    from dynarm_cli.report.animation import AnimationResult
    from dynarm_cli.runs.dataset import Dataset


class View(str, enum.Enum):
    """Views of ``dynarm animate``."""

    auto = "auto"
    xz = "xz"
    yz = "yz"
    xy = "xy"
    d3 = "3d"


def run_robot(ds: Dataset, robot: str | None) -> Any:
    """The robot a run is drawn with: ``--robot``, else a dynarm log's own robot (``None``
    when it cannot be loaded: the run's TF frames are then matched by name)."""
    from dynarm_cli.cli.log_cmds import _robot_for

    if robot is not None:
        return _robot_for(robot)
    if ds.log is None:
        return None
    from dynarm_cli.errors import DynarmError
    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.report.kinematics import SnapshotUnavailableError, _robot_file

    try:
        model = RobotModel.from_file(_robot_file(ds.log))
    except (SnapshotUnavailableError, DynarmError):
        return None
    if tuple(model.joint_names) != tuple(ds.log.meta.joint_names):
        return None
    return model


def animate_run(
    ds: Dataset,
    out: Path,
    robot: Any,
    *,
    fps: float = 20.0,
    speed: float = 1.0,
    view: str = "auto",
    dpi: float = 100.0,
) -> AnimationResult:
    """Sample and draw one run (the library calls :func:`animate` and ``--animate`` make)."""
    from dynarm_cli.report.animation import arm_motion, write_animation

    motion = arm_motion(ds, robot, fps=fps, speed=speed)
    return write_animation(motion, out, fps=fps, view=view, dpi=dpi)


@app.command()
def animate(
    log: Annotated[
        str,
        typer.Argument(
            help="A dynarm plan or sim log, or a robot bag ('a.bag,b.bag' for a split run).",
            show_default=False,
        ),
    ],
    out: Annotated[
        Path | None,
        typer.Option("-o", "--out", help="Output .mp4 or .gif [default: arm.mp4 next to the log]."),
    ] = None,
    fps: Annotated[float, typer.Option("--fps", help="Frames per second of video.")] = 20.0,
    speed: Annotated[
        float, typer.Option("--speed", help="Playback speed: run seconds per video second.")
    ] = 1.0,
    view: Annotated[
        View, typer.Option("--view", help="auto: the plane of motion; or xz, yz, xy, 3d.")
    ] = View.auto,
    dpi: Annotated[float, typer.Option("--dpi", help="Resolution (6.4 x 4.8 in).")] = 100.0,
    robot: Annotated[
        str | None,
        typer.Option(
            "--robot",
            help="Robot YAML or built-in name (rotors, end effector; FK of a run without /tf) "
            "[default: a dynarm log's own robot].",
        ),
    ] = None,
    topics: TopicsOpt = None,
    msg_dir: MsgDirOpt = None,
    namespace: NamespaceOpt = None,
) -> None:
    """Animate the arm of a run: links, rotors, thrust arrows scaled by λ, target path.

    The links are the run's /tf frames (dynarm logs, bags with /tf), else forward kinematics
    of its joint angles on --robot. Written atomically (docs/animation.md).
    """
    from dynarm_cli.cli.log_cmds import _load_runs
    from dynarm_cli.pipeline.outputs import check_output
    from dynarm_cli.report.animation import SUFFIXES, AnimationError

    files = [Path(p) for p in log.split(",") if p]
    target = out if out is not None else files[0].with_name("arm.mp4")
    if target.suffix.lower() not in SUFFIXES:
        raise AnimationError(
            f"-o {target}: unknown suffix {target.suffix or '(none)'!r} "
            f"(allowed: {', '.join(SUFFIXES)})"
        )
    check_output(target, "file")
    (ds,) = _load_runs([Path(log)], topics, msg_dir, namespace)
    result = animate_run(
        ds, target, run_robot(ds, robot), fps=fps, speed=speed, view=view.value, dpi=dpi
    )
    typer.echo(
        f"animation: {result.path} ({result.frames} frames at {result.fps:g} fps, view "
        f"{result.view}, {result.seconds:.1f} s)"
    )
