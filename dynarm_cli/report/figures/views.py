"""What of a log a panel shows: sampled steps, the joints that matter, the world plane."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from dynarm_cli.log.records import LogData
from dynarm_cli.report.select import LogInfo

#: Largest number of points drawn per line.
MAX_POINTS = 1000
#: Names of the world axes, by index.
AXIS_NAMES = "xyz"


def sample_index(n: int, max_points: int = MAX_POINTS) -> np.ndarray:
    """Indices of at most ``max_points`` (+1) evenly strided steps of ``n``, the last included."""
    if n <= max_points:
        return np.arange(n)
    stride = math.ceil(n / max_points)
    return np.unique(np.r_[np.arange(0, n, stride), n - 1])


def skeleton_index(log: LogData) -> list[int]:
    """Columns of the skeleton joints (every joint when the log names none)."""
    meta = log.meta
    names = meta.skeleton_joints or meta.joint_names
    return [meta.joint_names.index(n) for n in names]


def main_axis(points: np.ndarray) -> int:
    """World axis (0 = x, 1 = y, 2 = z) along which ``points`` ``(N, 3)`` spread most."""
    return int(np.argmax(np.ptp(points, axis=0))) if len(points) else 2


def _ordered(a: int, b: int) -> tuple[int, int]:
    """(horizontal, vertical) axes of a view: z is vertical when it is in the plane."""
    if b == 2 or a == 2:
        return (b, a) if a == 2 else (a, b)
    return (min(a, b), max(a, b))


def view_plane(ee: np.ndarray, body: np.ndarray | None = None) -> tuple[int, int]:
    """World plane ``(horizontal, vertical)`` of a side view of a motion.

    The plane holds the axis the end effector ``ee`` ``(N, 3)`` moves most along. Without the
    robot's points ``body`` ``(M, 3)`` the second axis is the end effector's second-widest
    range (the plane of a path). With them, it is the axis of the other two along which the arm
    and its end effector spread most, so the view is across the arm, never along it: x–z for
    the paper's vertical swing-up, x–y (from above) for the figure-eight drawn by an arm along
    x, whose y–z view looks down the arm. Ties prefer z, then x, then y.
    """
    spread = np.ptp(ee, axis=0) if len(ee) else np.zeros(3)
    order = sorted(range(3), key=lambda a: (-round(float(spread[a]), 6), (1, 2, 0)[a]))
    main, second = order[0], order[1]
    if body is not None and len(body):
        reach = np.ptp(np.concatenate([body, ee]), axis=0)
        others = [a for a in range(3) if a != main]
        second = max(others, key=lambda a: (round(float(reach[a]), 6), (0, -1, 1)[a]))
    return _ordered(main, second)


def task_plane(info: LogInfo) -> tuple[int, int]:
    """Axes of the task's plane (``task.plane``, e.g. ``"yz"``), else of the target's spread."""
    plane = str(info.task.get("plane", "")) if info.task is not None else ""
    if len(plane) == 2 and all(c in AXIS_NAMES for c in plane) and plane[0] != plane[1]:
        return AXIS_NAMES.index(plane[0]), AXIS_NAMES.index(plane[1])
    return view_plane(info.log.ee_pos_target)


def task_end(info: LogInfo) -> float | None:
    """Planned end time of the task [s] (``duration`` or the last waypoint time, plus
    ``hold_after``), or ``None`` when the task does not say."""
    task = info.task or {}
    hold = task.get("hold_after", 0.0)
    end = task.get("duration")
    if end is None and isinstance(task.get("times"), list) and task["times"]:
        end = task["times"][-1]
    try:
        return float(end) + float(hold or 0.0) if end is not None else None
    except (TypeError, ValueError):
        return None


def relevant_columns(
    arrays: Sequence[np.ndarray], columns: Sequence[int], fraction: float = 0.01
) -> tuple[list[int], list[int]]:
    """Split ``columns`` into those whose peak |value| over ``arrays`` reaches ``fraction`` of
    the largest peak, and the negligible rest (e.g. yaw joints of a motion in a vertical plane).
    """
    if not columns:
        return [], []
    peaks = np.zeros(len(columns))
    for arr in arrays:
        if arr.size:
            peaks = np.maximum(peaks, np.max(np.abs(arr[:, list(columns)]), axis=0))
    top = float(np.max(peaks))
    keep = [c for c, p in zip(columns, peaks, strict=True) if p >= fraction * top]
    return keep, [c for c in columns if c not in keep]
