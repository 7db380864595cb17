"""Decode the messages of one channel of a dynarm log into StepRecord fields.

:func:`bulk_decode` reads a fixed-layout channel (every message with the same byte layout, as
dynarm writes them: ``log/cdr.py``) with numpy in one go; any other channel is decoded message by
message with rosbags' CDR deserialisers (:func:`decode_series`). :func:`fill_fields` turns a
decoded channel into arrays. Problems raise :class:`~dynarm_cli.errors.LogFormatError` naming
the file (:func:`format_error`).
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.reader import McapReader

from dynarm_cli.errors import LogFormatError
from dynarm_cli.log.cdr import joint_state_offsets, xyz_stamped_offsets
from dynarm_cli.log.channels import (
    DIAGNOSTIC_STATUS,
    FLAGGED_KEY,
    FLOAT64,
    JOINT_STATE,
    POINT_STAMPED,
    VECTOR3_STAMPED,
    Channel,
)
from dynarm_cli.log.mcap_writer import join_limit
from dynarm_cli.log.records import OPTIONAL_FIELDS, LogMeta

_NS = 1_000_000_000


def format_error(path: Path, problem: str) -> LogFormatError:
    """A one-line :class:`LogFormatError` naming the file."""
    return LogFormatError(f"log {path}: {problem}".replace("\n", " "))


def corrupt_error(path: Path, exc: Exception) -> LogFormatError:
    """LogFormatError for an error raised while parsing the file."""
    detail = str(exc).strip() or type(exc).__name__
    return format_error(path, f"is corrupt ({type(exc).__name__}: {detail})")


@dataclass
class ChannelSeries:
    """Messages of one channel: raw bytes, then either bulk-decoded arrays or decoded messages."""

    channel: Channel
    stamps: list[int]
    log_times: list[int]
    messages: list[Any]
    raw: list[bytes] = field(default_factory=list)
    #: MCAP ``sequence`` of each message (dynarm writes the step index)
    sequences: list[int] = field(default_factory=list)
    #: StepRecord field -> (N, k) array (None: optional field not written), when bulk-decoded
    arrays: dict[str, np.ndarray | None] | None = None

    @property
    def count(self) -> int:
        """Number of messages."""
        return len(self.raw) if self.raw else len(self.messages)


@functools.cache
def typestore() -> Any:
    """rosbags' ROS 2 Humble type store: its generated CDR deserialisers are ~10× faster than
    ``mcap_ros2``'s generic decoder on dynarm's messages."""
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_HUMBLE)


def iter_raw(
    path: Path, reader: McapReader, topics: list[str]
) -> Iterator[tuple[str, int, int, bytes]]:
    """``(topic, log_time, sequence, CDR bytes)`` in file order (dynarm writes steps in time
    order, so each channel's messages are in time order)."""
    try:
        for _schema, channel, message in reader.iter_messages(topics=topics, log_time_order=False):
            yield channel.topic, message.log_time, message.sequence, message.data
    except LogFormatError:
        raise
    except Exception as exc:
        raise corrupt_error(path, exc) from exc


_JOINT_STATE_FIELDS = ("position", "velocity", "effort")


def bulk_decode(s: ChannelSeries, meta: LogMeta, deserialize: Any) -> bool:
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


def _stack(path: Path, series: ChannelSeries, attr: str, width: int, what: str) -> np.ndarray:
    """Stack one array field of every message into ``(N, width)``.

    Raises:
        LogFormatError: some message has another length.
    """
    rows = [getattr(m, attr) for m in series.messages]
    bad = next((i for i, r in enumerate(rows) if len(r) != width), None)
    if bad is not None:
        raise format_error(
            path,
            f"channel {series.channel.topic} message {bad} has {len(rows[bad])} {attr} values, "
            f"expected {width} ({what})",
        )
    return np.array(rows, dtype=np.float64).reshape(len(rows), width)


def _read_joint_state(
    path: Path, series: ChannelSeries, meta: LogMeta, out: dict[str, Any]
) -> None:
    """Fill ``out`` with the StepRecord fields of a ``JointState`` channel."""
    channel = series.channel
    names = list(meta.joint_names if channel.names == "joints" else meta.rotor_names)
    for i, msg in enumerate(series.messages):
        if list(msg.name) != names:
            raise format_error(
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


def _read_xyz(path: Path, series: ChannelSeries, out: dict[str, Any]) -> None:
    """Fill ``out`` from a ``PointStamped`` / ``Vector3Stamped`` channel."""
    msg_field, rec_field = series.channel.fields[0]
    out[rec_field] = np.array(
        [
            (getattr(m, msg_field).x, getattr(m, msg_field).y, getattr(m, msg_field).z)
            for m in series.messages
        ],
        dtype=np.float64,
    ).reshape(len(series.messages), 3)


def _read_status(series: ChannelSeries, out: dict[str, Any]) -> None:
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


def decode_series(path: Path, s: ChannelSeries, meta: LogMeta, deserialize: Any) -> None:
    """Decode the raw messages of ``s``: in bulk when the channel qualifies
    (:func:`bulk_decode`), else message by message (then with their ``header.stamp``).

    Raises:
        LogFormatError: a message cannot be decoded.
    """
    if bulk_decode(s, meta, deserialize):
        return
    try:
        s.messages = [deserialize(raw, s.channel.msgtype) for raw in s.raw]
    except Exception as exc:
        raise corrupt_error(path, exc) from exc
    s.raw = []
    if s.channel.msgtype != FLOAT64 and s.channel.msgtype != DIAGNOSTIC_STATUS:
        s.stamps = [_stamp_ns(m) for m in s.messages]


def fill_fields(path: Path, s: ChannelSeries, meta: LogMeta, out: dict[str, Any]) -> None:
    """Fill ``out`` with the StepRecord fields of the decoded channel ``s`` (``(N, k)`` arrays;
    ``status``, ``flagged`` and ``active_limits`` of the status channel).

    Raises:
        LogFormatError: a message's names or lengths differ from the metadata's.
    """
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
        ).reshape(s.count)
    elif msgtype == DIAGNOSTIC_STATUS:
        _read_status(s, out)
