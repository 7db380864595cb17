"""Bad inputs: truncated and corrupt bags, missing topics, unknown types, bad topic maps."""

from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from dynarm_cli.errors import DynarmError, LogFormatError
from dynarm_cli.ingest import (
    BagReadError,
    MissingTopicsError,
    TopicMapError,
    UnknownMessageTypeError,
    bag_info,
    load_topic_map,
)
from dynarm_cli.metrics.analysis import analyze
from dynarm_cli.metrics.id_check import IDCheck
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.runs.load import load_dataset
from tests.test_ingest import spec_for, write_bag

MYSTERY = "acme_msgs/msg/Mystery"
MYSTERY_MSG = "float64 value\nstring note\n"


@pytest.fixture(scope="module")
def ros1_bag(tmp_path_factory: pytest.TempPathFactory, dynarm3: RobotModel) -> Path:
    return write_bag(tmp_path_factory.mktemp("err") / "run.bag", spec_for(dynarm3), 1)


@pytest.fixture(scope="module")
def mcap_bag(tmp_path_factory: pytest.TempPathFactory, dynarm3: RobotModel) -> Path:
    return write_bag(
        tmp_path_factory.mktemp("err") / "run_mcap", spec_for(dynarm3), 2, storage="mcap"
    )


def _cut(src: Path, dst: Path) -> Path:
    shutil.copy(src, dst)
    with open(dst, "r+b") as f:
        f.truncate(os.path.getsize(dst) // 2)
    return dst


def _scribble(src: Path, dst: Path, where: float, n: int) -> Path:
    shutil.copy(src, dst)
    with open(dst, "r+b") as f:
        f.seek(int(os.path.getsize(dst) * where))
        f.write(b"\xff" * n)
    return dst


def test_truncated_ros1_bag(ros1_bag: Path, tmp_path: Path) -> None:
    cut = _cut(ros1_bag, tmp_path / "cut.bag")
    with pytest.raises(BagReadError, match=r"cut\.bag: cannot be read .*rosbag reindex"):
        load_dataset([cut])
    with pytest.raises(BagReadError, match="index looks damaged"):
        bag_info([cut])


def test_truncated_ros2_bags(mcap_bag: Path, tmp_path: Path, dynarm3: RobotModel) -> None:
    bare = next(mcap_bag.glob("*.mcap"))
    with pytest.raises(BagReadError, match=r"cut\.mcap: is truncated or was not closed"):
        load_dataset([_cut(bare, tmp_path / "cut.mcap")])
    short = tmp_path / "short.mcap"
    short.write_bytes(bare.read_bytes()[:12])
    with pytest.raises(BagReadError, match=r"short\.mcap: is truncated \(shorter than an MCAP"):
        load_dataset([short])
    bag_dir = tmp_path / "cut_dir"
    shutil.copytree(mcap_bag, bag_dir)
    _cut(bare, bag_dir / bare.name)
    with pytest.raises(BagReadError, match="truncated"):
        bag_info([bag_dir])
    sqlite_bag = write_bag(tmp_path / "sq", spec_for(dynarm3), 2)
    db = next(sqlite_bag.glob("*.db3"))
    _cut(db, db.with_suffix(".half"))
    os.replace(db.with_suffix(".half"), db)
    with pytest.raises(BagReadError, match="sqlite3 storage is truncated or corrupt"):
        load_dataset([sqlite_bag])


def test_corrupt_bytes(ros1_bag: Path, mcap_bag: Path, tmp_path: Path) -> None:
    bad = _scribble(ros1_bag, tmp_path / "bad.bag", 0.3, 64)
    # Depending on what the bytes hit: a record header or a message body.
    corrupt = r"is (corrupt: message \d+ of /dynarm/\S+ .* does not decode|truncated or corrupt: reading stopped after \d+ messages)"
    with pytest.raises(BagReadError, match=r"bad\.bag: " + corrupt):
        load_dataset([bad])
    bad = _scribble(ros1_bag, tmp_path / "bad2.bag", 0.7, 64)
    with pytest.raises(BagReadError, match=r"bad2\.bag: " + corrupt):
        load_dataset([bad])
    bare = _scribble(next(mcap_bag.glob("*.mcap")), tmp_path / "bad.mcap", 0.4, 256)
    with pytest.raises(BagReadError, match="corrupt"):
        load_dataset([bare])


@pytest.mark.parametrize(
    ("content", "name", "match"),
    [
        (b"", "empty.bag", "is empty"),
        (b"hello, this is not a bag at all", "x.bag", "unknown content; allowed: a dynarm"),
        (b"#ROSBAG V1.2\n", "old.bag", "unsupported ROS 1 bag version"),
        (b"#ROSBAG V2.0\nrest", "run.bag.active", "without the .bag suffix"),
    ],
)
def test_not_a_bag(tmp_path: Path, content: bytes, name: str, match: str) -> None:
    path = tmp_path / name
    path.write_bytes(content)
    with pytest.raises(BagReadError, match=match):
        load_dataset([path])


def test_missing_inputs_and_mixed_kinds(tmp_path: Path, ros1_bag: Path, mcap_bag: Path) -> None:
    with pytest.raises(BagReadError, match="file not found"):
        load_dataset([tmp_path / "nope.bag"])
    with pytest.raises(BagReadError, match=r"directory without metadata\.yaml"):
        load_dataset([tmp_path])
    with pytest.raises(BagReadError, match="ROS 1 and ROS 2 bags cannot be one run"):
        load_dataset([ros1_bag, mcap_bag])
    with pytest.raises(BagReadError, match="no input"):
        load_dataset([])
    with pytest.raises(BagReadError, match="rate"):
        load_dataset([ros1_bag], rate_hz=0.0)


def test_a_huge_resampling_rate_is_refused_before_allocating(ros1_bag: Path) -> None:
    # 1e12 Hz over the bag's span would be ~1e12 rows: refused with the largest rate allowed.
    with pytest.raises(BagReadError, match=r"rate: 1e\+12 Hz over the .* at most 10000000 allowed"):
        load_dataset([ros1_bag], rate_hz=1e12)


def test_bag_without_the_topics(tmp_path: Path, dynarm3: RobotModel) -> None:
    def other(writer: Any, store: Any, ser: Any) -> None:
        conn = writer.add_connection("/camera/info", "std_msgs/msg/String", typestore=store)
        writer.write(
            conn, 1, ser(store.types["std_msgs/msg/String"](data="x"), "std_msgs/msg/String")
        )

    path = write_bag(tmp_path / "none.bag", spec_for(dynarm3, topics=frozenset()), 1, extra=other)
    with pytest.raises(
        MissingTopicsError,
        match=r"none of the topics of topic map jsk_dynarm \(/dynarm/joint_states, .*\) is in the bag \(it has: /camera/info\)",
    ):
        load_dataset([path])
    # Another namespace: the message says which one.
    path = write_bag(
        tmp_path / "ns.bag",
        spec_for(dynarm3, namespace="/arm2", topics=frozenset({"joint_states"})),
        1,
    )
    with pytest.raises(MissingTopicsError, match="pass --namespace /arm2"):
        load_dataset([path])


def test_partial_analysis_lists_what_it_skipped(tmp_path: Path, dynarm3: RobotModel) -> None:
    spec = spec_for(dynarm3, topics=frozenset({"joint_states", "debug/target_ee_pos"}))
    ds = load_dataset([write_bag(tmp_path / "partial.bag", spec, 1)])
    assert "joint_states" in ds.grid  # the fastest header-stamped topic
    res = analyze(ds, dynarm3)
    skipped = {s.what: s.reason for s in res.analysis.skipped}
    assert skipped["topic /dynarm/debug/id_debug/torque"] == "not in the bag"
    assert skipped["topic /dynarm/rotor_wrench"] == "not in the bag"
    assert skipped["id_check"].startswith("needs the ID's targets")
    assert "solve_time_us" in skipped and "ee.vel_error" in skipped
    assert res.analysis.ee.pos_error.norm.max is not None  # FK of joint_states vs target
    assert res.analysis.id_check == IDCheck(skipped=skipped["id_check"])
    assert res.totals.steps == ds.n_steps
    # No robot model: no FK, limits or ID check, each said.
    bare = analyze(ds, None)
    reasons = {s.what for s in bare.analysis.skipped}
    assert {"forward kinematics", "torque limits", "id_check"} <= reasons


def test_type_mismatch_is_skipped(tmp_path: Path, dynarm3: RobotModel) -> None:
    def wrong(writer: Any, store: Any, ser: Any) -> None:
        conn = writer.add_connection(
            "/dynarm/is_transforming", "std_msgs/msg/String", typestore=store
        )
        writer.write(
            conn, 1, ser(store.types["std_msgs/msg/String"](data="yes"), "std_msgs/msg/String")
        )

    spec = spec_for(dynarm3, topics=frozenset({"joint_states"}))
    ds = load_dataset([write_bag(tmp_path / "wrong.bag", spec, 1, extra=wrong)])
    reasons = {s.what: s.reason for s in ds.skipped}
    assert (
        reasons["topic /dynarm/is_transforming"]
        == "has type std_msgs/msg/String, the topic map expects std_msgs/msg/Bool"
    )
    assert not ds.has("is_transforming")


def _mystery_bag(path: Path, robot: RobotModel) -> Path:
    from rosbags.typesys import get_types_from_msg

    def mystery(writer: Any, store: Any, ser: Any) -> None:
        store.register(get_types_from_msg(MYSTERY_MSG, MYSTERY))
        conn = writer.add_connection("/dynarm/mystery", MYSTERY, typestore=store)
        for k in range(5):
            msg = store.types[MYSTERY](value=0.5 * k, note="n")
            writer.write(conn, 1_700_000_000 * 10**9 + k * 10**8, ser(msg, MYSTERY))

    spec = spec_for(robot, topics=frozenset({"joint_states"}))
    return write_bag(path, spec, 2, strip_definitions=True, extra=mystery)


def _mystery_map(tmp_path: Path) -> Path:
    text = (
        "name: mystery\nnamespace: /dynarm\ntopics:\n"
        "  - topic: '{ns}/joint_states'\n    fields: {position: q_meas}\n"
        "  - topic: '{ns}/mystery'\n    type: acme_msgs/Mystery\n"
        "    fields: {value: solve_time}\n"
    )
    path = tmp_path / "map.yaml"
    path.write_text(text)
    return path


def test_unknown_message_type(tmp_path: Path, dynarm3: RobotModel) -> None:
    bag = _mystery_bag(tmp_path / "mystery", dynarm3)
    tmap = _mystery_map(tmp_path)
    with pytest.raises(
        UnknownMessageTypeError,
        match=r"no message definition for acme_msgs/msg/Mystery \(needed by topic /dynarm/mystery\).*--msg-dir DIR holding DIR/acme_msgs/msg/Mystery\.msg",
    ):
        load_dataset([bag], topic_map=tmap)
    # Partial: skip it and say so.
    ds = load_dataset([bag], topic_map=tmap, skip_unknown_types=True)
    assert {s.what for s in ds.skipped} == {"topic /dynarm/mystery"}
    assert ds.has("q_meas") and not ds.has("solve_time")
    # With the user's .msg directory it decodes.
    msg_dir = tmp_path / "msgs"
    (msg_dir / "acme_msgs" / "msg").mkdir(parents=True)
    (msg_dir / "acme_msgs" / "msg" / "Mystery.msg").write_text(MYSTERY_MSG)
    ds = load_dataset([bag], topic_map=tmap, msg_dirs=[msg_dir])
    assert ds.topics["/dynarm/mystery"].type_source.endswith("Mystery.msg")
    np.testing.assert_array_equal(ds.raw["solve_time"].values, [0.0, 0.5, 1.0, 1.5, 2.0])
    # A topic of unknown type that the map does not use is only listed.
    ds = load_dataset([bag])
    assert ds.unmapped_topics == {"/dynarm/mystery": MYSTERY}


@pytest.mark.parametrize(
    ("text", "match"),
    [
        (
            "name: x\ntopics:\n  - topic: a\n    fileds: {position: q_meas}\n",
            r"topics\[0\]\(a\)\.fileds: unknown key \(allowed: topic, type, time, names",
        ),
        (
            "name: x\ntopicz: []\n",
            r"topicz: unknown key \(allowed: version, name, description, namespace",
        ),
        (
            "name: x\ntopics:\n  - topic: a\n    fields: {position: q_mes}\n",
            r"fields\.position\.quantity: unknown quantity 'q_mes' \(allowed: q_meas, qd_meas",
        ),
        (
            "name: x\ntopics:\n  - topic: a\n    time: wall\n    fields: {p: q_meas}\n",
            r"topics\[0\]\(a\)\.time: invalid value 'wall' \(allowed: header, receive\)",
        ),
        (
            "name: x\ntopics:\n  - topic: a\n    fields: {p: {quantity: tau, interp: cubic}}\n",
            r"fields\.p\.interp: invalid value 'cubic' \(allowed: linear, hold\)",
        ),
        (
            "name: x\ntopics:\n  - topic: a\n    names: thrust\n    fields: {p: tau}\n",
            r"names: names pattern 'thrust' has no \{i\}",
        ),
        (
            "name: x\ntopics: [{topic: a, fields: {p: tau}}, {topic: a, fields: {p: tau}}]\n",
            r"topics\[1\]\(a\)\.topic: duplicate topic",
        ),
        ("name: [x\n", r"not valid YAML: while parsing a flow sequence: .*line 2, column 1"),
        ("name: x\nname: y\ntopics: []\n", r"not valid YAML: .*found duplicate key 'name', line 2"),
        ("- a\n- b\n", r"top level must be a mapping of keys to values, got a list of 2 item"),
        ("", r"file is empty \(allowed: a YAML mapping with keys version, name"),
        (
            "version: 2\nname: x\ntopics: [{topic: a, fields: {p: tau}}]\n",
            r"version: invalid value 2 \(allowed: 1\)",
        ),
    ],
)
def test_bad_topic_map(tmp_path: Path, text: str, match: str) -> None:
    path = tmp_path / "map.yaml"
    path.write_text(text)
    with pytest.raises(TopicMapError, match=match) as info:
        load_topic_map(path)
    assert str(info.value).startswith(f"{path}: ")
    assert "\n" not in str(info.value)
    assert isinstance(info.value, DynarmError)


def test_topic_map_file_errors_and_default_map(tmp_path: Path) -> None:
    with pytest.raises(TopicMapError, match="file not found"):
        load_topic_map(tmp_path / "missing.yaml")
    default = load_topic_map()
    assert default.name == "jsk_dynarm"
    assert default.grid_topic == "/dynarm/debug/id_debug/torque"
    assert default.topic("/dynarm/four_axes/command") is not None
    other = load_topic_map(namespace="/robot2/")
    assert other.topic("/robot2/rotor_wrench") is not None
    assert other.topic("/tf") is not None  # absolute names keep their own


def test_errors_are_log_format_errors() -> None:
    assert issubclass(BagReadError, LogFormatError)
    assert issubclass(UnknownMessageTypeError, LogFormatError)
    assert issubclass(MissingTopicsError, LogFormatError)


def test_docs_example_map_and_rename(tmp_path: Path, dynarm3: RobotModel) -> None:
    import re

    docs = (Path(__file__).resolve().parents[1] / "docs" / "robot-logs.md").read_text()
    example = re.search(r"```yaml\n(version: 1\nname: my_arm.*?)```", docs, re.S)
    assert example is not None
    path = tmp_path / "my_arm.yaml"
    path.write_text(example.group(1))
    tmap = load_topic_map(path)
    assert tmap.grid_topic == "/arm/controller/state"
    assert tmap.rename == {"shoulder": "joint1_pitch", "elbow": "joint2_pitch"}
    # rename: bag joint names → model names.
    path.write_text(
        "name: r\nrename: {joint1_yaw: base_yaw}\ntopics:\n"
        "  - {topic: /dynarm/joint_states, fields: {position: q_meas}}\n"
    )
    spec = spec_for(dynarm3, topics=frozenset({"joint_states"}))
    ds = load_dataset([write_bag(tmp_path / "r.bag", spec, 1)], topic_map=path)
    assert ds.joint_names[0] == "base_yaw"
    assert "joint1_yaw" not in ds.joint_names


def test_wrong_robot_is_reported(
    tmp_path: Path, dynarm3: RobotModel, dynarm4x2: RobotModel
) -> None:
    spec = spec_for(dynarm3, topics=frozenset({"joint_states", "debug/id_debug/torque"}))
    ds = load_dataset([write_bag(tmp_path / "r.bag", spec, 1)])
    res = analyze(ds, dynarm4x2, id_check=False)
    reasons = {s.what: s.reason for s in res.analysis.skipped}
    key = next(k for k in reasons if k.startswith("joints ") and "joint4_yaw" in k)
    assert "robot dynarm4x2 has them but the log does not" in reasons[key]
