"""Read a dynarm log (MCAP, ROS 2 messages) back into arrays.

:func:`read_log` decodes every channel of :data:`~dynarm_cli.log.channels.CHANNELS` with
``mcap`` (CRC-checked) and rosbags' CDR deserialisers for the ROS 2 Humble types, and checks the
file against the ``dynarm`` metadata record. Any problem with the file (missing, not MCAP, truncated, corrupt, not a dynarm
log, missing channel, inconsistent channel lengths or names) raises
:class:`~dynarm_cli.errors.LogFormatError` with a one-line message naming the file.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.reader import McapReader, make_reader

from dynarm_cli.errors import LogFormatError
from dynarm_cli.log.cdr import joint_state_offsets, xyz_stamped_offsets
from dynarm_cli.log.channels import (
    CHANNELS,
    DIAGNOSTIC_STATUS,
    FLAGGED_KEY,
    FLOAT64,
    FORMAT_VERSION,
    JOINT_STATE,
    METADATA_NAME,
    POINT_STAMPED,
    SCENARIO_ATTACHMENT,
    VECTOR3_STAMPED,
    Channel,
)
from dynarm_cli.log.mcap_writer import join_limit
from dynarm_cli.log.records import (
    JOINT_LIMIT_FIELDS,
    OPTIONAL_FIELDS,
    ROTOR_LIMIT_FIELDS,
    LogData,
    LogMeta,
)

__all__ = ["ChannelInfo", "LogData", "log_channels", "read_log"]

#: MCAP magic, at the start and at the end of every complete file.
MCAP_MAGIC = b"\x89MCAP0\r\n"
_NS = 1_000_000_000


@dataclass(frozen=True)
class ChannelInfo:
    """One channel of a log file: topic, message type and number of messages."""

    topic: str
    msgtype: str
    count: int


def _fail(path: Path, problem: str) -> LogFormatError:
    """A one-line :class:`LogFormatError` naming the file."""
    return LogFormatError(f"log {path}: {problem}".replace("\n", " "))


def _check_magic(path: Path, f: IO[bytes]) -> None:
    """Raise when the file is not a complete MCAP file (start and end magic)."""
    head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        what = "is empty" if not head else "is not an MCAP file (bad magic)"
        raise _fail(path, what)
    f.seek(0, 2)
    size = f.tell()
    if size < 2 * len(MCAP_MAGIC):
        raise _fail(path, "is truncated (no MCAP footer)")
    f.seek(size - len(MCAP_MAGIC))
    if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
        raise _fail(path, "is truncated or was not closed (no MCAP end magic)")
    f.seek(0)


class _OpenLog:
    """Opened, magic-checked MCAP file; wraps library errors into :class:`LogFormatError`."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise _fail(self.path, "file not found")
        if self.path.is_dir():
            raise _fail(self.path, "is a directory, not an MCAP file")
        try:
            self.file: IO[bytes] = open(self.path, "rb")  # noqa: SIM115 - closed in __exit__
        except OSError as exc:
            raise _fail(self.path, f"cannot open: {exc.strerror}") from exc

    def __enter__(self) -> McapReader:
        try:
            _check_magic(self.path, self.file)
            return make_reader(self.file, validate_crcs=True)
        except BaseException:
            self.file.close()
            raise

    def __exit__(self, *exc: object) -> None:
        self.file.close()


def _corrupt(path: Path, exc: Exception) -> LogFormatError:
    """LogFormatError for an error raised while parsing the file."""
    detail = str(exc).strip() or type(exc).__name__
    return _fail(path, f"is corrupt ({type(exc).__name__}: {detail})")


def log_channels(path: Path) -> list[ChannelInfo]:
    """Channels of any MCAP file: topic, message type (schema name) and message count.

    Raises:
        LogFormatError: missing, not MCAP, truncated or corrupt file.
    """
    path = Path(path)
    with _OpenLog(path) as reader:
        try:
            summary = reader.get_summary()
        except Exception as exc:
            raise _corrupt(path, exc) from exc
        if summary is None:
            raise _fail(path, "has no MCAP summary section")
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        out = []
        for channel_id, channel in sorted(summary.channels.items()):
            schema = summary.schemas.get(channel.schema_id)
            out.append(
                ChannelInfo(
                    topic=channel.topic,
                    msgtype=schema.name if schema is not None else "",
                    count=int(counts.get(channel_id, 0)),
                )
            )
        return out


# -- metadata -----------------------------------------------------------------------------------


def _floats(values: list[Any]) -> np.ndarray:
    """Floats from the metadata's JSON lists (non-finite values stored as strings)."""
    return np.array([float(v) for v in values], dtype=np.float64)


def metadata_to_meta(path: Path, data: dict[str, str], scenario_yaml: str) -> LogMeta:
    """Rebuild :class:`LogMeta` from the ``dynarm`` metadata record.

    Raises:
        LogFormatError: a key is missing or malformed.
    """
    key = ""
    kwargs: dict[str, Any] = {}
    try:
        for key in ("joint_names", "skeleton_joints", "vectoring_joints", "rotor_names"):
            kwargs[key] = tuple(str(n) for n in json.loads(data[key]))
        for key in (*JOINT_LIMIT_FIELDS, *ROTOR_LIMIT_FIELDS):
            kwargs[key] = _floats(json.loads(data[key]))
        for key in ("versions", "settings"):
            kwargs[key] = dict(json.loads(data[key]))
        for key in ("kind", "robot_name", "scenario_name", "scenario_hash"):
            kwargs[key] = data[key]
        key = "rate_hz"
        kwargs["rate_hz"] = float(data["rate_hz"])
    except KeyError as exc:
        raise _fail(path, f"'{METADATA_NAME}' metadata lacks key {key!r}") from exc
    except (ValueError, TypeError) as exc:
        raise _fail(path, f"'{METADATA_NAME}' metadata has a bad {key!r}: {exc}") from exc
    try:
        return LogMeta(scenario_yaml=scenario_yaml, **kwargs)
    except ValueError as exc:
        raise _fail(path, f"'{METADATA_NAME}' metadata is inconsistent: {exc}") from exc


# -- messages -----------------------------------------------------------------------------------


@dataclass
class _Series:
    """Messages of one channel: raw bytes, then either bulk-decoded arrays or decoded messages."""

    channel: Channel
    stamps: list[int]
    log_times: list[int]
    messages: list[Any]
    raw: list[bytes] = field(default_factory=list)
    #: StepRecord field -> (N, k) array (None: optional field not written), when bulk-decoded
    arrays: dict[str, np.ndarray | None] | None = None

    @property
    def count(self) -> int:
        """Number of messages."""
        return len(self.raw) if self.raw else len(self.messages)


@functools.cache
def _typestore() -> Any:
    """rosbags' ROS 2 Humble type store: its generated CDR deserialisers are ~10× faster than
    ``mcap_ros2``'s generic decoder on dynarm's messages."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def _iter_raw(
    path: Path, reader: McapReader, topics: list[str]
) -> Iterator[tuple[str, int, bytes]]:
    """``(topic, log_time, CDR bytes)`` in file order (dynarm writes steps in time order, so each
    channel's messages are in time order)."""
    try:
        for _schema, channel, message in reader.iter_messages(topics=topics, log_time_order=False):
            yield channel.topic, message.log_time, message.data
    except LogFormatError:
        raise
    except Exception as exc:
        raise _corrupt(path, exc) from exc


_JOINT_STATE_FIELDS = ("position", "velocity", "effort")


def _bulk_decode(s: _Series, meta: LogMeta, deserialize: Any) -> bool:
    """Decode a fixed-layout channel with numpy in one go (dynarm writes every message of a
    channel with the same byte layout, ``log/cdr.py``); False when the channel does not qualify
    (other type, lengths or constant bytes differ), so the per-message decoder takes over."""
    n, msgtype = len(s.raw), s.channel.msgtype
    if n == 0 or msgtype == DIAGNOSTIC_STATUS:
        return False
    try:
        first = deserialize(s.raw[0], msgtype)
    except Exception:
        return False
    if msgtype == FLOAT64:
        size, value_slots = 12, [(s.channel.fields[0][1], 4, 1)]
        stamp_off = None
    elif msgtype == JOINT_STATE:
        names = list(meta.joint_names if s.channel.names == "joints" else meta.rotor_names)
        if list(first.name) != names:
            return False
        lengths = tuple(len(getattr(first, f)) for f in _JOINT_STATE_FIELDS)
        size, offsets = joint_state_offsets(names, lengths, first.header.frame_id)  # type: ignore[arg-type]
        stamp_off, array_offs = offsets[0], iter(offsets[1:])
        slot_of = {
            f: (next(array_offs) if k else None)
            for f, k in zip(_JOINT_STATE_FIELDS, lengths, strict=True)
        }
        value_slots = []
        for msg_field, rec_field in s.channel.fields:
            off = slot_of[msg_field]
            if off is None:
                if rec_field not in OPTIONAL_FIELDS:
                    return False
                value_slots.append((rec_field, -1, 0))
            else:
                value_slots.append((rec_field, off, len(names)))
    else:  # PointStamped / Vector3Stamped
        size, offsets = xyz_stamped_offsets(first.header.frame_id)
        stamp_off, value_slots = offsets[0], [(s.channel.fields[0][1], offsets[1], 3)]
    if any(len(raw) != size for raw in s.raw):
        return False
    rows = np.frombuffer(b"".join(s.raw), dtype=np.uint8).reshape(n, size)
    variable = np.zeros(size, dtype=bool)
    if stamp_off is not None:
        variable[stamp_off : stamp_off + 8] = True
    for _, off, k in value_slots:
        if off >= 0:
            variable[off : off + 8 * k] = True
    constant = ~variable
    if not (rows[:, constant] == rows[0, constant]).all():
        return False
    arrays: dict[str, np.ndarray | None] = {}
    for rec_field, off, k in value_slots:
        if off < 0:
            arrays[rec_field] = None
            continue
        values = np.ascontiguousarray(rows[:, off : off + 8 * k]).view("<f8")
        arrays[rec_field] = values.reshape(n) if msgtype == FLOAT64 else values.reshape(n, k)
    if stamp_off is not None:
        sec = np.ascontiguousarray(rows[:, stamp_off : stamp_off + 4]).view("<i4")[:, 0]
        nsec = np.ascontiguousarray(rows[:, stamp_off + 4 : stamp_off + 8]).view("<u4")[:, 0]
        s.stamps = (sec.astype(np.int64) * _NS + nsec.astype(np.int64)).tolist()
    s.arrays = arrays
    return True


def _stamp_ns(msg: Any) -> int:
    """``header.stamp`` of a message in ns."""
    stamp = msg.header.stamp
    return int(stamp.sec) * _NS + int(stamp.nanosec)


def _stack(path: Path, series: _Series, attr: str, width: int, what: str) -> np.ndarray:
    """Stack one array field of every message into ``(N, width)``.

    Raises:
        LogFormatError: some message has another length.
    """
    rows = [getattr(m, attr) for m in series.messages]
    bad = next((i for i, r in enumerate(rows) if len(r) != width), None)
    if bad is not None:
        raise _fail(
            path,
            f"channel {series.channel.topic} message {bad} has {len(rows[bad])} {attr} values, "
            f"expected {width} ({what})",
        )
    return np.array(rows, dtype=np.float64).reshape(len(rows), width)


def _read_joint_state(path: Path, series: _Series, meta: LogMeta, out: dict[str, Any]) -> None:
    """Fill ``out`` with the StepRecord fields of a ``JointState`` channel."""
    channel = series.channel
    names = list(meta.joint_names if channel.names == "joints" else meta.rotor_names)
    for i, msg in enumerate(series.messages):
        if list(msg.name) != names:
            raise _fail(
                path,
                f"channel {channel.topic} message {i} names {list(msg.name)} differ from the "
                f"metadata's {channel.names} {names}",
            )
    for msg_field, rec_field in channel.fields:
        if rec_field in OPTIONAL_FIELDS and all(
            len(getattr(m, msg_field)) == 0 for m in series.messages
        ):
            out[rec_field] = None
            continue
        out[rec_field] = _stack(path, series, msg_field, len(names), str(channel.names))


def _read_xyz(path: Path, series: _Series, out: dict[str, Any]) -> None:
    """Fill ``out`` from a ``PointStamped`` / ``Vector3Stamped`` channel."""
    msg_field, rec_field = series.channel.fields[0]
    out[rec_field] = np.array(
        [
            (getattr(m, msg_field).x, getattr(m, msg_field).y, getattr(m, msg_field).z)
            for m in series.messages
        ],
        dtype=np.float64,
    ).reshape(len(series.messages), 3)


def _read_status(series: _Series, out: dict[str, Any]) -> None:
    """Fill ``status``, ``flagged`` and ``active_limits`` from the ``DiagnosticStatus`` channel."""
    status: list[str] = []
    flagged: list[bool] = []
    limits: list[tuple[str, ...]] = []
    for msg in series.messages:
        values = [(kv.key, kv.value) for kv in msg.values]
        if values and values[0][0] == FLAGGED_KEY:
            flagged.append(values[0][1] == "true")
            values = values[1:]
        else:  # not written by dynarm: fall back on the level
            flagged.append(int(msg.level) == 1)
        status.append(str(msg.message))
        limits.append(tuple(join_limit(k, v) for k, v in values))
    out["status"] = status
    out["flagged"] = np.array(flagged, dtype=bool)
    out["active_limits"] = limits


def read_log(path: Path) -> LogData:
    """Read a whole dynarm log.

    Args:
        path: ``.mcap`` file written by :class:`~dynarm_cli.log.mcap_writer.McapLogWriter`.

    Returns:
        :class:`LogData` with one row per control step; optional simulator fields are ``None``
        when the log has no such channel; ``complete`` is ``False`` for a log kept after a
        failure.

    Raises:
        LogFormatError: missing, not MCAP, truncated or corrupt file; no ``dynarm`` metadata or
            scenario attachment; a required channel is missing; channels disagree in length,
            time stamps or names with each other or with the metadata.
    """
    path = Path(path)
    with _OpenLog(path) as reader:
        try:
            summary = reader.get_summary()
            metadata = [m for m in reader.iter_metadata() if m.name == METADATA_NAME]
            attachments = [a for a in reader.iter_attachments() if a.name == SCENARIO_ATTACHMENT]
        except Exception as exc:
            raise _corrupt(path, exc) from exc
        if summary is None:
            raise _fail(path, "has no MCAP summary section")
        if not metadata:
            raise _fail(path, f"has no '{METADATA_NAME}' metadata record (not a dynarm log?)")
        data = dict(metadata[-1].metadata)
        try:
            version = int(data.get("format_version", ""))
        except ValueError:
            raise _fail(path, "has no valid format_version in its metadata") from None
        if version > FORMAT_VERSION:
            raise _fail(
                path, f"has log format version {version}, this dynarm reads up to {FORMAT_VERSION}"
            )
        if not attachments:
            raise _fail(path, f"has no '{SCENARIO_ATTACHMENT}' attachment")
        try:
            scenario_yaml = attachments[-1].data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise _fail(path, f"'{SCENARIO_ATTACHMENT}' attachment is not UTF-8") from exc
        meta = metadata_to_meta(path, data, scenario_yaml)

        topics_in_file = {c.topic: c for c in summary.channels.values()}
        types_in_file = {
            c.topic: (summary.schemas[c.schema_id].name if c.schema_id in summary.schemas else "")
            for c in summary.channels.values()
        }
        wanted: list[Channel] = []
        for channel in CHANNELS:
            if channel.topic not in topics_in_file:
                if channel.optional:
                    continue
                raise _fail(path, f"lacks required channel {channel.topic}")
            if types_in_file[channel.topic] != channel.msgtype:
                raise _fail(
                    path,
                    f"channel {channel.topic} has type {types_in_file[channel.topic]!r}, "
                    f"expected {channel.msgtype}",
                )
            wanted.append(channel)

        series = {c.topic: _Series(c, [], [], []) for c in wanted}
        for topic, log_time, raw in _iter_raw(path, reader, [c.topic for c in wanted]):
            s = series[topic]
            s.log_times.append(log_time)
            s.raw.append(raw)
        deserialize = _typestore().deserialize_cdr
        for s in series.values():
            if _bulk_decode(s, meta, deserialize):
                continue
            try:
                s.messages = [deserialize(raw, s.channel.msgtype) for raw in s.raw]
            except Exception as exc:
                raise _corrupt(path, exc) from exc
            s.raw = []
            if s.channel.msgtype != FLOAT64 and s.channel.msgtype != DIAGNOSTIC_STATUS:
                s.stamps = [_stamp_ns(m) for m in s.messages]

    return _assemble(path, meta, data, series)


def _assemble(
    path: Path, meta: LogMeta, data: dict[str, str], series: dict[str, _Series]
) -> LogData:
    """Check lengths and stamps across channels and build :class:`LogData`."""
    reference = series[CHANNELS[0].topic]
    n = reference.count
    try:
        steps = int(data.get("steps", n))
    except ValueError:
        raise _fail(path, "has a bad 'steps' in its metadata") from None
    for s in series.values():
        if s.count != n:
            raise _fail(
                path,
                f"has inconsistent lengths: {s.channel.topic} has {s.count} messages, "
                f"{reference.channel.topic} has {n}",
            )
    if steps != n:
        raise _fail(path, f"has {n} steps but its metadata says {steps}")
    t_ns = np.array(reference.log_times, dtype=np.int64)
    for s in series.values():
        if not np.array_equal(np.array(s.log_times, dtype=np.int64), t_ns) or (
            s.stamps and not np.array_equal(np.array(s.stamps, dtype=np.int64), t_ns)
        ):
            raise _fail(
                path, f"channel {s.channel.topic} time stamps differ from {reference.channel.topic}"
            )

    out: dict[str, Any] = dict.fromkeys(OPTIONAL_FIELDS)
    for s in series.values():
        msgtype = s.channel.msgtype
        if s.arrays is not None:
            out.update(s.arrays)
        elif msgtype == JOINT_STATE:
            _read_joint_state(path, s, meta, out)
        elif msgtype in (POINT_STAMPED, VECTOR3_STAMPED):
            _read_xyz(path, s, out)
        elif msgtype == FLOAT64:
            out[s.channel.fields[0][1]] = np.array(
                [m.data for m in s.messages], dtype=np.float64
            ).reshape(n)
        elif msgtype == DIAGNOSTIC_STATUS:
            _read_status(s, out)

    return LogData(
        meta=meta,
        t=t_ns.astype(np.float64) / 1e9,
        complete=data.get("complete", "true") == "true",
        error=data.get("error", ""),
        format_version=int(data.get("format_version", FORMAT_VERSION)),
        path=str(path),
        **out,
    )
