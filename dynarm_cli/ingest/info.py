"""``dynarm info``: what a bag or log holds, from its index and metadata only (no decoding).

ROS 1 bags: the connection records and chunk indexes (per-topic first/last times are exact).
ROS 2 bags: ``metadata.yaml`` or the storage's own index (sqlite3 tables, MCAP summary); the
per-topic rate is the count over the bag's duration. dynarm logs: the MCAP summary and the
``dynarm`` metadata record.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

from dynarm_cli.ingest.errors import BagReadError
from dynarm_cli.runs.sources.bags import open_bags
from dynarm_cli.runs.sources.detect import FORMAT_DYNARM, FORMAT_ROS1, detect_format

_NS = 1_000_000_000


@dataclass(frozen=True)
class TopicInfoRow:
    """One topic.

    Attributes:
        topic: topic name.
        msgtype: message type (``pkg/msg/Name``; ``""`` when the connections disagree).
        count: number of messages.
        rate_hz: mean rate [Hz]: ``(count − 1) / (last − first)`` where the index has per-topic
            times (ROS 1, dynarm), else ``(count − 1) / duration`` (``None`` for < 2 messages).
        rate_exact: whether ``rate_hz`` comes from the topic's own first/last times.
        has_definition: the bag stores the message definition (``None`` when unknown).
        connections: number of connections (publishers / files) of the topic.
    """

    topic: str
    msgtype: str
    count: int
    rate_hz: float | None
    rate_exact: bool
    has_definition: bool | None
    connections: int = 1


@dataclass(frozen=True)
class InfoResult:
    """Summary of one input (possibly several files of one run).

    Attributes:
        paths: inputs as given.
        format: ``ros1``, ``ros2`` or ``dynarm``.
        storage: container description (``rosbag v2.0``, ``sqlite3``, ``mcap``, ...).
        size_bytes: total size of the files.
        start_ns, end_ns: first and last message time [ns] (``None`` when empty).
        duration: ``end − start`` [s].
        message_count: number of messages.
        topics: one row per topic, sorted by name.
        details: extra facts (compression, ROS distro, dynarm log metadata, ...).
    """

    paths: tuple[str, ...]
    format: str
    storage: str
    size_bytes: int
    start_ns: int | None
    end_ns: int | None
    duration: float
    message_count: int
    topics: tuple[TopicInfoRow, ...]
    details: dict[str, str] = field(default_factory=dict)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        out = asdict(self)
        out["topics"] = [asdict(t) for t in self.topics]
        return out


def _size(path: Path) -> int:
    if path.is_dir():
        return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())
    return path.stat().st_size


def _dynarm_info(path: Path) -> InfoResult:
    from mcap.reader import make_reader

    from dynarm_cli.log.channels import METADATA_NAME

    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            metadata = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
    except Exception as exc:
        raise BagReadError(f"{path}: is corrupt ({type(exc).__name__}: {exc})") from exc
    if summary is None:
        raise BagReadError(f"{path}: has no MCAP summary section")
    stats = summary.statistics
    counts = stats.channel_message_counts if stats else {}
    start = int(stats.message_start_time) if stats and stats.message_count else None
    end = int(stats.message_end_time) if stats and stats.message_count else None
    duration = (end - start) / _NS if start is not None and end is not None else 0.0
    rows = []
    for cid, channel in sorted(summary.channels.items(), key=lambda kv: kv[1].topic):
        schema = summary.schemas.get(channel.schema_id)
        n = int(counts.get(cid, 0))
        rows.append(
            TopicInfoRow(
                topic=channel.topic,
                msgtype=schema.name if schema else "",
                count=n,
                rate_hz=(n - 1) / duration if n > 1 and duration > 0 else None,
                rate_exact=True,
                has_definition=bool(schema and schema.data),
            )
        )
    meta = metadata.get(METADATA_NAME, {})
    details: dict[str, str] = {
        k: meta[k]
        for k in ("kind", "robot_name", "scenario_name", "steps", "complete", "rate_hz")
        if k in meta
    }
    details["format_version"] = meta.get("format_version", "")
    return InfoResult(
        paths=(str(path),),
        format=FORMAT_DYNARM,
        storage="mcap (dynarm log)",
        size_bytes=_size(path),
        start_ns=start,
        end_ns=end,
        duration=duration,
        message_count=int(stats.message_count) if stats else 0,
        topics=tuple(rows),
        details=details,
    )


def bag_info(paths: Sequence[Path]) -> InfoResult:
    """Topics, types, counts, duration and rates of a bag, split bag or dynarm log.

    Args:
        paths: one dynarm log, or bag inputs of one ROS version (as for
            :func:`~dynarm_cli.runs.load.load_dataset`).

    Raises:
        BagReadError: missing, unknown, truncated or corrupt input; mixed inputs.
    """
    from rosbags.interfaces import MessageDefinitionFormat

    paths = [Path(p) for p in paths]
    if not paths:
        raise BagReadError("no input given")
    formats = [detect_format(p) for p in paths]
    if FORMAT_DYNARM in formats:
        if len(paths) != 1:
            raise BagReadError(f"{', '.join(map(str, paths))}: pass a dynarm log alone")
        return _dynarm_info(paths[0])
    if len(set(formats)) > 1:
        raise BagReadError(f"{', '.join(map(str, paths))}: mixes ROS 1 and ROS 2 bags")
    ros1 = formats[0] == FORMAT_ROS1
    with open_bags(paths, 1 if ros1 else 2) as reader:
        count = int(reader.message_count)
        start = int(reader.start_time) if count else None
        end = int(reader.end_time) - 1 if count else None
        duration = (end - start) / _NS if start is not None and end is not None else 0.0
        rows = []
        storages: set[str] = set()
        details: dict[str, str] = {}
        for sub in reader.readers:
            storage = getattr(sub, "storage", None)
            inner = getattr(storage, "storages", None) or ([storage] if storage else [])
            for plugin in inner:
                name = type(plugin).__name__
                storages.add({"Sqlite3Reader": "sqlite3", "McapReader": "mcap"}.get(name, name))
            for attr in ("compression_mode", "compression_format"):
                value = getattr(sub, attr, None) if not ros1 else None
                if value:
                    details[attr] = str(value)
        for topic, info in sorted(reader.topics.items()):
            n = int(info.msgcount)
            rate: float | None = None
            exact = False
            if ros1:
                times = [
                    ix.time
                    for c in info.connections
                    for ix in getattr(c.owner, "indexes", {}).get(c.id, [])
                ]
                if len(times) > 1 and max(times) > min(times):
                    rate = (len(times) - 1) / ((max(times) - min(times)) / _NS)
                    exact = True
            if rate is None and n > 1 and duration > 0:
                rate = (n - 1) / duration
            has_def = all(
                c.msgdef.format != MessageDefinitionFormat.NONE and bool(c.msgdef.data)
                for c in info.connections
            )
            rows.append(
                TopicInfoRow(
                    topic=topic,
                    msgtype=info.msgtype or "",
                    count=n,
                    rate_hz=rate,
                    rate_exact=exact,
                    has_definition=has_def,
                    connections=len(info.connections),
                )
            )
    storage = "rosbag v2.0" if ros1 else "ROS 2 bag (" + ", ".join(sorted(storages)) + ")"
    if len(paths) > 1:
        details["files"] = str(len(paths))
    return InfoResult(
        paths=tuple(str(p) for p in paths),
        format=formats[0],
        storage=storage,
        size_bytes=sum(_size(p) for p in paths),
        start_ns=start,
        end_ns=end,
        duration=duration,
        message_count=count,
        topics=tuple(rows),
        details=details,
    )


def _human_size(n: int) -> str:
    size = float(n)
    for unit in ("B", "KiB", "MiB", "GiB"):
        if size < 1024 or unit == "GiB":
            return f"{size:.1f} {unit}" if unit != "B" else f"{n} B"
        size /= 1024
    return f"{n} B"


def _stamp(ns: int | None) -> str:
    if ns is None:
        return "-"
    when = _dt.datetime.fromtimestamp(ns / _NS, tz=_dt.timezone.utc)
    return f"{ns / _NS:.6f} ({when:%Y-%m-%d %H:%M:%S} UTC)"


def format_info(info: InfoResult) -> str:
    """``rosbag info``-style text of an :class:`InfoResult` (no trailing newline)."""
    lines = [
        f"path:      {', '.join(info.paths)}",
        f"format:    {info.format} ({info.storage})",
        f"duration:  {info.duration:.3f} s",
        f"start:     {_stamp(info.start_ns)}",
        f"end:       {_stamp(info.end_ns)}",
        f"size:      {_human_size(info.size_bytes)}",
        f"messages:  {info.message_count}",
    ]
    for key, value in sorted(info.details.items()):
        lines.append(f"{key + ':':<10} {value}")
    if not info.topics:
        lines.append("topics:    none")
        return "\n".join(lines)
    width = max(len(t.topic) for t in info.topics)
    cwidth = max(len(str(t.count)) for t in info.topics)
    lines.append("topics:")
    for t in info.topics:
        rate = "   -    " if t.rate_hz is None else f"{t.rate_hz:8.1f}"
        approx = " " if t.rate_exact or t.rate_hz is None else "~"
        note = "" if t.has_definition in (True, None) else "  (no definition in bag)"
        conns = f"  ({t.connections} connections)" if t.connections > 1 else ""
        lines.append(
            f"  {t.topic:<{width}}  {t.count:>{cwidth}} msgs @{approx}{rate} Hz : {t.msgtype}{note}{conns}"
        )
    return "\n".join(lines)
