"""The ROS bag adapter: ROS 1 and ROS 2 bags into a :class:`~dynarm_cli.runs.dataset.Dataset`.

Several paths of one ROS version are one run (split bags, or several files of one recording) and
are merged in time order. Messages are decoded with rosbags (``AnyReader`` reads both versions;
the typestore of :mod:`dynarm_cli.ingest.msgs` is per version); the topic map says which field
is which quantity; every message is stamped with its ``header.stamp`` (or the bag's receive time
for headerless messages and zero stamps).
"""

from __future__ import annotations

import operator
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from dynarm_cli.errors import LogFormatError
from dynarm_cli.ingest.errors import MissingTopicsError, UnknownMessageTypeError
from dynarm_cli.ingest.topic_map import FieldSpec, TopicMap, TopicSpec, load_topic_map
from dynarm_cli.runs.align import make_series
from dynarm_cli.runs.dataset import Dataset, Skipped, TopicUse
from dynarm_cli.runs.quantities import QUANTITIES
from dynarm_cli.runs.sources.collect import Collected, assemble
from dynarm_cli.runs.sources.detect import FORMAT_ROS1, FORMAT_ROS2, _fail
from dynarm_cli.runs.sources.tf import TfEdges, add_link_frames

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection

_NS = 1_000_000_000
#: Message types whose ``transforms`` give the link frames (ROS 2 / ROS 1 tf2, ROS 1 tf).
TF_TYPES = ("tf2_msgs/msg/TFMessage", "tf/msg/tfMessage")


def _reader_hint(problem: str) -> str:
    """Repair hint for a rosbags reader error."""
    low = problem.lower()
    if "not indexed" in low or "index" in low:
        return "; the bag is truncated or its index is damaged: `rosbag reindex` may repair it"
    if "malformed" in low or "not a database" in low or "database" in low:
        return "; the sqlite3 storage is truncated or corrupt"
    return ""


@contextmanager
def open_bags(paths: Sequence[Path], ros_version: int) -> Iterator[AnyReader]:
    """rosbags ``AnyReader`` over ``paths`` (one ROS version), errors as :class:`BagReadError`."""
    from rosbags.highlevel import AnyReader, AnyReaderError

    from dynarm_cli.ingest.msgs import base_store

    where = ", ".join(str(p) for p in paths)
    reader = AnyReader(list(paths), default_typestore=base_store(ros_version))
    try:
        reader.open()
    except (AnyReaderError, Exception) as exc:
        problem = " ".join(str(a) for a in exc.args) or type(exc).__name__
        raise _fail(
            where, f"cannot be read ({type(exc).__name__}: {problem}){_reader_hint(problem)}"
        ) from exc
    try:
        yield reader
    finally:
        reader.close()


# -- decoding -----------------------------------------------------------------------------------


@dataclass
class _FieldPlan:
    """How one message field of one topic becomes columns of one quantity."""

    path: str
    spec: FieldSpec
    getter: Callable[[Any], Any]
    kind: str = ""  # "array" | "xyz" | "scalar" once seen
    dead: str = ""  # reason when the field cannot be used
    rows: dict[tuple[str, ...], tuple[list[int], list[Any]]] = field(default_factory=dict)
    empty: int = 0
    mismatched: int = 0
    unnamed: int = 0


@dataclass
class _TopicPlan:
    """Decoding plan of one topic."""

    spec: TopicSpec
    msgtype: str
    fields: list[_FieldPlan]
    count: int = 0
    header: bool | None = None
    zero_stamps: int = 0
    stamps: list[int] = field(default_factory=list)

    @property
    def is_tf(self) -> bool:
        """A ``TFMessage`` topic whose ``transforms`` feed the link frames."""
        return any(QUANTITIES[f.spec.quantity].group == "links" for f in self.fields)


def _getter(path: str) -> Callable[[Any], Any]:
    if not path:
        return lambda msg: msg
    return operator.attrgetter(path)


def _kind(value: Any) -> str:
    if isinstance(value, (np.ndarray, list, tuple)):
        return "array"
    if all(hasattr(value, a) for a in ("x", "y", "z")):
        return "xyz"
    if isinstance(value, (bool, int, float, np.number, np.bool_)):
        return "scalar"
    return type(value).__name__


def _kind_problem(plan: _TopicPlan, fp: _FieldPlan) -> str:
    """Reason why the field's kind does not fit its quantity ("" when it fits)."""
    group = QUANTITIES[fp.spec.quantity].group
    spec = plan.spec
    if group == "xyz":
        return "" if fp.kind == "xyz" else f"is {fp.kind}, quantity needs x/y/z"
    if group == "scalar":
        return "" if fp.kind == "scalar" else f"is {fp.kind}, quantity needs a number"
    if fp.kind == "array":
        return ""
    if fp.kind == "scalar" and (
        spec.demux or (isinstance(spec.names, list) and len(spec.names) == 1)
    ):
        return ""
    if fp.kind == "scalar":
        return "is one number: give demux: frame_id or a one-element names list"
    return f"is {fp.kind}, quantity needs an array"


def _labels(plan: _TopicPlan, msg: Any, size: int) -> tuple[str, ...] | None:
    names = plan.spec.names
    if isinstance(names, list):
        return tuple(names)
    if isinstance(names, str):
        return tuple(names.format(i=i + 1) for i in range(size))
    got = getattr(msg, "name", None)
    if got is None:
        return None
    return tuple(str(n) for n in got)


def _demux_label(spec: TopicSpec, msg: Any) -> str:
    frame = str(getattr(getattr(msg, "header", None), "frame_id", "") or "")
    if not frame:
        return ""
    if frame in spec.frame_names:
        return spec.frame_names[frame]
    if frame.lstrip("/") in spec.frame_names:
        return spec.frame_names[frame.lstrip("/")]
    return frame.strip("/").rsplit("/", 1)[-1]


def _collect(plan: _TopicPlan, msg: Any, receive_ns: int) -> None:
    """Add one decoded message to its topic plan."""
    spec = plan.spec
    header = getattr(msg, "header", None)
    if plan.header is None:
        plan.header = header is not None and hasattr(header, "stamp")
    stamp = receive_ns
    if plan.header and spec.time != "receive" and header is not None:
        s = header.stamp
        ns = int(s.sec) * _NS + int(s.nanosec)
        if ns == 0:
            plan.zero_stamps += 1
        else:
            stamp = ns
    plan.count += 1
    plan.stamps.append(stamp)
    for fp in plan.fields:
        if fp.dead:
            continue
        try:
            value = fp.getter(msg)
        except AttributeError:
            fp.dead = f"{plan.msgtype} has no field {fp.path!r}"
            continue
        if not fp.kind:
            fp.kind = _kind(value)
            fp.dead = _kind_problem(plan, fp)
            if fp.dead:
                fp.dead = f"field {fp.path or '(message)'} {fp.dead}"
                continue
        if fp.kind == "array":
            arr = np.asarray(value, dtype=np.float64).reshape(-1)
            if arr.size == 0:
                fp.empty += 1
                continue
            labels = _labels(plan, msg, arr.size)
            if labels is None:
                fp.dead = f"{plan.msgtype} has no name list: give names in the topic map"
                continue
            if len(labels) != arr.size:
                fp.mismatched += 1
                continue
            row: Any = arr
        elif fp.kind == "xyz":
            labels = ("x", "y", "z")
            row = (float(value.x), float(value.y), float(value.z))
        else:
            if spec.demux:
                label = _demux_label(spec, msg)
                if not label:
                    fp.unnamed += 1
                    continue
                labels = (label,)
            elif isinstance(spec.names, list):
                labels = (spec.names[0],)
            else:
                labels = ("",)
            row = (float(value),)
        bucket = fp.rows.get(labels)
        if bucket is None:
            bucket = fp.rows[labels] = ([], [])
        bucket[0].append(stamp)
        bucket[1].append(row)


def _namespace_hint(tmap: TopicMap, bag_topics: Sequence[str]) -> str:
    """Suggest a namespace when the bag's topics end like the map's."""
    ns = tmap.namespace
    for spec in tmap.topics:
        if not ns or not spec.topic.startswith(ns + "/"):
            continue
        suffix = spec.topic[len(ns) :]
        for topic in bag_topics:
            if topic.endswith(suffix) and topic != spec.topic:
                other = topic[: -len(suffix)] or "/"
                return f"; the bag's topics look like namespace {other}: pass --namespace {other}"
    return ""


def _read_bags(
    paths: Sequence[Path],
    ros_version: int,
    tmap: TopicMap,
    msg_dirs: Sequence[Path],
    skip_unknown_types: bool,
) -> tuple[Collected, dict[str, str]]:
    """Decode the mapped topics of the bags into raw columns."""
    from dynarm_cli.ingest.msgs import missing_type_message, resolve_types

    collected = Collected()
    where = ", ".join(str(p) for p in paths)
    with open_bags(paths, ros_version) as reader:
        connections: list[Connection] = list(reader.connections)
        bag_types: dict[str, str] = {}
        for c in connections:
            bag_types.setdefault(c.topic, c.msgtype)
        wanted = [t for t in tmap.topics if t.use]
        present = [t for t in wanted if t.topic in bag_types]
        if not present:
            listed = ", ".join(t.topic for t in wanted)
            have = ", ".join(sorted(bag_types)) or "none"
            raise MissingTopicsError(
                f"{where}: none of the topics of topic map {tmap.name} ({listed}) is in the bag "
                f"(it has: {have}){_namespace_hint(tmap, sorted(bag_types))}"
            )
        for t in tmap.topics:
            if t.topic not in bag_types:
                if t.use:
                    collected.skipped.append(Skipped(f"topic {t.topic}", "not in the bag"))
            elif not t.use:
                collected.skipped.append(
                    Skipped(
                        f"topic {t.topic}",
                        f"not decoded (use: false){': ' + t.note if t.note else ''}",
                    )
                )
        plans: dict[str, _TopicPlan] = {}
        for t in present:
            msgtype = bag_types[t.topic]
            if t.type is not None and msgtype != t.type:
                collected.skipped.append(
                    Skipped(
                        f"topic {t.topic}", f"has type {msgtype}, the topic map expects {t.type}"
                    )
                )
                continue
            plan = _TopicPlan(
                spec=t,
                msgtype=msgtype,
                fields=[_FieldPlan(p, f, _getter(p)) for p, f in t.fields.items()],
            )
            if plan.is_tf and msgtype not in TF_TYPES:
                collected.skipped.append(
                    Skipped(
                        f"topic {t.topic}",
                        f"has type {msgtype}; link_pos and link_quat come from "
                        f"{' or '.join(TF_TYPES)} only",
                    )
                )
                continue
            plans[t.topic] = plan
        mapped = {t.topic for t in tmap.topics}
        unmapped = {t: m for t, m in bag_types.items() if t not in mapped}
        needed = [c for c in connections if c.topic in plans]
        types = resolve_types(ros_version, connections, needed, msg_dirs)
        if types.missing:
            if not skip_unknown_types:
                raise UnknownMessageTypeError(
                    f"{where}: {missing_type_message(types.missing, msg_dirs)}"
                )
            bad = {
                c.topic
                for c in needed
                if resolve_types(ros_version, connections, [c], msg_dirs).missing
            }
            for topic in sorted(bad):
                collected.skipped.append(
                    Skipped(
                        f"topic {topic}",
                        f"no message definition for {plans[topic].msgtype} (or a type it uses); "
                        "provide a .msg dir with --msg-dir",
                    )
                )
                del plans[topic]
            needed = [c for c in needed if c.topic in plans]
            types = resolve_types(ros_version, connections, needed, msg_dirs)
        store = types.store
        deserialize = store.deserialize_ros1 if ros_version == 1 else store.deserialize_cdr
        tf = TfEdges()
        index = 0
        try:
            for conn, receive_ns, rawdata in reader.messages(connections=needed):
                plan = plans[conn.topic]
                try:
                    msg = deserialize(rawdata, conn.msgtype)
                except Exception as exc:
                    owner = getattr(getattr(conn, "owner", None), "path", where)
                    raise _fail(
                        owner,
                        f"is corrupt: message {plan.count} of {conn.topic} ({conn.msgtype}) at "
                        f"{receive_ns / _NS:.6f} s does not decode ({type(exc).__name__}: {exc})",
                    ) from exc
                if plan.is_tf:
                    plan.count += 1
                    tf.add_message(conn.topic, msg, receive_ns, static=_is_static(plan))
                else:
                    _collect(plan, msg, receive_ns)
                index += 1
        except LogFormatError:
            raise
        except Exception as exc:
            problem = str(exc).strip() or type(exc).__name__
            raise _fail(
                where,
                f"is truncated or corrupt: reading stopped after {index} messages "
                f"({type(exc).__name__}: {problem}){_reader_hint(problem)}",
            ) from exc
    for topic, plan in plans.items():
        if plan.is_tf:
            if plan.count == 0:
                collected.skipped.append(Skipped(f"topic {topic}", "has no messages"))
            collected.uses[topic] = TopicUse(
                topic,
                plan.msgtype,
                plan.count,
                "header",
                None,
                (),
                types.sources.get(plan.msgtype, ""),
            )
            continue
        _finish_topic(collected, topic, plan, types.sources.get(plan.msgtype, ""))
    tf_topics = [t for t, p in plans.items() if p.is_tf and not _is_static(p)]
    add_link_frames(collected, tf, tf_topics[0] if tf_topics else "/tf")
    for topic, plan in plans.items():
        if plan.is_tf and not collected.uses[topic].quantities:
            del collected.uses[topic]  # no frame came of it: the skip says why
    return collected, unmapped


def _is_static(plan: _TopicPlan) -> bool:
    """``/tf_static``-like topic (latched transforms that hold for the whole run)."""
    return plan.spec.topic.rstrip("/").endswith("tf_static")


def _finish_topic(collected: Collected, topic: str, plan: _TopicPlan, type_source: str) -> None:
    """Turn a topic's collected rows into raw columns."""
    if plan.count == 0:
        collected.skipped.append(Skipped(f"topic {topic}", "has no messages"))
        return
    stamps = np.array(plan.stamps, dtype=np.int64)
    collected.stamps[topic] = stamps
    if plan.spec.demux:
        collected.demuxed.add(topic)
    if not plan.header or plan.spec.time == "receive":
        source = "receive"
    elif plan.zero_stamps:
        source = "header+receive"
        collected.skipped.append(
            Skipped(
                f"topic {topic} header stamps",
                f"{plan.zero_stamps} of {plan.count} messages had a zero stamp; their receive "
                "time was used",
            )
        )
    else:
        source = "header"
    quantities: list[str] = []
    for fp in plan.fields:
        what = f"{topic} field {fp.path or '(message)'} → {fp.spec.quantity}"
        if fp.dead:
            collected.skipped.append(Skipped(what, fp.dead))
            continue
        for count, problem in (
            (fp.mismatched, "messages whose name list and values differ in length were dropped"),
            (fp.unnamed, "messages without frame_id were dropped"),
        ):
            if count:
                collected.skipped.append(Skipped(what, f"{count} {problem}"))
        if not fp.rows:
            if fp.empty:
                collected.skipped.append(Skipped(what, "the field is empty in every message"))
            continue
        method = fp.spec.interp or QUANTITIES[fp.spec.quantity].interp
        per_label: dict[str, tuple[list[np.ndarray], list[np.ndarray]]] = {}
        for labels, (times, rows) in fp.rows.items():
            t = np.array(times, dtype=np.int64)
            v = np.array(rows, dtype=np.float64).reshape(len(rows), len(labels)) * fp.spec.scale
            for j, label in enumerate(labels):
                ts, vs = per_label.setdefault(label, ([], []))
                ts.append(t)
                vs.append(v[:, j])
        for label, (ts, vs) in per_label.items():
            collected.add(
                fp.spec.quantity,
                label,
                topic,
                make_series(np.concatenate(ts), np.concatenate(vs)),
                method,
            )
        quantities.append(fp.spec.quantity)
    span = (stamps.max() - stamps.min()) / _NS if stamps.size > 1 else 0.0
    collected.uses[topic] = TopicUse(
        topic=topic,
        msgtype=plan.msgtype,
        count=plan.count,
        time_source=source,
        rate_hz=(stamps.size - 1) / span if span > 0 else None,
        quantities=tuple(quantities),
        type_source=type_source,
    )


def load_bags(
    paths: Sequence[Path],
    ros_version: int,
    *,
    topic_map: Path | None,
    namespace: str | None,
    msg_dirs: Sequence[Path],
    rate_hz: float | None,
    skip_unknown_types: bool,
) -> Dataset:
    """One run from bags of one ROS version (see :func:`~dynarm_cli.runs.load.load_dataset`)."""
    tmap = load_topic_map(topic_map, namespace)
    collected, unmapped = _read_bags(paths, ros_version, tmap, msg_dirs, skip_unknown_types)
    if not collected.columns:
        reasons = "; ".join(f"{s.what}: {s.reason}" for s in collected.skipped[:6])
        raise MissingTopicsError(
            f"{', '.join(map(str, paths))}: no quantity of topic map {tmap.name} could be read "
            f"({reasons})"
        )
    first = paths[0]
    return assemble(
        collected,
        name=first.stem if first.is_file() else first.name,
        files=[str(p) for p in paths],
        source_format=FORMAT_ROS1 if ros_version == 1 else FORMAT_ROS2,
        topic_map=f"{tmap.name} ({tmap.source})",
        grid_topic=tmap.grid_topic,
        rate_hz=rate_hz,
        rename=dict(tmap.rename),
        unmapped=unmapped,
    )
