"""The arm of a recorded run at the frames of an animation (:func:`arm_motion`).

Works from any :class:`~dynarm_cli.runs.dataset.Dataset`: plan and simulation logs and analysed
robot bags. The links are the run's own TF frames (``/tf`` of a dynarm log or a bag,
:meth:`~dynarm_cli.runs.dataset.Dataset.link_frames`); a run without TF is drawn by forward
kinematics of its joint angles (``q_true``, else ``q_meas``, else ``q_id``) on a robot model.
Thrust arrows start at each rotor along its thrust axis (rotor frame +z), ``λ · scale`` long
(λ: applied thrust, else the ID's, else the command). The frames are one every ``speed / fps``
seconds of the run. :mod:`dynarm_cli.report.animation` draws them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from dynarm_cli.errors import DynarmError
from dynarm_cli.quaternion import quat_multiply, quat_rotate
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.runs.sources.tf import TfEdges, compose

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel

__all__ = [
    "THRUST_SCALE",
    "AnimationError",
    "ArmMotion",
    "arm_motion",
    "check_playback",
    "choose_view",
    "frame_times",
]

#: Default thrust arrow length per newton [m/N] (as the log's thrust markers).
THRUST_SCALE = 0.01
#: The joint-angle quantities the arm is drawn from without TF, in order of preference.
_Q_SOURCES = ("q_true", "q_meas", "q_id")
#: The thrust quantities of the arrows, in order of preference.
_THRUST_SOURCES = ("thrust_applied", "thrust_id", "thrust")


class AnimationError(DynarmError):
    """The animation cannot be made (bad option, output, or a run without the data it needs)."""


@dataclass(frozen=True)
class ArmMotion:
    """The arm at each animation frame, world frame [m].

    Attributes:
        t: ``(F,)`` run time of each frame [s].
        segments: ``(F, S, 2, 3)`` links, parent frame origin → child frame origin.
        rotor_pos: ``(F, R, 3)`` rotor origins.
        thrust_vec: ``(F, R, 3)`` thrust arrows (thrust axis × λ × :attr:`thrust_scale`) [m].
        ee: ``(F, 3)`` end-effector position (NaN where unknown).
        ee_trace: ``(M, 3)`` the end-effector path at up to 2000 instants of the run.
        trace_end: ``(F,)`` how many points of :attr:`ee_trace` lie at or before each frame.
        target: ``(F, 3)`` end-effector target (NaN where the run has none).
        target_path: ``(M, 3)`` the whole target path.
        label: what the run is: ``plan``, ``simulation`` or ``robot``.
        name: the run's name.
        thrust_scale: arrow length per newton [m/N].
        source: where the links came from (``/tf``, or FK of which joint angles).
    """

    t: np.ndarray
    segments: np.ndarray
    rotor_pos: np.ndarray
    thrust_vec: np.ndarray
    ee: np.ndarray
    ee_trace: np.ndarray
    trace_end: np.ndarray
    target: np.ndarray
    target_path: np.ndarray
    label: str
    name: str
    thrust_scale: float
    source: str

    @property
    def n_frames(self) -> int:
        """Number of frames ``F``."""
        return int(self.t.size)


def frame_times(duration: float, fps: float, speed: float) -> np.ndarray:
    """Run times [s] of the frames: every ``speed / fps`` s from 0 to ``duration``."""
    step = speed / fps
    n = math.floor(duration / step + 1e-9) + 1
    return np.arange(n) * step


def check_playback(fps: float, speed: float) -> None:
    if not (math.isfinite(fps) and 1.0 <= fps <= 120.0):
        raise AnimationError(f"--fps {fps:g}: allowed 1 ... 120 frames per second")
    if not (math.isfinite(speed) and 0.01 <= speed <= 100.0):
        raise AnimationError(f"--speed {speed:g}: allowed 0.01 ... 100 (run seconds per second)")


def _run_label(ds: Dataset) -> str:
    if ds.log is not None:
        return "plan" if ds.log.meta.kind == "plan" else "simulation"
    if ds.source_format == "dynarm":
        return "simulation" if ds.has("q_true") else "plan"
    return "robot"


def _fk_edges(ds: Dataset, robot: RobotModel, rows: np.ndarray) -> tuple[TfEdges, str]:
    """The robot's TF edges at the frame rows, from the run's joint angles."""
    from dynarm_cli.model.tf_tree import robot_scene

    name = next((n for n in _Q_SOURCES if ds.has(n)), None)
    if name is None:
        raise AnimationError(
            f"run {ds.name}: no /tf and no joint angles ({', '.join(_Q_SOURCES)}) to draw the "
            "arm from"
        )
    q = ds.get(name, list(robot.joint_names))[rows]
    missing = [
        j for j, col in zip(robot.joint_names, q.T, strict=True) if not np.isfinite(col).any()
    ]
    if missing:
        raise AnimationError(
            f"run {ds.name}: {name} has no values for joints {', '.join(missing)} of robot "
            f"{robot.name}"
        )
    q = np.where(np.isfinite(q), q, 0.0)
    scene = robot_scene(robot)
    tf = TfEdges()
    for (parent, child), row in zip(scene.static_edges, scene.static_transforms, strict=True):
        tf.add(parent, child, 0, tuple(row), static=True)
    placements = scene.placements(q)
    for k in range(rows.size):
        for e, (parent, child) in enumerate(scene.moving_edges):
            tf.add(parent, child, k, tuple(placements[k, e]), static=False)
    return tf, f"forward kinematics of {name} on robot {robot.name}"


def arm_motion(
    ds: Dataset,
    robot: RobotModel | None = None,
    *,
    fps: float = 20.0,
    speed: float = 1.0,
    thrust_scale: float = THRUST_SCALE,
) -> ArmMotion:
    """Sample ``ds`` at the animation frames (see the module docstring).

    Args:
        ds: the run.
        robot: its robot model: where its rotors and end effector sit, and the kinematics of a
            run without ``/tf`` (``None``: rotors and end effector found by frame name).
        fps: frames per second of video.
        speed: run seconds per second of video.
        thrust_scale: arrow length per newton [m/N].

    Raises:
        AnimationError: bad ``fps`` / ``speed``, a run without steps, or without TF and without
            joint angles (or robot) to draw the arm from.
    """
    check_playback(fps, speed)
    if ds.n_steps == 0:
        raise AnimationError(f"run {ds.name} has no steps to animate")
    times = frame_times(ds.duration, fps, speed)
    rows = np.clip(np.searchsorted(ds.t - ds.t[0], times - 1e-12), 0, ds.n_steps - 1)
    frames = ds.link_frames()
    if frames is not None:
        pos = frames.position[rows]
        quat = frames.orientation[rows]
        names, parents = frames.names, frames.parents
        source = "/tf"
    elif robot is not None:
        tf, source = _fk_edges(ds, robot, rows)
        composed = compose(tf)
        assert composed is not None
        pos, quat = composed.position, composed.orientation
        names = composed.names
        parents = tuple(tf.edges[n].parent for n in names)
    else:
        raise AnimationError(
            f"run {ds.name} has no /tf: give the robot (--robot) to draw it by forward kinematics"
        )
    index = {n: i for i, n in enumerate(names)}
    segs = [(index[p], index[c]) for c, p in zip(names, parents, strict=True) if p in index]
    segments = np.stack([np.stack((pos[:, a], pos[:, b]), axis=1) for a, b in segs], axis=1)
    lengths = np.linalg.norm(segments[:, :, 1] - segments[:, :, 0], axis=-1)
    segments = segments[:, np.nanmax(lengths, axis=0) > 1e-9]
    rotor_pos, rotor_axis, rotor_labels = _rotors(ds, robot, names, pos, quat)
    thrust = np.zeros((rows.size, len(rotor_labels)))
    name = next((n for n in _THRUST_SOURCES if ds.has(n)), None)
    if name is not None and rotor_labels:
        thrust = ds.get(name, list(rotor_labels))[rows]
    ee = _end_effector(ds, robot, names, pos, rows)
    trace_rows = np.unique(
        np.linspace(0, ds.n_steps - 1, min(ds.n_steps, 2000)).round().astype(int)
    )
    trace = _ee_trace(ds, robot, names, frames, trace_rows)
    if trace is None:  # the end effector only at the frames
        trace, trace_end = ee, np.arange(1, rows.size + 1)
    else:
        trace_end = np.searchsorted(trace_rows, rows, side="right")
    target_all = ds.get("ee_pos_target", ["x", "y", "z"]) if ds.has("ee_pos_target") else None
    target = target_all[rows] if target_all is not None else np.full((rows.size, 3), np.nan)
    path = (
        target_all[np.isfinite(target_all).all(axis=1)]
        if target_all is not None
        else np.zeros((0, 3))
    )
    return ArmMotion(
        t=times,
        segments=segments,
        rotor_pos=rotor_pos,
        thrust_vec=rotor_axis * (np.nan_to_num(thrust) * thrust_scale)[..., None],
        ee=ee,
        ee_trace=trace,
        trace_end=trace_end,
        target=target,
        target_path=path,
        label=_run_label(ds),
        name=ds.log.meta.scenario_name if ds.log is not None else ds.name,
        thrust_scale=thrust_scale,
        source=source,
    )


def _rotors(
    ds: Dataset,
    robot: RobotModel | None,
    names: Sequence[str],
    pos: np.ndarray,
    quat: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, tuple[str, ...]]:
    """``(F, R, 3)`` rotor origins, ``(F, R, 3)`` thrust axes and the rotor labels."""
    index = {n: i for i, n in enumerate(names)}
    frames: list[tuple[str, int, np.ndarray]] = []
    if robot is not None:
        from dynarm_cli.model.tf_tree import robot_scene

        scene = robot_scene(robot)
        for label, frame, pose in zip(
            robot.rotor_names, scene.rotor_frames, scene.rotor_poses, strict=True
        ):
            if frame in index:
                frames.append((label, index[frame], pose))
    else:
        identity = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        frames = [(r, index[r], identity) for r in ds.rotor_names if r in index]
    f = pos.shape[0]
    if not frames:
        return np.zeros((f, 0, 3)), np.zeros((f, 0, 3)), ()
    link = np.array([i for _, i, _ in frames])
    poses = np.array([p for _, _, p in frames])
    q_link = quat[:, link]
    origin = pos[:, link] + quat_rotate(
        q_link, np.broadcast_to(poses[:, :3], q_link[..., :3].shape)
    )
    q_rotor = quat_multiply(q_link, np.broadcast_to(poses[:, 3:], q_link.shape))
    axis = quat_rotate(q_rotor, np.broadcast_to([0.0, 0.0, 1.0], origin.shape))
    return origin, axis, tuple(label for label, _, _ in frames)


def _end_effector(
    ds: Dataset, robot: RobotModel | None, names: Sequence[str], pos: np.ndarray, rows: np.ndarray
) -> np.ndarray:
    if robot is not None:
        frame = robot.model.frames[robot.ee_frame_id].name
        if frame in names:
            return np.asarray(pos[:, list(names).index(frame)])
    for name in ("ee_pos_gt", "ee_pos_meas"):
        if ds.has(name):
            return np.asarray(ds.get(name, ["x", "y", "z"])[rows])
    return np.full((rows.size, 3), np.nan)


def _ee_trace(
    ds: Dataset, robot: RobotModel | None, names: Sequence[str], frames: Any, rows: np.ndarray
) -> np.ndarray | None:
    """``(M, 3)`` end-effector positions at ``rows``, from the run's TF frames or its logged
    position; ``None`` when neither has it (FK runs: the frames only)."""
    if frames is not None and robot is not None:
        frame = robot.model.frames[robot.ee_frame_id].name
        if frame in frames.names:
            return np.asarray(frames.position[rows, frames.index(frame)])
    for name in ("ee_pos_gt", "ee_pos_meas"):
        if ds.has(name):
            return np.asarray(ds.get(name, ["x", "y", "z"])[rows])
    return None


def choose_view(motion: ArmMotion) -> str:
    """The view of the plane the arm lies and moves in: ``xz``, ``yz`` or ``xy`` looks along
    the world axis its links spread least along (over every frame), so a planar arm is seen
    face-on and never down its length; ``3d`` when it spreads along all three (the smallest
    spread above a quarter of the largest)."""
    pts = motion.segments.reshape(-1, 3)
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.shape[0] < 2:
        return "xz"
    spread = pts.std(axis=0)
    if spread.max() <= 0.0:
        return "xz"
    normal = int(np.argmin(spread))
    if spread[normal] > 0.25 * spread.max():
        return "3d"
    return {0: "yz", 1: "xz", 2: "xy"}[normal]
