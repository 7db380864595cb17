"""Write a dynarm log as a bag in the authors' topic layout (ROS 1 ``.bag`` or ROS 2 bag).

The bag carries the topics of the shipped ``jsk_dynarm`` topic map under ``namespace``, with
their quirks: headerless ``geometry_msgs/Vector3`` end-effector targets (receive time only), the
ID's q̈ in the ``effort`` field of ``debug/id_debug/acceleration``, the solve time in µs as
``std_msgs/Float32``, a custom ``spinal/FourAxisCommand`` with the clamped thrust, and one rotor
per ``rotor_wrench`` message in round-robin order (``frame_id`` ``<ns>/<rotor>``) with the thrust
before clamping. Analysing the bag therefore gives back the log's τ, λ, ee error and solve times.

Mapping (``k`` = step; every topic at every step unless said otherwise):

========================================  =====================================================
topic                                     content
========================================  =====================================================
``joint_states``                          q_meas, qd_meas (q, qd without a simulator), effort =
                                          applied torque when logged; at ``joint_states_hz``
``joints_ctrl`` / ``gimbals_ctrl``        q_des, qd_des, effort = τ (skeleton / vectoring)
``debug/id_debug/torque``                 position = q the ID used, effort = τ
``debug/id_debug/velocity``               velocity = q̇ the ID used
``debug/id_debug/acceleration``           effort = q̈ the ID used
``debug/id_debug/tau_by_thrust``          effort = Bλ
``debug/id_debug/rnea_solution``          effort = M q̈ + h
``debug/id_debug/solve_time``             Float32, solve time [µs]
``debug/target_ee_pos`` / ``_vel``        Vector3 end-effector target [m], [m/s]
``four_axes/command``                     base_thrust = thrust command clamped to the limits
``rotor_wrench``                          rotor ``k mod Nr``: force.z = thrust command
``is_transforming``                       Bool, any |q̇_des| > 1e-3 rad/s; every 10th step
``ee/ground_truth``                       Odometry, ee_pos / ee_vel (``ground_truth=True``)
========================================  =====================================================
"""

from __future__ import annotations

import sqlite3
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np

from dynarm_cli.ingest.errors import BagWriteError
from dynarm_cli.log.atomic import commit, create_temp, discard, is_write_error, write_error

if TYPE_CHECKING:
    from rosbags.typesys.store import Typestore

    from dynarm_cli.log.records import LogData

#: Bag time of step 0 when none is given [ns] (2023-11-14, a plausible wall-clock epoch).
DEFAULT_T0_NS = 1_700_000_000_000_000_000
FOUR_AXIS_COMMAND = "spinal/msg/FourAxisCommand"
_NS = 1_000_000_000
_TRANSFORMING_TOL = 1e-3


def writer_store(ros_version: int) -> Typestore:
    """Standard store of ``ros_version`` plus the shipped custom types."""
    from rosbags.typesys import get_types_from_msg

    from dynarm_cli.ingest.msgs import SHIPPED_MSG_DIR, base_store, find_msg_files

    store = base_store(ros_version)
    for name, path in find_msg_files([SHIPPED_MSG_DIR]).items():
        store.register(get_types_from_msg(path.read_text(encoding="utf-8"), name))
    return store


class _Msgs:
    """Message constructors of one store."""

    def __init__(self, store: Typestore, ros_version: int) -> None:
        self.store = store
        self.ros1 = ros_version == 1
        self.t = store.types
        self._seq = 0

    def header(self, t_ns: int, frame_id: str = "") -> Any:
        stamp = self.t["builtin_interfaces/msg/Time"](sec=t_ns // _NS, nanosec=t_ns % _NS)
        if self.ros1:
            self._seq += 1
            return self.t["std_msgs/msg/Header"](seq=self._seq, stamp=stamp, frame_id=frame_id)
        return self.t["std_msgs/msg/Header"](stamp=stamp, frame_id=frame_id)

    def joint_state(
        self,
        t_ns: int,
        names: tuple[str, ...],
        position: np.ndarray | None = None,
        velocity: np.ndarray | None = None,
        effort: np.ndarray | None = None,
    ) -> Any:
        def arr(v: np.ndarray | None) -> np.ndarray:
            return np.empty(0) if v is None else np.asarray(v, dtype=np.float64)

        return self.t["sensor_msgs/msg/JointState"](
            header=self.header(t_ns),
            name=list(names),
            position=arr(position),
            velocity=arr(velocity),
            effort=arr(effort),
        )

    def vector3(self, v: np.ndarray) -> Any:
        return self.t["geometry_msgs/msg/Vector3"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def point(self, v: np.ndarray) -> Any:
        return self.t["geometry_msgs/msg/Point"](x=float(v[0]), y=float(v[1]), z=float(v[2]))

    def wrench_stamped(self, t_ns: int, frame_id: str, force_z: float) -> Any:
        zero = np.zeros(3)
        force = np.array([0.0, 0.0, force_z])
        wrench = self.t["geometry_msgs/msg/Wrench"](
            force=self.vector3(force), torque=self.vector3(zero)
        )
        return self.t["geometry_msgs/msg/WrenchStamped"](
            header=self.header(t_ns, frame_id), wrench=wrench
        )

    def odometry(self, t_ns: int, pos: np.ndarray, vel: np.ndarray) -> Any:
        t = self.t
        pose = t["geometry_msgs/msg/Pose"](
            position=self.point(pos),
            orientation=t["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
        )
        twist = t["geometry_msgs/msg/Twist"](
            linear=self.vector3(vel), angular=self.vector3(np.zeros(3))
        )
        return t["nav_msgs/msg/Odometry"](
            header=self.header(t_ns, "world"),
            child_frame_id="ee",
            pose=t["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=t["geometry_msgs/msg/TwistWithCovariance"](twist=twist, covariance=np.zeros(36)),
        )


def _ns(namespace: str) -> str:
    bare = namespace.strip("/")
    return "/" + bare if bare else ""


def _messages(
    log: LogData,
    m: _Msgs,
    namespace: str,
    t0_ns: int,
    joint_states_hz: float | None,
    ground_truth: bool,
) -> tuple[dict[str, str], list[tuple[int, str, Any]]]:
    """Topic → type, and ``(time, topic, message)`` in time order."""
    meta = log.meta
    ns = _ns(namespace)
    names = meta.joint_names
    idx = {n: i for i, n in enumerate(names)}
    sk = [idx[n] for n in meta.skeleton_joints]
    vi = [idx[n] for n in meta.vectoring_joints]
    sk_names = tuple(meta.skeleton_joints)
    vi_names = tuple(meta.vectoring_joints)
    q_meas = log.q_meas if log.q_meas is not None else log.q
    qd_meas = log.qd_meas if log.qd_meas is not None else log.qd
    requested = log.thrust_cmd if log.thrust_cmd is not None else log.thrust
    clamped = np.clip(requested, meta.thrust_min, meta.thrust_max)
    nr = meta.nr
    every = 1
    if joint_states_hz is not None:
        if not joint_states_hz > 0.0:
            raise BagWriteError(f"joint_states_hz must be > 0, got {joint_states_hz!r}")
        every = max(1, round(meta.rate_hz / joint_states_hz))
    js = "sensor_msgs/msg/JointState"
    types = {
        f"{ns}/joint_states": js,
        f"{ns}/joints_ctrl": js,
        f"{ns}/gimbals_ctrl": js,
        f"{ns}/debug/id_debug/torque": js,
        f"{ns}/debug/id_debug/velocity": js,
        f"{ns}/debug/id_debug/acceleration": js,
        f"{ns}/debug/id_debug/tau_by_thrust": js,
        f"{ns}/debug/id_debug/rnea_solution": js,
        f"{ns}/debug/id_debug/solve_time": "std_msgs/msg/Float32",
        f"{ns}/debug/target_ee_pos": "geometry_msgs/msg/Vector3",
        f"{ns}/debug/target_ee_vel": "geometry_msgs/msg/Vector3",
        f"{ns}/four_axes/command": FOUR_AXIS_COMMAND,
        f"{ns}/rotor_wrench": "geometry_msgs/msg/WrenchStamped",
        f"{ns}/is_transforming": "std_msgs/msg/Bool",
    }
    if ground_truth:
        types[f"{ns}/ee/ground_truth"] = "nav_msgs/msg/Odometry"
    t = m.t
    frame_ns = ns.strip("/")
    out: list[tuple[int, str, Any]] = []
    for k in range(log.n_steps):
        tk = t0_ns + round(float(log.t[k]) * _NS)

        def put(topic: str, msg: Any, tk: int = tk) -> None:
            out.append((tk, f"{ns}/{topic}", msg))

        if k % every == 0:
            effort = log.tau_applied[k] if log.tau_applied is not None else None
            put("joint_states", m.joint_state(tk, names, q_meas[k], qd_meas[k], effort))
        put(
            "joints_ctrl",
            m.joint_state(tk, sk_names, log.q_des[k, sk], log.qd_des[k, sk], log.tau[k, sk]),
        )
        put(
            "gimbals_ctrl",
            m.joint_state(tk, vi_names, log.q_des[k, vi], log.qd_des[k, vi], log.tau[k, vi]),
        )
        put("debug/id_debug/torque", m.joint_state(tk, names, position=log.q[k], effort=log.tau[k]))
        put("debug/id_debug/velocity", m.joint_state(tk, names, velocity=log.qd[k]))
        put("debug/id_debug/acceleration", m.joint_state(tk, names, effort=log.qdd[k]))
        put("debug/id_debug/tau_by_thrust", m.joint_state(tk, names, effort=log.tau_by_thrust[k]))
        put("debug/id_debug/rnea_solution", m.joint_state(tk, names, effort=log.rnea[k]))
        put(
            "debug/id_debug/solve_time",
            t["std_msgs/msg/Float32"](data=float(log.solve_time[k] * 1e6)),
        )
        put("debug/target_ee_pos", m.vector3(log.ee_pos_target[k]))
        put("debug/target_ee_vel", m.vector3(log.ee_vel_target[k]))
        put(
            "four_axes/command",
            t[FOUR_AXIS_COMMAND](
                angles=np.zeros(3, dtype=np.float32),
                base_thrust=np.asarray(clamped[k], dtype=np.float32),
            ),
        )
        if nr:
            r = k % nr
            frame = f"{frame_ns}/{meta.rotor_names[r]}" if frame_ns else meta.rotor_names[r]
            put("rotor_wrench", m.wrench_stamped(tk, frame, float(requested[k, r])))
        if k % 10 == 0:
            moving = bool(np.any(np.abs(log.qd_des[k]) > _TRANSFORMING_TOL))
            put("is_transforming", t["std_msgs/msg/Bool"](data=moving))
        if ground_truth:
            put("ee/ground_truth", m.odometry(tk, log.ee_pos[k], log.ee_vel[k]))
    return types, out


def _strip_sqlite_definitions(bag_dir: Path) -> None:
    """Remove the stored message definitions of a ROS 2 sqlite3 bag (as Humble bags have none)."""
    for db in bag_dir.glob("*.db3"):
        con = sqlite3.connect(db)
        try:
            con.execute("DELETE FROM message_definitions")
            con.commit()
        finally:
            con.close()


def dynarm_log_to_bag(
    log: LogData,
    out: Path,
    ros_version: Literal[1, 2],
    namespace: str = "/dynarm",
    *,
    storage: Literal["sqlite3", "mcap"] = "sqlite3",
    t0_ns: int = DEFAULT_T0_NS,
    joint_states_hz: float | None = None,
    ground_truth: bool = True,
    embed_definitions: bool = True,
    compression: Literal["none", "lz4", "bz2"] = "none",
) -> Path:
    """Write ``log`` as an authors'-format bag (see the module docstring).

    Args:
        log: a dynarm plan or sim log.
        out: ``.bag`` file (ROS 1) or bag directory (ROS 2); must not exist.
        ros_version: 1 (Noetic types, ``.bag``) or 2 (Humble types, bag directory).
        namespace: robot namespace of every topic.
        storage: ROS 2 storage plugin.
        t0_ns: bag time of the log's ``t = 0`` [ns].
        joint_states_hz: publish ``joint_states`` at about this rate [Hz] (default: every step).
        ground_truth: also write ``<ns>/ee/ground_truth`` from the log's ee_pos / ee_vel.
        embed_definitions: ROS 2 sqlite3 only: ``False`` removes the stored message
            definitions, like a ROS 2 Humble bag (readers then need the ``.msg`` files).
        compression: ROS 1 only: chunk compression, as ``rosbag record --lz4`` / ``--bz2``.

    Returns:
        ``out``. The bag appears only when complete (written next to it, then renamed).

    Raises:
        BagWriteError: ``out`` exists, or a bad option.
    """
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2

    out = Path(out)
    if ros_version not in (1, 2):
        raise BagWriteError(f"ros_version must be 1 or 2, got {ros_version!r}")
    if out.exists():
        raise BagWriteError(f"{out}: exists; remove it or choose another path")
    if not embed_definitions and (ros_version != 2 or storage != "sqlite3"):
        raise BagWriteError("embed_definitions=False applies to ROS 2 sqlite3 bags only")
    if compression not in ("none", "lz4", "bz2"):
        raise BagWriteError(f"compression {compression!r}: unknown (allowed: none, lz4, bz2)")
    if compression != "none" and ros_version != 1:
        raise BagWriteError(f"compression {compression}: applies to ROS 1 bags only")
    store = writer_store(ros_version)
    msgs = _Msgs(store, ros_version)
    types, stream = _messages(log, msgs, namespace, t0_ns, joint_states_hz, ground_truth)
    stream.sort(key=lambda item: item[0])
    serialize: Callable[[Any, str], Any] = (
        store.serialize_ros1 if ros_version == 1 else store.serialize_cdr
    )
    # a temporary directory next to ``out`` (also removes dead processes' temporary files); the
    # bag is written inside it, then renamed to ``out``
    tmp = create_temp(out, directory=True)
    inner = tmp / out.name
    try:
        if ros_version == 1:
            writer1 = Writer1(inner)
            if compression != "none":
                writer1.set_compression(Writer1.CompressionFormat[compression.upper()])
            with writer1 as w1:
                conns1 = {
                    topic: w1.add_connection(topic, typ, typestore=store)
                    for topic, typ in types.items()
                }
                for tk, topic, msg in stream:
                    w1.write(conns1[topic], tk, serialize(msg, types[topic]))
        else:
            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            with Writer2(inner, version=9, storage_plugin=plugin) as w2:
                conns2 = {
                    topic: w2.add_connection(topic, typ, typestore=store)
                    for topic, typ in types.items()
                }
                for tk, topic, msg in stream:
                    w2.write(conns2[topic], tk, serialize(msg, types[topic]))
            if not embed_definitions:
                _strip_sqlite_definitions(inner)
        commit(inner, out)
        tmp.rmdir()
    except BaseException as exc:
        discard(tmp)
        if is_write_error(exc, tmp) or is_write_error(exc, inner):
            raise write_error(out, exc) from exc  # type: ignore[arg-type]
        raise
    return out
