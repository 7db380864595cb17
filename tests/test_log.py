"""Tests of the log format: writer, reader, rosbags/mcap compatibility, atomicity, errors, CSV."""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap.writer import Writer as RawMcapWriter
from mcap_ros2.decoder import DecoderFactory
from mcap_ros2.writer import Writer as Ros2Writer

from dynarm_cli.errors import DynarmError, LogFormatError
from dynarm_cli.log import (
    CHANNELS,
    FORMAT_VERSION,
    LogData,
    LogMeta,
    McapLogWriter,
    StepRecord,
    atomic_write,
    cdr,
    log_channels,
    read_log,
)
from dynarm_cli.log.channels import CHANNELS_BY_TOPIC, MESSAGE_TYPES
from dynarm_cli.log.mcap_writer import join_limit, ros2_msgdef, split_limit
from dynarm_cli.log.records import OPTIONAL_FIELDS, VECTOR_FIELDS
from dynarm_cli.runs.export import export_log as export_csv
from dynarm_cli.runs.export import log_columns as csv_columns

SIM_FIELDS = OPTIONAL_FIELDS
STATUSES = ("optimal", "unconstrained", "least_violation", "failed")


# -- helpers ------------------------------------------------------------------------------------


def make_meta(nq: int, nr: int, *, kind: str = "plan") -> LogMeta:
    """A meta with ``nq`` joints (half skeleton, half vectoring) and ``nr`` rotors."""
    joints = tuple(f"joint{i + 1}_{'yaw' if i % 2 == 0 else 'pitch'}" for i in range(nq))
    rotors = tuple(f"thrust{i + 1}" for i in range(nr))
    rng = np.random.default_rng(nq * 100 + nr)
    rated = rng.uniform(1.0, 20.0, nq)
    return LogMeta(
        kind=kind,
        robot_name=f"arm{nq}",
        joint_names=joints,
        skeleton_joints=joints[: nq // 2],
        vectoring_joints=joints[nq // 2 :],
        rotor_names=rotors,
        torque_min=-rated,
        torque_max=rated,
        torque_rated=rated,
        torque_peak=3.0 * rated,
        velocity_max=np.full(nq, 4.5),
        thrust_min=np.zeros(nr),
        thrust_max=np.where(np.arange(nr) == 0, np.inf, 38.0),
        rate_hz=1000.0,
        scenario_name="swing_up",
        scenario_yaml="name: swing_up\nduration: 1.0  # s\nrobot: ünïcode-ok\n",
        scenario_hash="sha256:0123abcd",
        versions={"dynarm": "0.1.0", "python": "3.11.7"},
        settings={"solver": "daqp", "case": "D", "torque_limits": "rated"},
    )


def make_records(
    meta: LogMeta, n: int, seed: int, *, sim: bool = False, tweak: bool = True
) -> list[StepRecord]:
    """``n`` steps of seeded random data at ``meta.rate_hz``."""
    rng = np.random.default_rng(seed)
    nq, nr = meta.nq, meta.nr
    sizes = {"joints": nq, "rotors": nr, "xyz": 3}
    labels = [f"tau.{j}:min" for j in meta.joint_names] + [
        f"thrust.{r}:max" for r in meta.rotor_names
    ]
    records = []
    for k in range(n):
        vec = {
            name: rng.standard_normal(sizes[cls]) * 10.0 ** rng.integers(-3, 3)
            for name, cls in VECTOR_FIELDS.items()
            if sim or name not in SIM_FIELDS
        }
        n_active = int(rng.integers(0, 4))
        active = tuple(str(x) for x in rng.choice(labels, size=n_active, replace=False))
        records.append(
            StepRecord(
                t=k / meta.rate_hz,
                status=STATUSES[int(rng.integers(0, len(STATUSES)))],
                solve_time=float(rng.uniform(1e-6, 1e-3)),
                residual=float(rng.uniform(0.0, 1e-9)),
                active_limits=active,
                flagged=bool(rng.integers(0, 2)),
                **vec,
            )
        )
    if tweak and n > 2:
        # Awkward values must survive too.
        records[1].tau[0] = -0.0
        records[1].thrust[-1] = 5e-324
        records[2].q[-1] = np.nextafter(1.0, 2.0)
        records[2].active_limits = ("weird:", ":odd", "no_colon", "a:b:c")
        records[2].status = "ünïcode status"
    return records


def write(path: Path, meta: LogMeta, records: list[StepRecord], **kw: Any) -> Path:
    """Write ``records`` to ``path``."""
    with McapLogWriter(path, meta, **kw) as log:
        for rec in records:
            log.write_step(rec)
    return path


def assert_log_equals(log: LogData, meta: LogMeta, records: list[StepRecord]) -> None:
    """Exact comparison of a read log with what was written."""
    n = len(records)
    assert log.n_steps == n
    assert log.t.dtype == np.float64
    assert np.array_equal(log.t, np.array([r.t for r in records]))
    for name in VECTOR_FIELDS:
        got = getattr(log, name)
        if getattr(records[0], name) is None:
            assert got is None, name
            continue
        want = np.array([getattr(r, name) for r in records])
        assert got.shape == want.shape, name
        assert got.dtype == np.float64, name
        assert np.array_equal(got, want), name
        # bit-exact, including the sign of zero
        assert got.tobytes() == want.tobytes(), name
    assert np.array_equal(log.solve_time, [r.solve_time for r in records])
    assert np.array_equal(log.residual, [r.residual for r in records])
    assert log.status == [r.status for r in records]
    assert log.active_limits == [r.active_limits for r in records]
    assert log.flagged.dtype == bool
    assert log.flagged.tolist() == [r.flagged for r in records]
    m = log.meta
    for name in (
        "kind",
        "robot_name",
        "joint_names",
        "skeleton_joints",
        "vectoring_joints",
        "rotor_names",
        "rate_hz",
        "scenario_name",
        "scenario_yaml",
        "scenario_hash",
        "versions",
        "settings",
    ):
        assert getattr(m, name) == getattr(meta, name), name
    for name in (
        "torque_min",
        "torque_max",
        "torque_rated",
        "torque_peak",
        "velocity_max",
        "thrust_min",
        "thrust_max",
    ):
        assert np.array_equal(getattr(m, name), getattr(meta, name)), name


def copy_log(
    src: Path,
    dst: Path,
    *,
    drop_topic: str | None = None,
    drop_last_of: str | None = None,
    metadata: Callable[[dict[str, str]], dict[str, str] | None] | None = None,
    attachments: bool = True,
) -> Path:
    """Re-write an MCAP file record by record, optionally damaging it in one controlled way."""
    with open(src, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        assert summary is not None
        messages = list(reader.iter_messages(log_time_order=True))
        meta_records = list(reader.iter_metadata())
        atts = list(reader.iter_attachments())
    last_index = {}
    for i, (_s, ch, _m) in enumerate(messages):
        last_index[ch.topic] = i
    with open(dst, "wb") as f:
        w = RawMcapWriter(f)
        w.start(profile="ros2", library="test")
        schema_ids = {
            sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in summary.schemas.items()
        }
        channel_ids = {}
        for cid, ch in summary.channels.items():
            if ch.topic == drop_topic:
                continue
            channel_ids[cid] = w.register_channel(
                ch.topic, ch.message_encoding, schema_ids[ch.schema_id]
            )
        for i, (_s, ch, msg) in enumerate(messages):
            if ch.topic == drop_topic or (ch.topic == drop_last_of and i == last_index[ch.topic]):
                continue
            w.add_message(
                channel_ids[ch.id], msg.log_time, msg.data, msg.publish_time, msg.sequence
            )
        if attachments:
            for a in atts:
                w.add_attachment(a.create_time, a.log_time, a.name, a.media_type, a.data)
        for rec in meta_records:
            data = dict(rec.metadata)
            if metadata is not None:
                new = metadata(data)
                if new is None:
                    continue
                data = new
            w.add_metadata(rec.name, data)
        w.finish()
    return dst


@pytest.fixture
def small_log(tmp_path: Path) -> tuple[Path, LogMeta, list[StepRecord]]:
    """A 12-joint / 3-rotor log of 50 steps."""
    meta = make_meta(12, 3)
    records = make_records(meta, 50, seed=1)
    return write(tmp_path / "run.mcap", meta, records), meta, records


# -- round trip ---------------------------------------------------------------------------------


@pytest.mark.parametrize(("nq", "nr"), [(12, 3), (16, 8)])
@pytest.mark.parametrize("sim", [False, True])
def test_round_trip_exact(tmp_path: Path, nq: int, nr: int, sim: bool) -> None:
    meta = make_meta(nq, nr, kind="sim" if sim else "plan")
    records = make_records(meta, 120, seed=nq + nr, sim=sim)
    path = write(tmp_path / "run.mcap", meta, records)
    log = read_log(path)
    assert_log_equals(log, meta, records)
    assert log.complete is True
    assert log.error == ""
    assert log.format_version == FORMAT_VERSION
    assert log.path == str(path)


def test_round_trip_partial_sim_channel(tmp_path: Path) -> None:
    """A simulator that writes only q_meas (no qd_meas) reads back qd_meas=None."""
    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 10, seed=3, sim=True)
    for r in records:
        r.qd_meas = None
        r.thrust_applied = None
    log = read_log(write(tmp_path / "run.mcap", meta, records))
    assert log.qd_meas is None
    assert log.thrust_applied is None
    assert log.q_meas is not None and log.tau_applied is not None
    assert_log_equals(log, meta, records)
    topics = {c.topic for c in log_channels(tmp_path / "run.mcap")}
    assert "/dynarm/joint_states" in topics
    assert "/dynarm/joints_applied" in topics
    assert "/dynarm/thrust_applied" not in topics


def test_empty_log_round_trips(tmp_path: Path) -> None:
    meta = make_meta(4, 2)
    log = read_log(write(tmp_path / "empty.mcap", meta, []))
    assert log.n_steps == 0
    assert log.q.shape == (0, 4)
    assert log.thrust.shape == (0, 2)
    assert log.status == []


def test_time_kept_to_a_nanosecond(tmp_path: Path) -> None:
    meta = make_meta(2, 1)
    records = make_records(meta, 5, seed=0, tweak=False)
    times = [0.0, 0.1 + 0.2, 1.23456789012345, 7.0000000004, 12.5]
    for r, t in zip(records, times, strict=True):
        r.t = t
    log = read_log(write(tmp_path / "t.mcap", meta, records))
    assert np.max(np.abs(log.t - np.array(times))) <= 0.5e-9
    assert log.t[0] == 0.0


# -- compatibility ------------------------------------------------------------------------------


def test_opens_with_plain_mcap_reader(small_log: tuple[Path, LogMeta, list[StepRecord]]) -> None:
    path, meta, records = small_log
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None
        assert {s.name for s in summary.schemas.values()} == set(MESSAGE_TYPES)
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        [md] = [m for m in reader.iter_metadata() if m.name == "dynarm"]
        assert md.metadata["format_version"] == str(FORMAT_VERSION)
        assert md.metadata["complete"] == "true"
        assert json.loads(md.metadata["rotor_names"]) == list(meta.rotor_names)
        assert json.loads(md.metadata["thrust_max"])[0] == "inf"
        [att] = list(reader.iter_attachments())
        assert att.name == "scenario.yaml"
        assert att.data.decode() == meta.scenario_yaml
        thrust = []
        joints = []
        status = []
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic == "/dynarm/thrust":
                assert decoded.name == list(meta.rotor_names)
                assert decoded.position == [] and decoded.velocity == []
                thrust.append(decoded.effort)
                assert (
                    message.log_time
                    == decoded.header.stamp.nanosec + decoded.header.stamp.sec * 10**9
                )
            elif channel.topic == "/dynarm/joints":
                joints.append((decoded.position, decoded.velocity, decoded.effort))
            elif channel.topic == "/dynarm/id/status":
                status.append(decoded)
            elif channel.topic == "/dynarm/ee/pos":
                assert decoded.header.frame_id == "world"
    assert thrust == [list(r.thrust) for r in records]
    assert joints == [(list(r.q), list(r.qd), list(r.tau)) for r in records]
    for rec, st in zip(records, status, strict=True):
        assert st.message == rec.status
        assert st.name == "dynarm/id"
        expected_level = 2 if rec.status == "failed" else (1 if rec.flagged else 0)
        assert st.level == expected_level
        assert (st.values[0].key, st.values[0].value) == (
            "flagged",
            "true" if rec.flagged else "false",
        )


def test_opens_with_rosbags_anyreader(small_log: tuple[Path, LogMeta, list[StepRecord]]) -> None:
    """rosbags reads a bare ``.mcap`` file (no ``metadata.yaml`` needed) with embedded msgdefs."""
    from rosbags.highlevel import AnyReader

    path, meta, records = small_log
    with AnyReader([path]) as reader:
        assert set(reader.topics) == {c.topic for c in CHANNELS if not c.optional}
        assert reader.message_count == len(records) * len(reader.topics)
        conns = {c.topic: c for c in reader.connections}
        assert conns["/dynarm/joints"].msgtype == "sensor_msgs/msg/JointState"
        efforts = []
        stamps = []
        for conn, timestamp, raw in reader.messages(connections=[conns["/dynarm/joints"]]):
            msg: Any = reader.deserialize(raw, conn.msgtype)
            assert list(msg.name) == list(meta.joint_names)
            efforts.append(msg.effort.copy())
            stamps.append(timestamp)
            assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == timestamp
        assert np.array_equal(np.array(efforts), np.array([r.tau for r in records]))
        assert stamps == [round(r.t * 1e9) for r in records]
        for conn, _ts, raw in reader.messages(connections=[conns["/dynarm/ee/vel_target"]]):
            vec: Any = reader.deserialize(raw, conn.msgtype)
            assert vec.header.frame_id == "world"
            assert [vec.vector.x, vec.vector.y, vec.vector.z] == list(records[0].ee_vel_target)
            break
        levels = [
            reader.deserialize(raw, conn.msgtype).level  # type: ignore[attr-defined]
            for conn, _ts, raw in reader.messages(connections=[conns["/dynarm/id/status"]])
        ]
        assert len(levels) == len(records)


def test_rosbags_needs_the_file_itself_with_mcap_suffix(
    small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path
) -> None:
    """What docs/log-format.md says about rosbags: a directory or another suffix does not open."""
    from rosbags.highlevel import AnyReader, AnyReaderError

    path, _, _ = small_log
    with pytest.raises(FileNotFoundError, match="metadata"):
        AnyReader([path.parent]).open()
    other = tmp_path / "run.log"
    other.write_bytes(path.read_bytes())
    with pytest.raises(AnyReaderError, match="Unrecognized storage format"):
        AnyReader([other]).open()


def test_encoders_match_mcap_ros2(tmp_path: Path) -> None:
    """Our precompiled CDR templates are byte-identical to mcap_ros2's generic encoder."""
    names = ["a", "joint_two", "j3", "rotor-4", ""]
    vals = [np.random.default_rng(i).standard_normal(len(names)) for i in range(3)]
    stamp = {"sec": 12, "nanosec": 345_678_901}
    t_ns = 12 * 10**9 + 345_678_901
    ours: list[bytes] = []
    msgs: list[tuple[str, dict[str, Any]]] = []
    for lengths in [(5, 5, 5), (0, 0, 5), (5, 5, 0), (0, 5, 0)]:
        arrays = [v for v, n in zip(vals, lengths, strict=True) if n]
        for frame in ("", "abc", "world"):
            enc = cdr.joint_state_encoder(names, lengths, frame)
            ours.append(enc(cdr.stamp_bytes(t_ns), [cdr.f64_bytes(a) for a in arrays]))
            msgs.append(
                (
                    "sensor_msgs/msg/JointState",
                    {
                        "header": {"stamp": stamp, "frame_id": frame},
                        "name": names,
                        "position": vals[0].tolist() if lengths[0] else [],
                        "velocity": vals[1].tolist() if lengths[1] else [],
                        "effort": vals[2].tolist() if lengths[2] else [],
                    },
                )
            )
    for msgtype, key in (
        ("geometry_msgs/msg/PointStamped", "point"),
        ("geometry_msgs/msg/Vector3Stamped", "vector"),
    ):
        for frame in ("world", "ab", ""):
            xyz = vals[0][:3]
            ours.append(cdr.xyz_stamped_encoder(frame)(cdr.stamp_bytes(t_ns), cdr.f64_bytes(xyz)))
            msgs.append(
                (
                    msgtype,
                    {
                        "header": {"stamp": stamp, "frame_id": frame},
                        key: {"x": xyz[0], "y": xyz[1], "z": xyz[2]},
                    },
                )
            )
    ours.append(cdr.encode_float64(-1.5e-300))
    msgs.append(("std_msgs/msg/Float64", {"data": -1.5e-300}))
    for values in ([], [("flagged", "true"), ("thrust.thrust2", "max")], [("k", "")]):
        for level, text in ((0, "optimal"), (2, "ünï"), (1, "")):
            ours.append(cdr.encode_diagnostic_status(level, "dynarm/id", text, "arm", values))
            msgs.append(
                (
                    "diagnostic_msgs/msg/DiagnosticStatus",
                    {
                        "level": level,
                        "name": "dynarm/id",
                        "message": text,
                        "hardware_id": "arm",
                        "values": [{"key": k, "value": v} for k, v in values],
                    },
                )
            )
    buf = io.BytesIO()
    writer = Ros2Writer(buf)
    schemas = {t: writer.register_msgdef(t, ros2_msgdef(t)) for t in MESSAGE_TYPES}
    for i, (msgtype, msg) in enumerate(msgs):
        writer.write_message(f"/m{i}", schemas[msgtype], msg, log_time=i)
    writer.finish()
    buf.seek(0)
    theirs = [m.data for _s, _c, m in make_reader(buf).iter_messages(log_time_order=True)]
    assert len(theirs) == len(ours)
    for i, (a, b) in enumerate(zip(ours, theirs, strict=True)):
        assert a == b, (i, msgs[i][0])


def test_limit_labels_split_losslessly() -> None:
    for label in ("thrust.thrust2:max", "tau.j:min", "a:b:c", "weird:", ":odd", "plain", ""):
        assert join_limit(*split_limit(label)) == label
    assert split_limit("thrust.thrust2:max") == ("thrust.thrust2", "max")


def test_channel_table_is_consistent() -> None:
    fields: set[str] = set()
    for channel in CHANNELS:
        assert channel.msgtype in MESSAGE_TYPES
        assert CHANNELS_BY_TOPIC[channel.topic] is channel
        fields.update(channel.record_fields)
        assert channel.optional == any(f in OPTIONAL_FIELDS for f in channel.record_fields)
    expected = set(VECTOR_FIELDS) | {"status", "solve_time", "residual", "active_limits", "flagged"}
    assert fields == expected
    assert len(CHANNELS_BY_TOPIC) == len(CHANNELS)


def test_write_a_full_sim_log(tmp_path: Path) -> None:
    """1001 steps × 16 channels (sim) all land (the write speed is in benchmarks/, not here)."""
    meta = make_meta(16, 8, kind="sim")
    records = make_records(meta, 1001, seed=5, sim=True, tweak=False)
    write(tmp_path / "speed.mcap", meta, records)
    assert sum(c.count for c in log_channels(tmp_path / "speed.mcap")) == 1001 * len(CHANNELS)


# -- atomicity ----------------------------------------------------------------------------------


def test_nothing_appears_before_close(tmp_path: Path) -> None:
    meta = make_meta(3, 1)
    records = make_records(meta, 3, seed=0, tweak=False)
    path = tmp_path / "out" / "run.mcap"
    log = McapLogWriter(path, meta)
    log.write_step(records[0])
    assert not path.exists()
    temps = list(path.parent.iterdir())
    assert len(temps) == 1 and temps[0].name.startswith(".run.mcap.")
    log.close()
    log.close()  # idempotent
    assert [p.name for p in path.parent.iterdir()] == ["run.mcap"]
    assert read_log(path).n_steps == 1
    with pytest.raises(ValueError, match="closed"):
        log.write_step(records[1])


def test_exception_leaves_no_file_and_no_temp(tmp_path: Path) -> None:
    meta = make_meta(3, 1)
    records = make_records(meta, 5, seed=0)
    path = tmp_path / "run.mcap"
    with pytest.raises(RuntimeError, match="diverged"), McapLogWriter(path, meta) as log:
        for rec in records:
            log.write_step(rec)
        raise RuntimeError("diverged")
    assert list(tmp_path.iterdir()) == []


def test_exception_keeps_previous_file_untouched(tmp_path: Path) -> None:
    meta = make_meta(3, 1)
    records = make_records(meta, 5, seed=0)
    path = write(tmp_path / "run.mcap", meta, records)
    before = path.read_bytes()
    with pytest.raises(RuntimeError), McapLogWriter(path, meta) as log:
        log.write_step(records[0])
        raise RuntimeError("boom")
    assert path.read_bytes() == before
    assert list(tmp_path.iterdir()) == [path]


def test_keep_partial_leaves_valid_incomplete_log(tmp_path: Path) -> None:
    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 8, seed=2, sim=True)
    path = tmp_path / "run.mcap"
    with pytest.raises(FloatingPointError), McapLogWriter(path, meta, keep_partial=True) as log:
        for k, rec in enumerate(records):
            if k == 5:
                raise FloatingPointError("simulation diverged at t=0.005 s")
            log.write_step(rec)
    assert [p.name for p in tmp_path.iterdir()] == ["run.partial.mcap"]
    assert log.kept == tmp_path / "run.partial.mcap"
    log_data = read_log(tmp_path / "run.partial.mcap")
    assert log_data.complete is False
    assert log_data.error == "FloatingPointError: simulation diverged at t=0.005 s"
    assert_log_equals(log_data, meta, records[:5])


def test_keep_partial_on_success_is_complete(tmp_path: Path) -> None:
    meta = make_meta(4, 2)
    records = make_records(meta, 3, seed=2)
    log = read_log(write(tmp_path / "run.mcap", meta, records, keep_partial=True))
    assert log.complete is True


def test_bad_record_rejected_before_anything_is_written(tmp_path: Path) -> None:
    meta = make_meta(4, 2, kind="sim")
    records = make_records(meta, 4, seed=2, sim=True)
    path = tmp_path / "run.mcap"
    with McapLogWriter(path, meta) as log:
        log.write_step(records[0])
        bad = make_records(meta, 2, seed=9)[1]
        bad.thrust = np.zeros(3)
        with pytest.raises(ValueError, match=r"thrust .*shape \(3,\), expected \(2,\)"):
            log.write_step(bad)
        records[1].q_meas = None
        with pytest.raises(ValueError, match="optional fields"):
            log.write_step(records[1])
        with pytest.raises(ValueError, match="does not advance"):
            log.write_step(records[0])
        records[2].t = float("nan")
        with pytest.raises(ValueError, match="finite"):
            log.write_step(records[2])
        log.write_step(records[3])
    # the rejected steps left nothing behind: the log is consistent
    assert read_log(path).n_steps == 2


def test_atomic_write_renames_or_removes(tmp_path: Path) -> None:
    target = tmp_path / "sub" / "file.txt"
    with atomic_write(target) as tmp:
        assert tmp.parent == target.parent and tmp.exists() and not target.exists()
        tmp.write_text("one")
    assert target.read_text() == "one"
    with pytest.raises(KeyError), atomic_write(target) as tmp:
        tmp.write_text("two")
        raise KeyError("x")
    assert target.read_text() == "one"
    assert [p.name for p in target.parent.iterdir()] == ["file.txt"]


# -- errors -------------------------------------------------------------------------------------


def test_missing_file(tmp_path: Path) -> None:
    path = tmp_path / "nope.mcap"
    with pytest.raises(LogFormatError, match=r"nope\.mcap: file not found"):
        read_log(path)
    with pytest.raises(LogFormatError, match="file not found"):
        log_channels(path)


def test_not_an_mcap_file(tmp_path: Path) -> None:
    path = tmp_path / "text.mcap"
    path.write_text("name: swing_up\n" * 10)
    with pytest.raises(LogFormatError, match=r"text\.mcap: is not an MCAP file"):
        read_log(path)
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    with pytest.raises(LogFormatError, match=r"empty\.mcap: is empty"):
        read_log(empty)


def test_truncated_file(small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path) -> None:
    path, _, _ = small_log
    data = path.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    with pytest.raises(LogFormatError, match=r"cut\.mcap: is truncated") as err:
        read_log(cut)
    assert "\n" not in str(err.value)
    assert isinstance(err.value, DynarmError)
    with pytest.raises(LogFormatError, match="truncated"):
        log_channels(cut)
    with pytest.raises(LogFormatError, match=r"cut\.mcap: is truncated or was not closed"):
        read_log(cut)
    short = tmp_path / "short.mcap"
    short.write_bytes(data[:12])  # the start magic and a few bytes
    with pytest.raises(
        LogFormatError,
        match=r"short\.mcap: is truncated \(shorter than an MCAP header and footer\)",
    ):
        read_log(short)


def test_corrupt_file(small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path) -> None:
    path, _, _ = small_log
    data = bytearray(path.read_bytes())
    mid = len(data) // 3
    data[mid : mid + 64] = bytes(64)
    bad = tmp_path / "bad.mcap"
    bad.write_bytes(bytes(data))
    with pytest.raises(LogFormatError, match=r"bad\.mcap: is corrupt") as err:
        read_log(bad)
    assert "\n" not in str(err.value)


def test_missing_channel(small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path) -> None:
    path, _, _ = small_log
    out = copy_log(path, tmp_path / "nothrust.mcap", drop_topic="/dynarm/thrust")
    with pytest.raises(
        LogFormatError, match=r"nothrust\.mcap: lacks required channel /dynarm/thrust"
    ):
        read_log(out)
    # the copy itself is faithful
    assert read_log(copy_log(path, tmp_path / "same.mcap")).n_steps == 50


def test_inconsistent_lengths(
    small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path
) -> None:
    path, _, _ = small_log
    out = copy_log(path, tmp_path / "short.mcap", drop_last_of="/dynarm/rnea")
    with pytest.raises(LogFormatError, match=r"inconsistent lengths: /dynarm/rnea has 49 messages"):
        read_log(out)


def test_no_dynarm_metadata(
    small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path
) -> None:
    path, _, _ = small_log
    out = copy_log(path, tmp_path / "nometa.mcap", metadata=lambda d: None)
    with pytest.raises(LogFormatError, match=r"nometa\.mcap: has no 'dynarm' metadata"):
        read_log(out)
    # but it still lists
    assert len(log_channels(out)) == len([c for c in CHANNELS if not c.optional])


def test_missing_metadata_key(
    small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path
) -> None:
    path, _, _ = small_log
    out = copy_log(
        path,
        tmp_path / "nokey.mcap",
        metadata=lambda d: {k: v for k, v in d.items() if k != "rotor_names"},
    )
    with pytest.raises(LogFormatError, match=r"lacks key 'rotor_names'"):
        read_log(out)


def test_names_disagree_with_metadata(
    small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path
) -> None:
    path, meta, _ = small_log
    renamed = [*meta.rotor_names[:-1], "other_rotor"]
    out = copy_log(
        path, tmp_path / "names.mcap", metadata=lambda d: {**d, "rotor_names": json.dumps(renamed)}
    )
    with pytest.raises(LogFormatError, match=r"channel /dynarm/thrust message 0 names .* differ"):
        read_log(out)


def test_newer_format_version_rejected(
    small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path
) -> None:
    path, _, _ = small_log
    out = copy_log(path, tmp_path / "v9.mcap", metadata=lambda d: {**d, "format_version": "99"})
    with pytest.raises(LogFormatError, match="format version 99"):
        read_log(out)


def test_missing_scenario_attachment(
    small_log: tuple[Path, LogMeta, list[StepRecord]], tmp_path: Path
) -> None:
    path, _, _ = small_log
    out = copy_log(path, tmp_path / "noatt.mcap", attachments=False)
    with pytest.raises(LogFormatError, match=r"no 'scenario\.yaml' attachment"):
        read_log(out)


def test_foreign_mcap_without_dynarm_metadata(tmp_path: Path) -> None:
    path = tmp_path / "foreign.mcap"
    with open(path, "wb") as f:
        w = Ros2Writer(f)
        schema = w.register_msgdef("std_msgs/msg/Float64", ros2_msgdef("std_msgs/msg/Float64"))
        w.write_message("/x", schema, {"data": 1.0}, log_time=0)
        w.finish()
    [info] = log_channels(path)
    assert (info.topic, info.msgtype, info.count) == ("/x", "std_msgs/msg/Float64", 1)
    with pytest.raises(LogFormatError, match="no 'dynarm' metadata"):
        read_log(path)


# -- CSV ----------------------------------------------------------------------------------------


def test_csv_columns_and_values(tmp_path: Path) -> None:
    meta = LogMeta(
        kind="plan",
        robot_name="tiny",
        joint_names=("j1", "j2"),
        skeleton_joints=("j1",),
        vectoring_joints=("j2",),
        rotor_names=("r1",),
        torque_min=np.array([-1.0, -1.0]),
        torque_max=np.array([1.0, 1.0]),
        torque_rated=np.array([1.0, 1.0]),
        torque_peak=np.array([2.0, 2.0]),
        velocity_max=np.array([3.0, 3.0]),
        thrust_min=np.array([0.0]),
        thrust_max=np.array([10.0]),
        rate_hz=1000.0,
        scenario_name="s",
        scenario_yaml="",
        scenario_hash="h",
    )
    records = make_records(meta, 7, seed=11)
    log = read_log(write(tmp_path / "tiny.mcap", meta, records))
    expected = [
        "t",
        *("q.j1", "q.j2", "qd.j1", "qd.j2", "qdd.j1", "qdd.j2"),
        *("tau.j1", "tau.j2", "tau_by_thrust.j1", "tau_by_thrust.j2", "thrust.r1"),
        *("ee_pos.x", "ee_pos.y", "ee_pos.z"),
        *("ee_pos_target.x", "ee_pos_target.y", "ee_pos_target.z"),
        *("ee_vel.x", "ee_vel.y", "ee_vel.z"),
        *("ee_vel_target.x", "ee_vel_target.y", "ee_vel_target.z"),
    ]
    assert csv_columns(log) == expected
    out = tmp_path / "csv" / "tiny.csv"
    export_csv(log, out)
    with open(out, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == expected
    assert len(rows) == 1 + len(records)
    for row, rec in zip(rows[1:], records, strict=True):
        values = [float(x) for x in row]
        want = [rec.t, *rec.q, *rec.qd, *rec.qdd, *rec.tau, *rec.tau_by_thrust, *rec.thrust]
        want += [*rec.ee_pos, *rec.ee_pos_target, *rec.ee_vel, *rec.ee_vel_target]
        assert values == want
        assert [math.copysign(1.0, v) for v in values] == [math.copysign(1.0, w) for w in want]
    assert [p.name for p in out.parent.iterdir()] == ["tiny.csv"]


def test_csv_sim_columns_come_last(tmp_path: Path) -> None:
    meta = make_meta(2, 1, kind="sim")
    records = make_records(meta, 3, seed=4, sim=True)
    log = read_log(write(tmp_path / "sim.mcap", meta, records))
    cols = csv_columns(log)
    j = meta.joint_names
    assert cols[-20:] == [
        f"q_meas.{j[0]}",
        f"q_meas.{j[1]}",
        f"qd_meas.{j[0]}",
        f"qd_meas.{j[1]}",
        f"q_true.{j[0]}",
        f"q_true.{j[1]}",
        f"qd_true.{j[0]}",
        f"qd_true.{j[1]}",
        *(f"ee_pos_meas.{a}" for a in "xyz"),
        *(f"ee_vel_meas.{a}" for a in "xyz"),
        f"tau_cmd.{j[0]}",
        f"tau_cmd.{j[1]}",
        "thrust_cmd.thrust1",
        f"tau_applied.{j[0]}",
        f"tau_applied.{j[1]}",
        "thrust_applied.thrust1",
    ]
    assert cols.index("ee_vel_target.z") == len(cols) - 21
    export_csv(log, tmp_path / "sim.csv")
    with open(tmp_path / "sim.csv", newline="") as f:
        rows = list(csv.reader(f))
    assert float(rows[2][-1]) == records[1].thrust_applied[0]  # type: ignore[index]
    assert float(rows[3][cols.index(f"q_meas.{j[1]}")]) == records[2].q_meas[1]  # type: ignore[index]
    assert float(rows[3][cols.index(f"q_true.{j[0]}")]) == records[2].q_true[0]  # type: ignore[index]
    assert float(rows[1][cols.index("ee_vel_meas.z")]) == records[0].ee_vel_meas[2]  # type: ignore[index]


def test_docs_cover_every_channel_and_metadata_key() -> None:
    from dynarm_cli.log.mcap_writer import meta_to_metadata

    text = (Path(__file__).resolve().parents[1] / "docs" / "log-format.md").read_text()
    for channel in CHANNELS:
        assert f"| `{channel.topic}` | `{channel.msgtype}` |" in text, channel.topic
    keys = meta_to_metadata(make_meta(2, 1), complete=True, error="", steps=0, optional=())
    for key in keys:
        assert f"`{key}`" in text, key
    assert (
        f"format version {FORMAT_VERSION}" in text.lower() or f"(version {FORMAT_VERSION})" in text
    )


def test_bulk_and_per_message_decoding_agree(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The numpy bulk decoder of fixed-layout channels equals rosbags' per-message decoding."""
    import dynarm_cli.log.mcap_decode as decode

    meta = make_meta(12, 3, kind="sim")
    records = make_records(meta, 20, seed=9, sim=True)
    path = write(tmp_path / "bulk.mcap", meta, records)
    bulk = read_log(path)
    monkeypatch.setattr(decode, "bulk_decode", lambda *args: False)
    slow = read_log(path)
    for name in (
        "t",
        "q",
        "qd",
        "tau",
        "thrust",
        "ee_pos",
        "solve_time",
        "residual",
        "q_meas",
        "thrust_applied",
    ):
        np.testing.assert_array_equal(getattr(bulk, name), getattr(slow, name), err_msg=name)
    assert bulk.status == slow.status and bulk.active_limits == slow.active_limits
