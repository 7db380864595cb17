"""TF in robot bags and dynarm logs: /tf and /tf_static become the Dataset's link frames.

The bags are the synthetic authors'-format bags of ``tests/test_ingest.py`` with a
``robot_state_publisher``-like ``/tf`` at 100 Hz (the link transforms of the commanded joints)
and one latched ``/tf_static``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.cli.main import main
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.model.tf_tree import robot_scene
from dynarm_cli.model.urdf_tree import parse_urdf_tree
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.runs.load import load_dataset
from dynarm_cli.runs.sources.collect import Collected
from dynarm_cli.runs.sources.tf import TfEdges, add_link_frames, compose
from tests.test_ingest import NS, T0, q_des, spec_for, write_bag

TF_HZ = 100.0
N_TF = 101  # 0 ... 1 s


def _tf_q(robot: RobotModel, k: int) -> np.ndarray:
    t = k / TF_HZ
    return np.array([q_des(t, j) for j in range(robot.nq)])


def _add_tf(robot: RobotModel, ros_version: int, *, bad_parent: bool = False) -> Any:
    scene = robot_scene(robot)

    def extra(writer: Any, store: Any, serialize: Any) -> None:
        msgtype = "tf2_msgs/msg/TFMessage"
        if msgtype not in store.types:  # rosbags' Noetic store lacks tf2_msgs
            from rosbags.typesys import get_types_from_msg

            store.register(
                get_types_from_msg("geometry_msgs/TransformStamped[] transforms", msgtype)
            )
        types = store.types
        seq = [0]

        def stamped(t_ns: int, parent: str, child: str, row: np.ndarray) -> Any:
            stamp = types["builtin_interfaces/msg/Time"](sec=t_ns // NS, nanosec=t_ns % NS)
            if ros_version == 1:
                seq[0] += 1
                header = types["std_msgs/msg/Header"](seq=seq[0], stamp=stamp, frame_id=parent)
            else:
                header = types["std_msgs/msg/Header"](stamp=stamp, frame_id=parent)
            transform = types["geometry_msgs/msg/Transform"](
                translation=types["geometry_msgs/msg/Vector3"](x=row[0], y=row[1], z=row[2]),
                rotation=types["geometry_msgs/msg/Quaternion"](
                    x=row[3], y=row[4], z=row[5], w=row[6]
                ),
            )
            return types["geometry_msgs/msg/TransformStamped"](
                header=header, child_frame_id=child, transform=transform
            )

        def message(items: list[Any]) -> bytes:
            data: bytes = serialize(types[msgtype](transforms=items), msgtype)
            return data

        tf = writer.add_connection("/tf", msgtype, typestore=store)
        static = writer.add_connection("/tf_static", msgtype, typestore=store)
        writer.write(
            static,
            T0,
            message(
                [
                    stamped(T0, p, c, row)
                    for (p, c), row in zip(scene.static_edges, scene.static_transforms, strict=True)
                ]
            ),
        )
        for k in range(N_TF):
            t_ns = T0 + round(k / TF_HZ * NS)
            rows = scene.placements(_tf_q(robot, k))[0]
            items = [
                stamped(t_ns, p, c, row)
                for (p, c), row in zip(scene.moving_edges, rows, strict=True)
            ]
            if bad_parent:  # a second parent for link1: dropped with a reason
                items.append(stamped(t_ns, "elsewhere", "link1", rows[0]))
            writer.write(tf, t_ns, message(items))

    return extra


@pytest.fixture(scope="module")
def tf_bags(tmp_path_factory: pytest.TempPathFactory, dynarm3: RobotModel) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("tfbags")
    spec = spec_for(dynarm3)
    return {
        "ros1": write_bag(root / "run.bag", spec, 1, extra=_add_tf(dynarm3, 1)),
        "ros2": write_bag(root / "run_mcap", spec, 2, storage="mcap", extra=_add_tf(dynarm3, 2)),
    }


def _check_frames_are_fk(ds: Dataset, robot: RobotModel, times_s: list[float]) -> None:
    frames = ds.link_frames()
    assert frames is not None
    model, data = robot.model, robot.model.createData()
    links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
    assert sorted(frames.names) == sorted(links)
    tree = parse_urdf_tree(robot.urdf_xml, "urdf")
    expected = {j.child: j.parent for j in tree.joints} | {tree.root: "world"}
    assert dict(zip(frames.names, frames.parents, strict=True)) == expected
    rows = [int(np.argmin(np.abs(ds.t - t))) for t in times_s]
    for t, row in zip(times_s, rows, strict=True):
        assert abs(ds.t[row] - t) < 1e-9
        k = round(t * TF_HZ)
        pin.forwardKinematics(model, data, _tf_q(robot, k))
        pin.updateFramePlacements(model, data)
        for j, name in enumerate(frames.names):
            placement = data.oMf[model.getFrameId(name, pin.FrameType.BODY)]
            np.testing.assert_allclose(frames.position[row, j], placement.translation, atol=1e-9)
            quat = frames.orientation[row, j]
            rot = pin.Quaternion(quat[3], quat[0], quat[1], quat[2]).matrix()
            np.testing.assert_allclose(rot, placement.rotation, atol=1e-9)


@pytest.mark.parametrize("kind", ["ros1", "ros2"])
def test_bag_tf_becomes_link_frames(
    tf_bags: dict[str, Path], dynarm3: RobotModel, kind: str
) -> None:
    ds = load_dataset([tf_bags[kind]])
    # grid times that are TF stamps: the frames are Pinocchio's placements of the TF's q
    _check_frames_are_fk(ds, dynarm3, [0.0, 0.25, 0.5, 0.73, 1.0])
    assert ds.topics["/tf"].count == N_TF
    assert ds.topics["/tf"].quantities == ("link_pos", "link_quat")
    assert ds.topics["/tf_static"].count == 1
    assert "/tf" not in ds.unmapped_topics
    assert not any("/tf" in s.what for s in ds.skipped)
    # the grid is still the control topic's, not the TF's
    assert "debug/id_debug/torque" in ds.grid


def test_link_frames_reach_the_export(tf_bags: dict[str, Path], tmp_path: Path) -> None:
    out = tmp_path / "run.csv"
    assert main(["export", str(tf_bags["ros1"]), "--format", "csv", "-o", str(out)]) == 0
    header = out.read_text().splitlines()[0].split(",")
    assert "link_pos.ee.x" in header and "link_quat.thrust3.qw" in header


def test_analyze_reports_the_tf_topic(
    tf_bags: dict[str, Path], tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "an"
    code = main(
        ["analyze", str(tf_bags["ros1"]), "--robot", "dynarm3", "--no-report", "-o", str(out)]
    )
    assert code == 0, capsys.readouterr().err
    topics = json.loads((out / "summary.json").read_text())["analysis"]["source"]["topics"]
    assert topics["/tf"]["quantities"] == ["link_pos", "link_quat"]
    assert topics["/tf"]["count"] == N_TF and topics["/tf"]["rate_hz"] == pytest.approx(TF_HZ)


def test_a_frame_with_two_parents_is_skipped_with_the_reason(
    tmp_path: Path, dynarm3: RobotModel
) -> None:
    bag = write_bag(
        tmp_path / "two.bag", spec_for(dynarm3), 1, extra=_add_tf(dynarm3, 1, bad_parent=True)
    )
    ds = load_dataset([bag])
    reasons = {s.what: s.reason for s in ds.skipped}
    assert "two parents (module1_yaw, elsewhere)" in reasons["TF frame link1"]
    _check_frames_are_fk(ds, dynarm3, [0.5])


def test_tf_of_another_type_is_skipped(tmp_path: Path) -> None:
    tf = TfEdges()
    collected = Collected()
    add_link_frames(collected, tf)
    assert not collected.columns and not collected.skipped
    tf.add("world", "a", 0, (0, 0, 0, 0, 0, 0, 1), static=True)
    tf.topics["/tf_static"] = 1
    add_link_frames(collected, tf)
    assert [(s.what, s.reason) for s in collected.skipped] == [
        ("link frames", "no dynamic transform on the TF topics")
    ]


def test_compose_holds_each_edge_and_is_nan_before_its_first_transform() -> None:
    tf = TfEdges()
    quarter = (0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4))  # 90° about z
    tf.add("world", "base", 0, (1.0, 0.0, 0.0, *quarter), static=True)
    tf.add("base", "arm", 10, (0.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0), static=False)
    tf.add("arm", "tip", 20, (0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0), static=False)
    tf.add("base", "arm", 30, (0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 1.0), static=False)
    tf.add("island", "lost", 5, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0), static=False)
    frames = compose(tf)
    assert frames is not None and frames.root == "world"
    assert frames.names == ("base", "arm", "tip")
    np.testing.assert_array_equal(frames.t_ns, [10, 20, 30])
    arm, tip = frames.names.index("arm"), frames.names.index("tip")
    # base at x = 1 turned 90° about z: its +y is world -x
    np.testing.assert_allclose(
        frames.position[:, arm], [[-1, 0, 0], [-1, 0, 0], [-2, 0, 0]], atol=1e-12
    )
    assert np.isnan(frames.position[0, tip]).all()
    np.testing.assert_allclose(frames.position[1:, tip], [[-1, 0.5, 0], [-2, 0.5, 0]], atol=1e-12)
    collected = Collected()
    add_link_frames(collected, tf)
    assert ("TF frames lost", "not connected to the root frame world") in [
        (s.what, s.reason) for s in collected.skipped
    ]


def test_dynarm_log_tf_becomes_link_frames(tmp_path: Path, dynarm3: RobotModel) -> None:
    scenario = tmp_path / "s.yaml"
    text = (Path(__file__).resolve().parents[1] / "scenarios" / "fig5_case_C.yaml").read_text()
    scenario.write_text(text.replace("rate_hz: 1000", "rate_hz: 200"))
    assert main(["plan", str(scenario), "-o", str(tmp_path / "out")]) == 0
    ds = load_dataset([tmp_path / "out" / "plan.mcap"])
    frames = ds.link_frames()
    assert frames is not None and ds.log is not None
    model, data = dynarm3.model, dynarm3.model.createData()
    for row in (0, 40, 100):  # every other step is a TF step at 100 Hz
        pin.forwardKinematics(model, data, ds.log.q[row])
        pin.updateFramePlacements(model, data)
        j = frames.index("ee")
        np.testing.assert_allclose(
            frames.position[row, j], data.oMf[dynarm3.ee_frame_id].translation, atol=1e-9
        )
    assert ds.topics["/tf"].rate_hz == pytest.approx(100.0)
