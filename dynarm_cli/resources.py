"""Files shipped with dynarm, found through :mod:`importlib.resources`.

Everything dynarm ships as data lives under the package's ``data/`` folder, in a source checkout
and in an installed wheel alike:

* ``data/robots/<name>/robot.yaml`` — the built-in robots; in the repository this is a link to the
  top-level ``robots/`` folder, and the wheel holds the files themselves;
* ``data/scenarios/`` — the paper's scenarios and sweeps (a link to the top-level ``scenarios/``);
* ``data/default_scenario.yaml``, ``data/paper_suite.yaml`` — the embedded defaults;
* ``data/topic_maps/``, ``data/msg/`` — the authors' ROS topic layout and message definitions;
* ``data/samples/`` — small sample files (a robot bag in the authors' layout).

No lookup goes through the repository root: an installed package never has one.
"""

from __future__ import annotations

import re
from importlib.resources import files
from pathlib import Path

from dynarm_cli.errors import ResourceError

__all__ = [
    "ROBOT_FILE",
    "builtin_robot_file",
    "builtin_robot_names",
    "data_dir",
    "default_scenario_file",
    "default_topic_map_file",
    "msg_dir",
    "paper_suite_file",
    "robots_dir",
    "samples_dir",
    "scenarios_dir",
]

#: Name of the robot description inside a robot folder.
ROBOT_FILE = "robot.yaml"

_BUILTIN_NAME = re.compile(r"[A-Za-z0-9_.-]+")


def data_dir() -> Path:
    """The package's data folder (a real directory: dynarm does not run from a zip archive)."""
    root = files("dynarm_cli").joinpath("data")
    path = Path(str(root))
    if not path.is_dir():
        raise ResourceError(
            f"{path}: dynarm's data folder is missing; reinstall dynarm (pip install --force-reinstall dynarm)"
        )
    return path


def robots_dir() -> Path:
    """Folder of the built-in robots, one sub-folder each with a ``robot.yaml``."""
    return data_dir() / "robots"


def scenarios_dir() -> Path:
    """Folder of the shipped scenarios (paper Figs. 5-9, a dynarm4x2 task) and ``sweeps/``."""
    return data_dir() / "scenarios"


def samples_dir() -> Path:
    """Folder of the shipped sample files (e.g. ``robot_run.bag``)."""
    return data_dir() / "samples"


def default_topic_map_file() -> Path:
    """The topic map of the authors' ROS system (``jsk_dynarm``)."""
    return data_dir() / "topic_maps" / "jsk_dynarm.yaml"


def msg_dir() -> Path:
    """The shipped ROS message definitions (``spinal/msg/FourAxisCommand.msg``)."""
    return data_dir() / "msg"


def default_scenario_file() -> Path:
    """The embedded default scenario (paper Fig. 5/6 task, Table III case C)."""
    return data_dir() / "default_scenario.yaml"


def paper_suite_file() -> Path:
    """The embedded default suite of ``dynarm run`` (paper Figs. 5-9 and the Table I baselines)."""
    return data_dir() / "paper_suite.yaml"


def builtin_robot_names() -> list[str]:
    """Names of the built-in robots, sorted (empty if the data folder has none)."""
    try:
        folder = robots_dir()
        return sorted(p.parent.name for p in folder.glob(f"*/{ROBOT_FILE}") if p.is_file())
    except (OSError, ResourceError):
        return []


def builtin_robot_file(name: str) -> Path | None:
    """The ``robot.yaml`` of the built-in robot ``name``, or ``None`` if there is none."""
    if not _BUILTIN_NAME.fullmatch(name) or name in (".", ".."):
        return None
    try:
        path = robots_dir() / name / ROBOT_FILE
    except ResourceError:
        return None
    return path if path.is_file() else None
