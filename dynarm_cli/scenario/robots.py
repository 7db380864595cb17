"""Resolution of a scenario's ``robot:`` value to a robot description file.

A bare name (no path separator) naming a built-in robot wins (found through
:mod:`dynarm_cli.resources`, never through the repository root); otherwise the value is a path,
relative to the scenario's folder unless absolute: a robot YAML file, or a directory holding
``robot.yaml``.
"""

from __future__ import annotations

from pathlib import Path

from dynarm_cli.resources import ROBOT_FILE, builtin_robot_file, builtin_robot_names

__all__ = ["builtin_robots", "resolve_robot_file", "robot_not_found_message"]


def builtin_robots() -> list[str]:
    """Names of the built-in robots (shipped in the package's ``data/robots/``), sorted."""
    return builtin_robot_names()


def _is_bare_name(robot: str) -> bool:
    """``robot`` has no path separator, so it may name a built-in robot."""
    return "/" not in robot and "\\" not in robot


def resolve_robot_file(robot: str, base_dir: Path) -> Path | None:
    """Resolve a scenario's ``robot`` value to an existing robot YAML, or ``None``.

    A bare name (no path separator) naming a built-in robot wins; otherwise ``robot`` is a path,
    relative to ``base_dir`` unless absolute. A directory is accepted if it has a ``robot.yaml``.
    """
    if _is_bare_name(robot):
        builtin = builtin_robot_file(robot)
        if builtin is not None:
            return builtin
    try:
        candidate = (base_dir / robot).resolve()
        if candidate.is_dir():
            candidate = candidate / ROBOT_FILE
        return candidate if candidate.is_file() else None
    except (OSError, ValueError, RuntimeError):
        return None


def robot_not_found_message(robot: str, base_dir: Path) -> str:
    """``robot: <what is wrong> (allowed: …)`` for a value :func:`resolve_robot_file` rejects."""
    try:
        candidate = (base_dir / robot).resolve()
        where = str(candidate)
        is_dir = candidate.is_dir()
    except (OSError, ValueError, RuntimeError):
        where, is_dir = robot, False
    names = ", ".join(builtin_robots()) or "none installed"
    if is_dir:
        return (
            f"robot: {where} is a directory without {ROBOT_FILE} (allowed: a builtin robot name "
            f"({names}), a robot YAML file or a directory holding {ROBOT_FILE}, relative to "
            f"{base_dir})"
        )
    return (
        f"robot: file not found: {where} (allowed: a builtin robot name ({names}) "
        f"or a path to a robot YAML relative to {base_dir})"
    )
