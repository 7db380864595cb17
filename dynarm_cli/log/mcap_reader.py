"""Read a dynarm log (MCAP, ROS 2 messages) back into arrays.

:func:`read_log` decodes every channel of :data:`~dynarm_cli.log.channels.CHANNELS` with
``mcap`` (CRC-checked) and rosbags' CDR deserialisers for the ROS 2 Humble types, and checks the
file against the ``dynarm`` metadata record. Any problem with the file (missing, not MCAP, truncated, corrupt, not a dynarm
log, missing channel, inconsistent channel lengths or names) raises
:class:`~dynarm_cli.errors.LogFormatError` with a one-line message naming the file.
"""

from __future__ import annotations

import json
import mmap
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import IO, Any

import numpy as np
from mcap.reader import McapReader, make_reader

from dynarm_cli.log.channels import (
    CHANNELS,
    FORMAT_VERSION,
    METADATA_NAME,
    SCENARIO_ATTACHMENT,
    SCENARIO_SHA256_KEY,
    Channel,
)
from dynarm_cli.log.integrity import (
    FileLayout,
    attachment_crc_problem,
    data_crc_problem,
    file_layout,
    scenario_hash_problem,
    summary_crc_problem,
)
from dynarm_cli.log.mcap_decode import (
    ChannelSeries,
    corrupt_error,
    decode_series,
    fill_fields,
    format_error,
    iter_raw,
    typestore,
)
from dynarm_cli.log.mcap_fast import iter_chunk_messages
from dynarm_cli.log.mcap_file import MCAP_MAGIC, mcap_truncation
from dynarm_cli.log.records import (
    JOINT_LIMIT_FIELDS,
    OPTIONAL_FIELDS,
    ROTOR_LIMIT_FIELDS,
    LogData,
    LogMeta,
)

__all__ = ["ChannelInfo", "LogData", "log_channels", "read_log", "read_topics"]


@dataclass(frozen=True)
class ChannelInfo:
    """One channel of a log file: topic, message type and number of messages."""

    topic: str
    msgtype: str
    count: int


def _check_magic(path: Path, f: IO[bytes]) -> None:
    """Raise when the file is not a complete MCAP file (start and end magic)."""
    head = f.read(len(MCAP_MAGIC))
    if head != MCAP_MAGIC:
        what = "is empty" if not head else "is not an MCAP file (bad magic)"
        raise format_error(path, what)
    problem = mcap_truncation(f)
    if problem is not None:
        raise format_error(path, problem)


class _OpenLog:
    """Opened, magic-checked MCAP file; wraps library errors into :class:`LogFormatError`.

    ``with _OpenLog(path) as log``: ``log.reader`` is the CRC-checking ``mcap`` reader and
    ``log.buf`` a read-only memory map of the whole file (for :mod:`~dynarm_cli.log.integrity`).
    """

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        if not self.path.exists():
            raise format_error(self.path, "file not found")
        if self.path.is_dir():
            raise format_error(self.path, "is a directory, not an MCAP file")
        try:
            self.file: IO[bytes] = open(self.path, "rb")  # noqa: SIM115 - closed in __exit__
        except OSError as exc:
            raise format_error(self.path, f"cannot open: {exc.strerror}") from exc
        self.buf: mmap.mmap | None = None

    def __enter__(self) -> _OpenLog:
        try:
            _check_magic(self.path, self.file)
            self.buf = mmap.mmap(self.file.fileno(), 0, access=mmap.ACCESS_READ)
            self.reader: McapReader = make_reader(self.file, validate_crcs=True)
            return self
        except BaseException:
            self.__exit__()
            raise

    def layout(self) -> FileLayout:
        """Footer and ``DataEnd`` of the file.

        Raises:
            LogFormatError: a malformed footer or ``DataEnd`` record.
        """
        assert self.buf is not None
        layout = file_layout(self.buf)
        if isinstance(layout, str):
            raise format_error(self.path, layout)
        return layout

    def check(self, problem: str) -> None:
        """Raise ``problem`` (if any) as a corrupt-file :class:`LogFormatError`."""
        if problem:
            raise format_error(self.path, f"is corrupt: {problem}")

    def __exit__(self, *exc: object) -> None:
        if self.buf is not None:
            self.buf.close()
            self.buf = None
        self.file.close()


def log_channels(path: Path) -> list[ChannelInfo]:
    """Channels of any MCAP file: topic, message type (schema name) and message count.

    Raises:
        LogFormatError: missing, not MCAP, truncated or corrupt file.
    """
    path = Path(path)
    with _OpenLog(path) as log:
        try:
            summary = log.reader.get_summary()
        except Exception as exc:
            raise corrupt_error(path, exc) from exc
        if summary is None:
            raise format_error(path, "has no MCAP summary section")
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


def _realism(value: Any) -> dict[str, float | int]:
    """The ``sim_realism`` JSON object: names to numbers (``seed`` an integer)."""
    if not isinstance(value, dict):
        raise ValueError(f"not a JSON object: {value!r}")
    out: dict[str, float | int] = {}
    for name, number in value.items():
        if isinstance(number, bool) or not isinstance(number, int | float):
            raise ValueError(f"{name}: {number!r} is not a number")
        out[str(name)] = number
    return out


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
        key = "sim_realism"  # absent from logs written before it existed
        kwargs[key] = _realism(json.loads(data.get(key, "{}")))
        for key in ("kind", "robot_name", "scenario_name", "scenario_hash"):
            kwargs[key] = data[key]
        key = "rate_hz"
        kwargs["rate_hz"] = float(data["rate_hz"])
    except KeyError as exc:
        raise format_error(path, f"'{METADATA_NAME}' metadata lacks key {key!r}") from exc
    except (ValueError, TypeError) as exc:
        raise format_error(path, f"'{METADATA_NAME}' metadata has a bad {key!r}: {exc}") from exc
    try:
        return LogMeta(scenario_yaml=scenario_yaml, **kwargs)
    except ValueError as exc:
        raise format_error(path, f"'{METADATA_NAME}' metadata is inconsistent: {exc}") from exc


def iter_messages(
    buf: Any, summary: Any, path: Path, reader: Any, channels: list[Channel]
) -> Iterator[tuple[str, int, int, bytes]]:
    """``(topic, log_time, sequence, CDR bytes)`` of ``channels`` in file order: straight from
    the indexed chunks (:func:`~dynarm_cli.log.mcap_fast.iter_chunk_messages`), or through the
    ``mcap`` reader for a log without chunk indexes."""
    if not summary.chunk_indexes:
        yield from iter_raw(path, reader, [c.topic for c in channels])
        return
    wanted = {c.topic for c in channels}
    topic_of = {cid: c.topic for cid, c in summary.channels.items() if c.topic in wanted}
    offsets = [ci.chunk_start_offset for ci in summary.chunk_indexes]
    try:
        for cid, log_time, sequence, data in iter_chunk_messages(buf, offsets, set(topic_of)):
            yield topic_of[cid], log_time, sequence, data
    except Exception as exc:
        raise corrupt_error(path, exc) from exc


@dataclass(frozen=True)
class _Topic:
    topic: str


def read_topics(path: Path, topics: Sequence[str]) -> list[tuple[str, int, bytes]]:
    """``(topic, log time [ns], CDR bytes)`` of every message on ``topics``, in file order,
    straight from the indexed chunks (CRC-checked; chunks without those topics are skipped).

    Raises:
        LogFormatError: missing, not MCAP, truncated or corrupt file.
    """
    path = Path(path)
    with _OpenLog(path) as log:
        assert log.buf is not None
        try:
            summary = log.reader.get_summary()
        except Exception as exc:
            raise corrupt_error(path, exc) from exc
        if summary is None:
            raise format_error(path, "has no MCAP summary section")
        wanted = set(topics)
        ids = {cid for cid, c in summary.channels.items() if c.topic in wanted}
        if not ids:
            return []
        if summary.chunk_indexes:  # only the chunks that hold one of the topics
            summary.chunk_indexes = [
                ci for ci in summary.chunk_indexes if ids & set(ci.message_index_offsets)
            ]
        channels: list[Any] = [_Topic(t) for t in topics]
        return [
            (topic, log_time, bytes(data))
            for topic, log_time, _, data in iter_messages(
                log.buf, summary, path, log.reader, channels
            )
        ]


def read_log(path: Path) -> LogData:
    """Read a whole dynarm log, checking its integrity.

    Every read checks the chunk CRCs (``mcap``), the data-section and summary CRCs and the
    ``scenario.yaml`` attachment's CRC and sha256 (:mod:`~dynarm_cli.log.integrity`).

    An incomplete log (``complete = false``, kept after a failure or an interrupt) reads back as
    its longest consistent prefix: the steps present on every channel and counted by the
    metadata, numbered 0, 1, … without a gap; what was left out is said in
    :attr:`LogData.partial_note`. A complete log must hold exactly ``steps`` messages on every
    channel.

    Args:
        path: ``.mcap`` file written by :class:`~dynarm_cli.log.mcap_writer.McapLogWriter`.

    Returns:
        :class:`LogData` with one row per control step; optional simulator fields are ``None``
        when the log has no such channel; ``complete`` is ``False`` for a log kept after a
        failure.

    Raises:
        LogFormatError: missing, not MCAP, truncated or corrupt file (a CRC mismatch); no
            ``dynarm`` metadata or scenario attachment, or an attachment whose hash differs
            from the metadata's; a required channel is missing; channels disagree in length,
            time stamps or names with each other or with the metadata.
    """
    path = Path(path)
    with _OpenLog(path) as log:
        layout = log.layout()
        assert log.buf is not None
        log.check(summary_crc_problem(log.buf, layout))
        reader = log.reader
        try:
            summary = reader.get_summary()
            metadata = [m for m in reader.iter_metadata() if m.name == METADATA_NAME]
            attachments = [a for a in reader.iter_attachments() if a.name == SCENARIO_ATTACHMENT]
        except Exception as exc:
            raise corrupt_error(path, exc) from exc
        if summary is None:
            raise format_error(path, "has no MCAP summary section")
        if not metadata:
            raise format_error(
                path, f"has no '{METADATA_NAME}' metadata record (not a dynarm log?)"
            )
        data = dict(metadata[-1].metadata)
        try:
            version = int(data.get("format_version", ""))
        except ValueError:
            raise format_error(path, "has no valid format_version in its metadata") from None
        if version > FORMAT_VERSION:
            raise format_error(
                path, f"has log format version {version}, this dynarm reads up to {FORMAT_VERSION}"
            )
        if not attachments:
            raise format_error(path, f"has no '{SCENARIO_ATTACHMENT}' attachment")
        # the hash first: its message names both hashes; then the CRCs of what is left
        log.check(
            scenario_hash_problem(
                SCENARIO_ATTACHMENT, attachments[-1].data, data.get(SCENARIO_SHA256_KEY)
            )
        )
        index = [a for a in summary.attachment_indexes if a.name == SCENARIO_ATTACHMENT]
        if index:
            log.check(
                attachment_crc_problem(log.buf, index[-1].offset, index[-1].length, index[-1].name)
            )
        log.check(data_crc_problem(log.buf, layout))
        try:
            scenario_yaml = attachments[-1].data.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise format_error(path, f"'{SCENARIO_ATTACHMENT}' attachment is not UTF-8") from exc
        meta = metadata_to_meta(path, data, scenario_yaml)
        complete, steps = _complete_and_steps(path, data)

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
                raise format_error(path, f"lacks required channel {channel.topic}")
            if types_in_file[channel.topic] != channel.msgtype:
                raise format_error(
                    path,
                    f"channel {channel.topic} has type {types_in_file[channel.topic]!r}, "
                    f"expected {channel.msgtype}",
                )
            wanted.append(channel)

        series = {c.topic: ChannelSeries(c, [], [], []) for c in wanted}
        for topic, log_time, sequence, raw in iter_messages(log.buf, summary, path, reader, wanted):
            s = series[topic]
            s.log_times.append(log_time)
            s.sequences.append(sequence)
            s.raw.append(raw)
        note = "" if complete else _cut_partial(path, series, steps)
        if not complete:
            steps = series[CHANNELS[0].topic].count
        deserialize = typestore().deserialize_cdr
        for s in series.values():
            decode_series(path, s, meta, deserialize)

    return _assemble(path, meta, data, series, complete=complete, steps=steps, note=note)


def _complete_and_steps(path: Path, data: dict[str, str]) -> tuple[bool, int]:
    """The metadata's ``complete`` flag and ``steps`` count.

    Raises:
        LogFormatError: ``complete`` is not ``true``/``false``, or ``steps`` is not a count.
    """
    flag = data.get("complete", "true")
    if flag not in ("true", "false"):
        raise format_error(
            path, f"has a bad 'complete' in its metadata: {flag!r} (allowed: true, false)"
        )
    try:
        steps = int(data["steps"])
    except KeyError:
        raise format_error(path, f"'{METADATA_NAME}' metadata lacks key 'steps'") from None
    except ValueError:
        raise format_error(path, "has a bad 'steps' in its metadata") from None
    if steps < 0:
        raise format_error(path, f"has a bad 'steps' in its metadata: {steps} < 0")
    return flag == "true", steps


def _cut_partial(path: Path, series: dict[str, ChannelSeries], steps: int) -> str:
    """Cut an incomplete log's channels to their longest consistent prefix (in place).

    The prefix is the first ``n = min(steps, every channel's count)`` steps; on every channel
    those must be the steps ``0 … n−1`` in order (MCAP ``sequence``). Messages after them (the
    step being written when the run stopped) are dropped.

    Returns:
        What was left out ("" when nothing).

    Raises:
        LogFormatError: a channel's first ``n`` messages are not the steps ``0 … n−1``.
    """
    counts = {topic: s.count for topic, s in series.items()}
    n = min([steps, *counts.values()])
    expected = np.arange(n, dtype=np.int64)
    for topic, s in series.items():
        if not np.array_equal(np.array(s.sequences[:n], dtype=np.int64), expected):
            raise format_error(
                path,
                f"is an incomplete log whose channel {topic} does not hold the steps 0-{n - 1} "
                "in order (a step is missing or repeated)",
            )
        del s.raw[n:], s.log_times[n:], s.sequences[n:]
    parts = []
    longer = sorted(topic for topic, count in counts.items() if count > n)
    if longer:
        parts.append(
            f"dropped the half-written step {n} ({len(longer)} of {len(counts)} channels had it)"
        )
    if steps > n:
        parts.append(f"the metadata counts {steps} steps, the channels hold {n}")
    return "; ".join(parts)


def _assemble(
    path: Path,
    meta: LogMeta,
    data: dict[str, str],
    series: dict[str, ChannelSeries],
    *,
    complete: bool,
    steps: int,
    note: str,
) -> LogData:
    """Check lengths and stamps across channels and build :class:`LogData`."""
    reference = series[CHANNELS[0].topic]
    n = reference.count
    for s in series.values():
        if s.count != n:
            raise format_error(
                path,
                f"has inconsistent lengths: {s.channel.topic} has {s.count} messages, "
                f"{reference.channel.topic} has {n}",
            )
    if steps != n:
        raise format_error(path, f"has {n} steps but its metadata says {steps}")
    t_ns = np.array(reference.log_times, dtype=np.int64)
    for s in series.values():
        if not np.array_equal(np.array(s.log_times, dtype=np.int64), t_ns) or (
            s.stamps and not np.array_equal(np.array(s.stamps, dtype=np.int64), t_ns)
        ):
            raise format_error(
                path, f"channel {s.channel.topic} time stamps differ from {reference.channel.topic}"
            )

    out: dict[str, Any] = dict.fromkeys(OPTIONAL_FIELDS)
    for s in series.values():
        fill_fields(path, s, meta, out)

    return LogData(
        meta=meta,
        t=t_ns.astype(np.float64) / 1e9,
        complete=complete,
        error=data.get("error", ""),
        partial_note=note,
        format_version=int(data.get("format_version", FORMAT_VERSION)),
        path=str(path),
        **out,
    )
