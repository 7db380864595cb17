"""Open dynarm logs, ROS 1 bags and ROS 2 bags and load them as one :class:`Dataset`.

Inputs (detected from the file content, not the name):

* a dynarm MCAP log (an MCAP file with the ``dynarm`` metadata record), read with
  :func:`~dynarm_cli.log.mcap_reader.read_log`;
* a ROS 2 bag: a bag directory (``metadata.yaml`` + sqlite3 ``.db3`` or ``.mcap`` storage,
  split bags included), or a bare ``.mcap`` / ``.db3`` file;
* a ROS 1 ``.bag`` file (v2.0, indexed).

Several paths of one ROS version are one run (split bags, or several files of one recording) and
are merged in time order. Messages are decoded with rosbags and the typestore of
:mod:`dynarm_cli.ingest.msgs`; the topic map says which field is which quantity; every message
is stamped with its ``header.stamp`` (or the bag's receive time for headerless messages and zero
stamps) and every quantity is resampled onto one grid (:mod:`dynarm_cli.ingest.align`).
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
from dynarm_cli.ingest.align import Series, describe_method, make_series, resample, uniform_grid
from dynarm_cli.ingest.dataset import Dataset, Quantity, Skipped, TopicUse
from dynarm_cli.ingest.errors import BagReadError, MissingTopicsError, UnknownMessageTypeError
from dynarm_cli.ingest.topic_map import QUANTITIES, FieldSpec, TopicMap, TopicSpec, load_topic_map

if TYPE_CHECKING:
    from rosbags.highlevel import AnyReader
    from rosbags.interfaces import Connection

    from dynarm_cli.log.records import LogData

FORMAT_DYNARM = "dynarm"
FORMAT_ROS1 = "ros1"
FORMAT_ROS2 = "ros2"

MCAP_MAGIC = b"\x89MCAP0\r\n"
SQLITE_MAGIC = b"SQLite format 3\x00"
ROS1_MAGIC = b"#ROSBAG V2.0"
_NS = 1_000_000_000
_ALLOWED_INPUTS = (
    "a dynarm .mcap log, a ROS 2 bag directory, a ROS 2 .mcap or .db3 file, a ROS 1 .bag file"
)


def _fail(path: Path | str, problem: str) -> BagReadError:
    return BagReadError(f"{path}: {problem}".replace("\n", " "))


def _mcap_complete(path: Path) -> None:
    """Raise when an MCAP file lacks its end magic (truncated or never closed)."""
    with open(path, "rb") as f:
        f.seek(0, 2)
        size = f.tell()
        if size < 2 * len(MCAP_MAGIC):
            raise _fail(path, "is truncated (shorter than an MCAP header and footer)")
        f.seek(size - len(MCAP_MAGIC))
        if f.read(len(MCAP_MAGIC)) != MCAP_MAGIC:
            raise _fail(
                path,
                "is truncated or was not closed (no MCAP end magic); a recording that was "
                "killed leaves such a file: `mcap recover` can rebuild it",
            )


def _is_dynarm_mcap(path: Path) -> bool:
    """Whether an MCAP file carries dynarm's ``dynarm`` metadata record."""
    from mcap.reader import make_reader

    from dynarm_cli.log.channels import METADATA_NAME

    try:
        with open(path, "rb") as f:
            summary = make_reader(f).get_summary()
    except Exception as exc:
        raise _fail(path, f"is corrupt ({type(exc).__name__}: {exc})") from exc
    if summary is None:
        return False
    return any(m.name == METADATA_NAME for m in summary.metadata_indexes)


def detect_format(path: Path) -> str:
    """``dynarm``, ``ros1`` or ``ros2`` from the content of ``path``.

    Raises:
        BagReadError: missing, empty, unknown, truncated (MCAP) or misnamed input.
    """
    path = Path(path)
    if not path.exists():
        raise _fail(path, "file not found")
    if path.is_dir():
        if (path / "metadata.yaml").is_file():
            for storage in sorted(path.glob("*.mcap")):
                _mcap_complete(storage)
            return FORMAT_ROS2
        raise _fail(path, f"is a directory without metadata.yaml (allowed: {_ALLOWED_INPUTS})")
    try:
        with open(path, "rb") as f:
            head = f.read(16)
    except OSError as exc:
        raise _fail(path, f"cannot open: {exc.strerror}") from exc
    if not head:
        raise _fail(path, "is empty")
    if head.startswith(ROS1_MAGIC):
        if path.suffix != ".bag":
            raise _fail(
                path,
                "is a ROS 1 bag without the .bag suffix; rename it (an unfinished "
                "'.bag.active' recording also needs `rosbag reindex`)",
            )
        return FORMAT_ROS1
    if head.startswith(b"#ROSBAG"):
        raise _fail(path, f"has an unsupported ROS 1 bag version ({head[:12]!r}; allowed: V2.0)")
    if head.startswith(MCAP_MAGIC):
        _mcap_complete(path)
        if _is_dynarm_mcap(path):
            return FORMAT_DYNARM
        if path.suffix != ".mcap":
            raise _fail(path, "is an MCAP file without the .mcap suffix; rename it")
        return FORMAT_ROS2
    if head.startswith(SQLITE_MAGIC):
        if path.suffix != ".db3":
            raise _fail(path, "is a sqlite3 file without the .db3 suffix; rename it")
        return FORMAT_ROS2
    raise _fail(path, f"is not a bag or dynarm log (unknown content; allowed: {_ALLOWED_INPUTS})")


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


# -- assembly -----------------------------------------------------------------------------------


@dataclass
class _Column:
    """Raw samples of one column with the topic they came from."""

    topic: str
    series: Series


@dataclass
class Collected:
    """Raw columns of a run before alignment.

    Attributes:
        columns: quantity → label → contributions (first one wins when several topics give
            the same column).
        methods: quantity → resampling method.
        stamps: topic → message times [ns] (for the grid).
        uses: topic → :class:`TopicUse`.
        demuxed: topics with one element per message.
        skipped: what was left out so far.
    """

    columns: dict[str, dict[str, list[_Column]]] = field(default_factory=dict)
    methods: dict[str, str] = field(default_factory=dict)
    stamps: dict[str, np.ndarray] = field(default_factory=dict)
    uses: dict[str, TopicUse] = field(default_factory=dict)
    demuxed: set[str] = field(default_factory=set)
    skipped: list[Skipped] = field(default_factory=list)

    def add(self, quantity: str, label: str, topic: str, series: Series, method: str) -> None:
        """Add one raw column."""
        self.methods.setdefault(quantity, method)
        self.columns.setdefault(quantity, {}).setdefault(label, []).append(_Column(topic, series))


def _choose_grid(
    collected: Collected, grid_topic: str | None, rate_hz: float | None
) -> tuple[np.ndarray, str]:
    """Grid times [ns] and their description."""
    stamps = {t: np.unique(s) for t, s in collected.stamps.items() if s.size}
    if not stamps:
        raise MissingTopicsError("no messages on any mapped topic: nothing to align")
    ref = grid_topic if grid_topic in stamps and stamps[grid_topic].size >= 2 else None
    why = "the topic map's grid_topic"
    if ref is None:

        def rate(topic: str) -> float:
            s = stamps[topic]
            return (s.size - 1) / ((s[-1] - s[0]) / _NS) if s.size > 1 and s[-1] > s[0] else 0.0

        header = [
            t
            for t in stamps
            if collected.uses[t].time_source.startswith("header") and t not in collected.demuxed
        ]
        pool = header or [t for t in stamps if t not in collected.demuxed] or list(stamps)
        ref = max(pool, key=lambda t: (rate(t), stamps[t].size))
        why = "the fastest header-stamped topic" if header else "the fastest topic"
    s = stamps[ref]
    if rate_hz is not None:
        grid = uniform_grid(int(s[0]), int(s[-1]), rate_hz)
        return grid, f"uniform {rate_hz:g} Hz over the span of {ref} ({why})"
    mean = (s.size - 1) / ((s[-1] - s[0]) / _NS) if s.size > 1 and s[-1] > s[0] else 0.0
    return s, f"stamps of {ref} ({why}; {s.size} points, {mean:.1f} Hz mean)"


def assemble(
    collected: Collected,
    *,
    name: str,
    files: Sequence[str],
    source_format: str,
    topic_map: str,
    grid_topic: str | None,
    rate_hz: float | None,
    rename: dict[str, str] | None = None,
    unmapped: dict[str, str] | None = None,
) -> Dataset:
    """Resample collected raw columns onto one grid and build the :class:`Dataset`.

    Raises:
        MissingTopicsError: nothing was collected.
    """
    rename = rename or {}
    skipped = list(collected.skipped)
    if not collected.columns:
        raise MissingTopicsError(
            f"{', '.join(files)}: no quantity could be read with topic map {topic_map}"
        )
    grid, grid_text = _choose_grid(collected, grid_topic, rate_hz)
    t0 = int(grid[0])
    quantities: dict[str, Quantity] = {}
    raw: dict[str, Series] = {}
    for qname in QUANTITIES:
        per_label = collected.columns.get(qname)
        if not per_label:
            continue
        spec = QUANTITIES[qname]
        method = collected.methods[qname]
        labels: list[str] = []
        blocks: list[np.ndarray] = []
        topics: list[str] = []
        for label, contributions in per_label.items():
            final = rename.get(label, label) if spec.group in ("joints", "rotors") else label
            if final in labels:
                skipped.append(
                    Skipped(f"{qname}.{final}", "given twice (after rename); first one kept")
                )
                continue
            first = contributions[0]
            for other in contributions[1:]:
                if other.topic != first.topic:
                    skipped.append(
                        Skipped(
                            f"{qname}.{final} from {other.topic}",
                            f"also given by {first.topic}, which is used",
                        )
                    )
            labels.append(final)
            blocks.append(resample(first.series, grid, method))
            column = f"{qname}.{final}" if final else qname
            raw[column] = first.series
            if first.topic not in topics:
                topics.append(first.topic)
        quantities[qname] = Quantity(
            name=qname,
            group=spec.group,
            labels=tuple(labels),
            values=np.column_stack(blocks) if blocks else np.empty((grid.size, 0)),
            unit=spec.unit,
            method=method,
            topics=tuple(topics),
        )
    joint_names: list[str] = []
    rotor_names: list[str] = []
    for q in quantities.values():
        target = (
            joint_names if q.group == "joints" else rotor_names if q.group == "rotors" else None
        )
        if target is not None:
            target.extend(label for label in q.labels if label not in target)
    methods = sorted({q.method for q in quantities.values()})
    alignment = {m: describe_method(m) for m in methods}
    alignment["time"] = (
        "header.stamp of each message; the bag's receive time for headerless messages and zero "
        "stamps; t = 0 at the first grid point"
    )
    return Dataset(
        name=name,
        t=(grid - t0) / _NS,
        t0_ns=t0,
        quantities=quantities,
        raw=raw,
        joint_names=tuple(joint_names),
        rotor_names=tuple(rotor_names),
        files=tuple(files),
        source_format=source_format,
        topic_map=topic_map,
        topics=dict(collected.uses),
        unmapped_topics=dict(unmapped or {}),
        grid=grid_text,
        alignment=alignment,
        skipped=skipped,
        t_ns=grid,
    )


# -- bags ---------------------------------------------------------------------------------------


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
            plans[t.topic] = _TopicPlan(
                spec=t,
                msgtype=msgtype,
                fields=[_FieldPlan(p, f, _getter(p)) for p, f in t.fields.items()],
            )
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
        _finish_topic(collected, topic, plan, types.sources.get(plan.msgtype, ""))
    return collected, unmapped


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


# -- dynarm logs --------------------------------------------------------------------------------


def collect_log(log: LogData) -> Collected:
    """Raw columns of a dynarm log, with the quantities the authors' topics would carry.

    ``q_id``/``qd_id``/``qdd`` are the state and acceleration the ID used, ``tau_ff`` the ID
    torque, ``thrust_requested`` the thrust command before saturation (``thrust`` when the log
    has none) and ``thrust`` that command clamped to the rotor limits; ``q_meas``/``qd_meas``,
    ``tau_meas`` (applied torque) and the ground truth ``ee_pos_gt``/``ee_vel_gt`` come from the
    simulator channels.
    """
    meta = log.meta
    t_ns = np.round(np.asarray(log.t, dtype=np.float64) * _NS).astype(np.int64)
    collected = Collected()
    requested = log.thrust_cmd if log.thrust_cmd is not None else log.thrust
    sources: list[tuple[str, str, np.ndarray | None]] = [
        ("q_meas", "/dynarm/joint_states", log.q_meas),
        ("qd_meas", "/dynarm/joint_states", log.qd_meas),
        ("tau_meas", "/dynarm/joints_applied", log.tau_applied),
        ("q_des", "/dynarm/joints_target", log.q_des),
        ("qd_des", "/dynarm/joints_target", log.qd_des),
        ("tau_ff", "/dynarm/joints", log.tau),
        ("q_id", "/dynarm/joints", log.q),
        ("qd_id", "/dynarm/joints", log.qd),
        ("qdd", "/dynarm/joints_target", log.qdd),
        ("tau", "/dynarm/joints", log.tau),
        ("tau_by_thrust", "/dynarm/tau_by_thrust", log.tau_by_thrust),
        ("rnea", "/dynarm/rnea", log.rnea),
        ("thrust", "/dynarm/thrust_cmd", np.clip(requested, meta.thrust_min, meta.thrust_max)),
        ("thrust_requested", "/dynarm/thrust_cmd", requested),
        ("solve_time", "/dynarm/id/solve_time", log.solve_time.reshape(-1, 1)),
        ("ee_pos_target", "/dynarm/ee/pos_target", log.ee_pos_target),
        ("ee_vel_target", "/dynarm/ee/vel_target", log.ee_vel_target),
        ("ee_acc_target", "/dynarm/ee/acc_target", log.ee_acc_target),
        ("ee_pos_gt", "/dynarm/ee/pos", log.ee_pos),
        ("ee_vel_gt", "/dynarm/ee/vel", log.ee_vel),
    ]
    labels_of = {
        "joints": meta.joint_names,
        "rotors": meta.rotor_names,
        "xyz": ("x", "y", "z"),
        "scalar": ("",),
    }
    for qname, topic, values in sources:
        if values is None:
            collected.skipped.append(Skipped(qname, "the dynarm log has no such channel"))
            continue
        spec = QUANTITIES[qname]
        arr = np.asarray(values, dtype=np.float64).reshape(t_ns.size, -1)
        for j, label in enumerate(labels_of[spec.group]):
            collected.add(qname, label, topic, Series(t_ns, arr[:, j].copy()), spec.interp)
        collected.stamps[topic] = t_ns
        use = collected.uses.get(topic)
        quantities = (*use.quantities, qname) if use else (qname,)
        collected.uses[topic] = TopicUse(
            topic=topic,
            msgtype="dynarm log channel",
            count=int(t_ns.size),
            time_source="header",
            rate_hz=float(meta.rate_hz),
            quantities=quantities,
            type_source="dynarm",
        )
    return collected


def dataset_from_log(log: LogData, rate_hz: float | None = None) -> Dataset:
    """A :class:`Dataset` of a dynarm log (on its own steps unless ``rate_hz`` is given)."""
    name = Path(log.path).stem if log.path else log.meta.scenario_name
    ds = assemble(
        collect_log(log),
        name=name,
        files=[log.path] if log.path else [],
        source_format=FORMAT_DYNARM,
        topic_map="",
        grid_topic="/dynarm/joints",
        rate_hz=rate_hz,
    )
    ds.log = log if rate_hz is None else None
    ds.scenario_yaml = log.meta.scenario_yaml
    return ds


# -- public API ---------------------------------------------------------------------------------


def load_dataset(
    paths: Sequence[Path],
    topic_map: Path | None = None,
    msg_dirs: Sequence[Path] = (),
    rate_hz: float | None = None,
    *,
    namespace: str | None = None,
    skip_unknown_types: bool = False,
) -> Dataset:
    """Load one run from a dynarm log or from one or more bags of one ROS version.

    Args:
        paths: a dynarm ``.mcap`` log, or bag inputs (ROS 2 bag directories, bare ``.mcap`` /
            ``.db3`` files, ROS 1 ``.bag`` files); several bags are merged in time order.
        topic_map: topic-map YAML (default: the shipped ``jsk_dynarm`` map); unused for dynarm
            logs.
        msg_dirs: directories with ``.msg`` files for custom types the bag does not define.
        rate_hz: resample onto a uniform grid at this rate [Hz] instead of the reference
            topic's stamps.
        namespace: robot namespace replacing ``{ns}`` in the map (default: the map's own).
        skip_unknown_types: skip topics whose type cannot be resolved (listed in
            ``Dataset.skipped``) instead of raising.

    Returns:
        The :class:`Dataset`; ``skipped`` lists every mapped topic or field that is absent or
        unusable, with the reason.

    Raises:
        BagReadError: missing, unknown, truncated or corrupt input; mixed inputs.
        MissingTopicsError: the bag has none of the map's topics.
        UnknownMessageTypeError: a mapped topic's type has no definition anywhere.
        TopicMapError: a bad topic-map file.
    """
    paths = [Path(p) for p in paths]
    if not paths:
        raise BagReadError("no input given (allowed: " + _ALLOWED_INPUTS + ")")
    if rate_hz is not None and not (rate_hz > 0.0 and np.isfinite(rate_hz)):
        raise BagReadError(f"rate: must be a positive number of Hz, got {rate_hz!r}")
    formats = [detect_format(p) for p in paths]
    if FORMAT_DYNARM in formats:
        if len(paths) != 1:
            raise BagReadError(
                f"{', '.join(map(str, paths))}: a dynarm log is one whole run: pass it alone"
            )
        from dynarm_cli.log.mcap_reader import read_log

        return dataset_from_log(read_log(paths[0]), rate_hz)
    if len(set(formats)) > 1:
        raise BagReadError(
            f"{', '.join(map(str, paths))}: ROS 1 and ROS 2 bags cannot be one run; pass one kind"
        )
    ros_version = 1 if formats[0] == FORMAT_ROS1 else 2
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
        source_format=formats[0],
        topic_map=f"{tmap.name} ({tmap.source})",
        grid_topic=tmap.grid_topic,
        rate_hz=rate_hz,
        rename=dict(tmap.rename),
        unmapped=unmapped,
    )
