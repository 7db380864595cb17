"""Flight channels of a dynarm log (``base: floating`` runs; docs/log-format.md, "Flight").

Self-contained extra channels next to :data:`~dynarm_cli.log.channels.CHANNELS`, written by
:class:`FlightLogWriter` from a :class:`FlightStepRecord` (a StepRecord with the base state and
the thrust vectors):

* ``/dynarm/flight/base_pose{,_target,_meas}`` — ``geometry_msgs/msg/PoseStamped``, frame
  ``world``: base position [m] and orientation (quaternion x, y, z, w);
* ``/dynarm/flight/base_twist{,_target,_meas}`` — ``geometry_msgs/msg/TwistStamped``, frame
  ``base``: Pinocchio's free-flyer velocity [v_B (m/s); ω_B (rad/s)], both in the base frame;
* ``/dynarm/flight/thrust_vec/<rotor>`` — ``geometry_msgs/msg/Vector3Stamped``, frame ``world``:
  the thrust vector each rotor exerts [N].

``base_pose`` / ``base_twist`` are the plan's state in a plan and the true DART state in a
simulation, ``_target`` the held base pose, ``_meas`` (simulator only) the state the controller
measured (the true one plus ``sim.sensor_noise``; equal to it without noise).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from dynarm_cli.interrupts import Interrupted
from dynarm_cli.log import cdr
from dynarm_cli.log.chunk_store import ChunkedWriter, ChunkStore
from dynarm_cli.log.mcap_writer import McapLogWriter, ros2_msgdef
from dynarm_cli.log.records import StepRecord
from dynarm_cli.log.step_template import StepTemplate

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
TWIST_STAMPED = "geometry_msgs/msg/TwistStamped"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
BASE_FRAME = "base"
WORLD_FRAME = "world"
PREFIX = "/dynarm/flight"


@dataclass(frozen=True)
class FlightChannel:
    """One flight topic: its type, frame, the FlightStepRecord field and element count."""

    topic: str
    msgtype: str
    frame_id: str
    record_field: str
    size: int
    optional: bool = False
    rotor: int | None = None  # thrust_vec: the rotor's index


def flight_channels(rotor_names: tuple[str, ...], sim: bool) -> tuple[FlightChannel, ...]:
    """The flight channels of a log with these rotors (``sim``: with the measured twins)."""
    out: list[FlightChannel] = []
    for suffix in ("", "_target", "_meas"):
        if suffix == "_meas" and not sim:
            continue
        out.append(
            FlightChannel(
                f"{PREFIX}/base_pose{suffix}", POSE_STAMPED, WORLD_FRAME, f"base_pose{suffix}", 7
            )
        )
        out.append(
            FlightChannel(
                f"{PREFIX}/base_twist{suffix}",
                TWIST_STAMPED,
                BASE_FRAME,
                f"base_twist{suffix}",
                6,
            )
        )
    for i, name in enumerate(rotor_names):
        out.append(
            FlightChannel(
                f"{PREFIX}/thrust_vec/{name}",
                VECTOR3_STAMPED,
                WORLD_FRAME,
                "thrust_vec",
                3,
                rotor=i,
            )
        )
    return tuple(out)


@dataclass(kw_only=True)
class FlightStepRecord(StepRecord):
    """A StepRecord with the floating base and the thrust vectors.

    Attributes:
        base_pose, base_pose_target, base_pose_meas: [p_W (3) [m]; quat x, y, z, w (4)] (7,).
        base_twist, base_twist_target, base_twist_meas: [v_B (3) [m/s]; ω_B (3) [rad/s]] (6,),
            base frame (free-flyer convention).
        thrust_vec: world-frame thrust vector of every rotor (Nr, 3) [N].
        ``_meas`` fields are the simulator's (``None`` in a plan).
    """

    base_pose: np.ndarray
    base_pose_target: np.ndarray
    base_twist: np.ndarray
    base_twist_target: np.ndarray
    thrust_vec: np.ndarray
    base_pose_meas: np.ndarray | None = None
    base_twist_meas: np.ndarray | None = None


def _stamped_f64_encoder(frame_id: str, count: int) -> Callable[[bytes, bytes], bytes]:
    """Encoder of a Header + ``count`` float64 message (PoseStamped 7, TwistStamped 6, Vector3
    Stamped 3: their bodies are plain float64 runs)."""
    layout = cdr._Layout()
    layout.slot(8, 4)  # header.stamp
    layout.string(frame_id)
    layout.slot(8 * count, 8)
    body = layout.build()

    def encode(stamp: bytes, values: bytes) -> bytes:
        return body((stamp, values))

    return encode


#: zstd level of a flight log unless one is given (docs/log-format.md, "Compression"): zstd's
#: fast level -1 compresses a flight chunk ~3x faster than level 3 to within ~2 % of its size.
FLIGHT_ZSTD_LEVEL = -1


class FlightLogWriter(McapLogWriter):
    """:class:`McapLogWriter` plus the flight channels (records: :class:`FlightStepRecord`);
    zstd at :data:`FLIGHT_ZSTD_LEVEL` unless another compression or level is given."""

    #: Write steps from a byte template (:class:`~dynarm_cli.log.step_template.StepTemplate`);
    #: ``False``: every step through the channel encoders (the reference path, the same file).
    use_template = True

    def __init__(self, path: Path, meta: Any, *, sim: bool, **kwargs: Any) -> None:
        if kwargs.get("compression", "zstd") == "zstd" and kwargs.get("compression_level") is None:
            kwargs["compression_level"] = FLIGHT_ZSTD_LEVEL
        self._flight = flight_channels(meta.rotor_names, sim)
        self._template: StepTemplate | None = None
        self._store: ChunkStore | None = None
        super().__init__(path, meta, **kwargs)

    def _start(self, chunk_size: int, compression: str, level: int | None) -> None:
        super()._start(chunk_size, compression, level)
        if isinstance(self._writer, ChunkedWriter) and ChunkStore.supports(self._writer):
            # the open chunk in numpy: every step's messages go there (the same file)
            store = ChunkStore(self._writer)
            store.state[2], store.state[3] = self._steps, self._last_ns
            self._store = store
            self._appender = store
        schemas = {
            t: self._writer.register_schema(t, "ros2msg", ros2_msgdef(t).encode("utf-8"))
            for t in (POSE_STAMPED, TWIST_STAMPED)
        }
        schemas[VECTOR3_STAMPED] = self._schemas[VECTOR3_STAMPED]
        # The values of every flight channel of a step as one float64 run, encoded once per step
        # (one concatenate + tobytes instead of a conversion per channel); each channel's
        # message takes its slice.
        fields: list[str] = []
        spans: list[tuple[int, int]] = []
        nr = len(self.meta.rotor_names)
        size = {ch.record_field: 3 * nr if ch.rotor is not None else ch.size for ch in self._flight}
        offsets: dict[str, int] = {}
        end = 0
        for ch in self._flight:
            if ch.record_field not in offsets:
                offsets[ch.record_field] = end
                fields.append(ch.record_field)
                end += size[ch.record_field]
            start = offsets[ch.record_field] + (0 if ch.rotor is None else 3 * ch.rotor)
            spans.append((8 * start, 8 * (start + ch.size)))
        cache: list[Any] = [None, b""]

        def step_bytes(rec: StepRecord) -> bytes:
            if cache[0] is not rec:
                parts = [np.asarray(getattr(rec, f), dtype=float).ravel() for f in fields]
                cache[0], cache[1] = rec, np.concatenate(parts).astype("<f8", copy=False).tobytes()
            data: bytes = cache[1]
            return data

        for ch, (lo, hi) in zip(self._flight, spans, strict=True):
            channel_id = self._writer.register_channel(
                topic=ch.topic, message_encoding="cdr", schema_id=schemas[ch.msgtype]
            )
            encode = _stamped_f64_encoder(ch.frame_id, ch.size)

            def emit(
                stamp: bytes,
                rec: StepRecord,
                encode: Callable[[bytes, bytes], bytes] = encode,
                lo: int = lo,
                hi: int = hi,
            ) -> bytes:
                return encode(stamp, step_bytes(rec)[lo:hi])

            self._emitters.append((channel_id, emit))

    def write_step(self, rec: StepRecord) -> None:
        """As :meth:`McapLogWriter.write_step`. From the second step on, the step's messages come
        from one byte template (:class:`~dynarm_cli.log.step_template.StepTemplate`, found on the
        first step) when :attr:`use_template` is set: the same file, a fraction of the time."""
        template = self._template
        if template is None or self._closed:
            super().write_step(rec)
            # (a log drawing the robot has steps of different sizes: not templated)
            if (
                self._steps == 1
                and self.use_template
                and self._store is not None
                and self._scene is None
            ):
                self._template = StepTemplate.build(self._emitters, rec)
            return
        t = float(rec.t)
        if not math.isfinite(t) or t < 0.0:
            raise ValueError(f"StepRecord.t must be finite and >= 0, got {rec.t!r}")
        t_ns = round(t * 1e9)
        if t_ns <= self._last_ns:
            super().write_step(rec)  # its error message
            return
        store = self._store
        assert store is not None
        try:  # no critical section per step: put counts the step in one compiled call
            done = template.put(store, rec, t_ns, self._steps)
        except (Interrupted, KeyboardInterrupt):
            # raised between bytecodes (a chunk finish holds them to its end): the step is in
            # the store whole or not at all
            raise
        except BaseException:
            self._broken = True
            raise
        if not done:  # not the first step's arrays: checked, then the ordinary path
            self._check(rec)
            template.check_sizes(rec)
            super().write_step(rec)
            return

    # the step count and the last time live in the store's state (put_step counts a step)
    @property
    def _steps(self) -> int:
        store = self.__dict__.get("_store")
        return int(store.state[2]) if store is not None else self.__dict__.get("_plain_steps", 0)

    @_steps.setter
    def _steps(self, value: int) -> None:
        store = self.__dict__.get("_store")
        if store is not None:
            store.state[2] = value
        else:
            self.__dict__["_plain_steps"] = value

    @property
    def _last_ns(self) -> int:
        store = self.__dict__.get("_store")
        return int(store.state[3]) if store is not None else self.__dict__.get("_plain_last", -1)

    @_last_ns.setter
    def _last_ns(self, value: int) -> None:
        store = self.__dict__.get("_store")
        if store is not None:
            store.state[3] = value
        else:
            self.__dict__["_plain_last"] = value


@dataclass(frozen=True)
class FlightSeries:
    """The flight channels of a log as arrays (N steps).

    Attributes:
        t: stamps [s]; base_pose*: (N, 7); base_twist*: (N, 6); thrust_vec: (N, Nr, 3).
    """

    t: np.ndarray
    fields: dict[str, np.ndarray]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.fields[name]


def read_flight_series(path: Path, rotor_names: tuple[str, ...]) -> FlightSeries:
    """Decode the flight channels of the log at ``path`` (rosbags' ROS 2 type store)."""
    from mcap.reader import make_reader
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore(Stores.ROS2_HUMBLE)
    rows: dict[str, list[np.ndarray]] = {}
    stamps: list[float] = []
    thrust: dict[str, list[np.ndarray]] = {n: [] for n in rotor_names}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            topic = channel.topic
            if not topic.startswith(PREFIX) or schema is None:
                continue
            msg: Any = store.deserialize_cdr(message.data, schema.name)
            name = topic[len(PREFIX) + 1 :]
            if schema.name == POSE_STAMPED:
                p, o = msg.pose.position, msg.pose.orientation
                rows.setdefault(name, []).append(np.array([p.x, p.y, p.z, o.x, o.y, o.z, o.w]))
                if name == "base_pose":
                    stamps.append(msg.header.stamp.sec + msg.header.stamp.nanosec * 1e-9)
            elif schema.name == TWIST_STAMPED:
                lin, ang = msg.twist.linear, msg.twist.angular
                rows.setdefault(name, []).append(
                    np.array([lin.x, lin.y, lin.z, ang.x, ang.y, ang.z])
                )
            else:
                vec = msg.vector
                thrust[name.split("/", 1)[1]].append(np.array([vec.x, vec.y, vec.z]))
    fields = {k: np.array(v) for k, v in rows.items()}
    fields["thrust_vec"] = np.stack([np.array(thrust[n]) for n in rotor_names], axis=1)
    return FlightSeries(np.array(stamps), fields)
