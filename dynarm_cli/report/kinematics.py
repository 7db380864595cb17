"""Forward kinematics of robot snapshots for Fig. 5(1) (Pinocchio; imported lazily).

The robot is the one the log was made with: ``meta.settings["robot_file"]`` when that file
exists, else the builtin robot ``meta.robot_name``. Positions are in the world frame {W} [m].
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from dynarm_cli.errors import DynarmError
from dynarm_cli.log.records import LogData, LogMeta

if TYPE_CHECKING:
    from dynarm_cli.model.robot import RobotModel


class SnapshotUnavailableError(Exception):
    """The robot model of a log cannot be loaded or does not match the log (message = reason)."""


@dataclass(frozen=True)
class Snapshot:
    """The robot at one instant, world frame [m].

    Attributes:
        t: time of the snapshot [s].
        links: ``(L, 2, 3)`` segments between consecutive skeleton joint origins (and the last
            one to the end effector).
        joints: ``(J, 3)`` skeleton joint origins (coincident origins once).
        rotor_pos: ``(Nr, 3)`` rotor frame origins.
        rotor_axis: ``(Nr, 3)`` unit thrust axes (rotor frame +z).
        thrust: ``(Nr,)`` thrust λ at that instant [N].
        ee: ``(3,)`` end-effector position.
    """

    t: float
    links: np.ndarray
    joints: np.ndarray
    rotor_pos: np.ndarray
    rotor_axis: np.ndarray
    thrust: np.ndarray
    ee: np.ndarray


def robot_file_of(meta: LogMeta) -> Path:
    """Robot YAML a log was made with: ``settings.robot_file`` when that file exists, else the
    builtin robot ``robot_name``; raise :class:`SnapshotUnavailableError` naming what was tried."""
    from dynarm_cli.scenario import resolve_robot_file

    logged = meta.settings.get("robot_file", "")
    if logged and Path(logged).is_file():
        return Path(logged)
    builtin = resolve_robot_file(meta.robot_name, Path.cwd()) if meta.robot_name else None
    if builtin is not None and builtin.is_file():
        return builtin
    tried = f"robot file {logged!r} does not exist and " if logged else ""
    raise SnapshotUnavailableError(f"{tried}robot {meta.robot_name!r} is not a builtin robot")


def _robot_file(log: LogData) -> Path:
    """Robot YAML of the log (:func:`robot_file_of` of its metadata)."""
    return robot_file_of(log.meta)


_ROBOTS: dict[str, RobotModel] = {}


def load_log_robot(log: LogData) -> RobotModel:
    """The robot model of ``log`` (see :func:`_robot_file`), loaded once per file version.

    Raises:
        SnapshotUnavailableError: no robot file, or it does not load.
    """
    from dynarm_cli.model.robot import RobotModel

    path = _robot_file(log)
    key = f"{path.resolve()}@{path.stat().st_mtime_ns}"
    if key not in _ROBOTS:
        try:
            _ROBOTS[key] = RobotModel.from_file(path)
        except DynarmError as exc:
            raise SnapshotUnavailableError(f"robot {path} does not load: {exc}") from exc
    return _ROBOTS[key]


def robot_snapshots(log: LogData, count: int = 8) -> list[Snapshot]:
    """``count`` snapshots evenly spaced in time (first and last step included), of the true
    joint state in a simulation log (``q_true``), else of ``q``.

    Raises:
        SnapshotUnavailableError: the robot cannot be loaded, or its joint or rotor names differ from
            the log's.
    """
    import pinocchio as pin

    path = _robot_file(log)
    robot = load_log_robot(log)
    meta = log.meta
    if tuple(robot.joint_names) != tuple(meta.joint_names):
        raise SnapshotUnavailableError(
            f"the joints of robot {path} ({robot.nq}) differ from the log's ({meta.nq})"
        )
    if tuple(robot.rotor_names) != tuple(meta.rotor_names):
        raise SnapshotUnavailableError(f"the rotors of robot {path} differ from the log's")
    model = robot.model
    data = model.createData()
    skeleton = {int(i) + 1 for i in robot.skeleton_idx}  # Pinocchio joint ids

    def skeleton_parent(jid: int) -> int:
        """Nearest skeleton ancestor joint id of ``jid`` (0 = the base)."""
        p = int(model.parents[jid])
        while p != 0 and p not in skeleton:
            p = int(model.parents[p])
        return p

    ee_joint = int(model.frames[robot.ee_frame_id].parentJoint)
    ee_parent = ee_joint if ee_joint in skeleton or ee_joint == 0 else skeleton_parent(ee_joint)
    order = sorted(skeleton)
    steps = np.unique(np.linspace(0, log.n_steps - 1, max(count, 1)).round().astype(int))
    out: list[Snapshot] = []
    for k in steps:
        q = np.asarray((log.q if log.q_true is None else log.q_true)[k], dtype=np.float64)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        origin = {j: np.array(data.oMi[j].translation) for j in [0, *order]}
        ee = np.array(data.oMf[robot.ee_frame_id].translation)
        links = [(origin[skeleton_parent(j)], origin[j]) for j in order]
        links.append((origin[ee_parent], ee))
        segs = np.array([s for s in links if np.linalg.norm(s[1] - s[0]) > 1e-9])
        pts = np.array([origin[j] for j in order]).round(9)
        joints = np.unique(pts, axis=0) if len(pts) else np.zeros((0, 3))
        rotor_pos = np.array([data.oMf[r.frame_id].translation for r in robot.rotors])
        rotor_axis = np.array([data.oMf[r.frame_id].rotation[:, 2] for r in robot.rotors])
        out.append(
            Snapshot(
                t=float(log.t[k]),
                links=segs.reshape(-1, 2, 3),
                joints=joints,
                rotor_pos=rotor_pos.reshape(-1, 3),
                rotor_axis=rotor_axis.reshape(-1, 3),
                thrust=np.asarray(log.thrust[k], dtype=np.float64),
                ee=ee,
            )
        )
    return out
