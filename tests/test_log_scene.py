"""The robot-drawing channels of a dynarm log: /robot_description, /tf_static, /tf, markers.

Read back with the plain ``mcap`` reader and ``mcap_ros2``'s decoder (what Foxglove's data
loaders do), never with dynarm's own reader.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from dynarm_cli.cli.main import main
from dynarm_cli.errors import ScenarioError
from dynarm_cli.log import McapLogWriter, read_log
from dynarm_cli.log.channels import SCENE_CHANNELS
from dynarm_cli.log.records import LogMeta, StepRecord
from dynarm_cli.log.scene import RobotScene
from dynarm_cli.log.scene_cdr import (
    THRUST_ARROW_SIZE,
)
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.model.tf_tree import robot_scene
from dynarm_cli.model.urdf_tree import parse_urdf_tree
from dynarm_cli.scenario import load_scenario
from tests.conftest import ROOT

_NS = 1_000_000_000


def _meta(robot: RobotModel, kind: str = "plan", rate_hz: float = 1000.0) -> LogMeta:
    nq, nr = robot.nq, robot.nr
    return LogMeta(
        kind=kind,
        robot_name=robot.name,
        joint_names=robot.joint_names,
        skeleton_joints=robot.skeleton_joints,
        vectoring_joints=robot.vectoring_joints,
        rotor_names=robot.rotor_names,
        torque_min=-np.ones(nq),
        torque_max=np.ones(nq),
        torque_rated=np.ones(nq),
        torque_peak=np.ones(nq),
        velocity_max=np.ones(nq),
        thrust_min=np.zeros(nr),
        thrust_max=np.full(nr, 40.0),
        rate_hz=rate_hz,
        scenario_name="scene",
        scenario_yaml="name: scene\n",
        scenario_hash="sha256:0",
    )


def _records(robot: RobotModel, n: int, *, sim: bool, seed: int = 0) -> list[StepRecord]:
    rng = np.random.default_rng(seed)
    nq, nr = robot.nq, robot.nr
    out = []
    for k in range(n):
        q = rng.uniform(-1.0, 1.0, nq)
        sim_fields: dict[str, Any] = {}
        if sim:
            sim_fields = {
                "q_true": rng.uniform(-1.0, 1.0, nq),
                "qd_true": np.zeros(nq),
                "thrust_applied": rng.uniform(0.0, 30.0, nr),
            }
        out.append(
            StepRecord(
                t=k / 1000.0,
                q=q,
                qd=np.zeros(nq),
                qdd=np.zeros(nq),
                q_des=q,
                qd_des=np.zeros(nq),
                tau=np.zeros(nq),
                tau_by_thrust=np.zeros(nq),
                rnea=np.zeros(nq),
                thrust=rng.uniform(0.0, 30.0, nr),
                ee_pos=np.zeros(3),
                ee_vel=np.zeros(3),
                ee_pos_target=np.zeros(3),
                ee_vel_target=np.zeros(3),
                ee_acc_target=np.zeros(3),
                status="optimal",
                solve_time=1e-6,
                residual=0.0,
                active_limits=(),
                flagged=False,
                **sim_fields,
            )
        )
    return out


def _write(
    path: Path, robot: RobotModel, records: list[StepRecord], *, tf_rate_hz: float, kind: str
) -> RobotScene:
    scene = robot_scene(robot)
    with McapLogWriter(path, _meta(robot, kind), scene=scene, tf_rate_hz=tf_rate_hz) as log:
        for rec in records:
            log.write_step(rec)
    return scene


def _decoded(path: Path) -> dict[str, list[tuple[int, Any]]]:
    """topic → [(log time, decoded message)] of the scene channels, with mcap + mcap_ros2."""
    out: dict[str, list[tuple[int, Any]]] = {c.topic: [] for c in SCENE_CHANNELS}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None
        types = {c.topic: summary.schemas[c.schema_id].name for c in summary.channels.values()}
        for c in SCENE_CHANNELS:
            assert types[c.topic] == c.msgtype
            assert summary.schemas[
                next(ch.schema_id for ch in summary.channels.values() if ch.topic == c.topic)
            ].encoding == ("ros2msg")
        for _s, channel, message, decoded in reader.iter_decoded_messages(
            topics=list(out), log_time_order=True
        ):
            out[channel.topic].append((message.log_time, decoded))
    return out


def _xf(t: Any) -> np.ndarray:
    tr, rot = t.transform.translation, t.transform.rotation
    return np.array([tr.x, tr.y, tr.z, rot.x, rot.y, rot.z, rot.w])


def _compose(edges: dict[str, tuple[str, np.ndarray]]) -> dict[str, pin.SE3]:
    """World placement of every child frame: the edges composed from ``world``."""
    world: dict[str, pin.SE3] = {"world": pin.SE3.Identity()}

    def place(frame: str) -> pin.SE3:
        if frame not in world:
            parent, row = edges[frame]
            world[frame] = place(parent) * _se3(row)
        return world[frame]

    for frame in edges:
        place(frame)
    return world


def _se3(row: np.ndarray) -> pin.SE3:
    quat = pin.Quaternion(row[6], row[3], row[4], row[5])  # w, x, y, z
    return pin.SE3(quat.matrix(), row[:3].copy())


@pytest.fixture(scope="module", params=["dynarm3", "dynarm4x2"])
def plan_log(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> Any:
    robot = RobotModel.from_file(ROOT / "robots" / request.param / "robot.yaml")
    records = _records(robot, 40, sim=False)
    path = tmp_path_factory.mktemp("scene") / "plan.mcap"
    scene = _write(path, robot, records, tf_rate_hz=1000.0, kind="plan")
    return robot, records, scene, path, _decoded(path)


def test_tf_tree_is_the_urdf_tree(plan_log: Any) -> None:
    robot, _recs, _scene, _path, msgs = plan_log
    tree = parse_urdf_tree(robot.description.urdf_xml, "urdf")
    (_, static), *_ = msgs["/tf_static"]
    static_edges = {(t.header.frame_id, t.child_frame_id) for t in static.transforms}
    moving = {(t.header.frame_id, t.child_frame_id) for t in msgs["/tf"][0][1].transforms}
    assert static_edges == {("world", tree.root)} | {
        (j.parent, j.child) for j in tree.joints if j.type == "fixed"
    }
    assert moving == {(j.parent, j.child) for j in tree.joints if j.type != "fixed"}
    # every link is a frame, each the child of exactly one edge
    children = [c for _, c in static_edges | moving]
    assert sorted(children) == sorted(tree.links)
    assert len(msgs["/tf_static"]) == 1 and msgs["/tf_static"][0][0] == 0


def test_composed_transforms_are_pinocchios_frame_placements(plan_log: Any) -> None:
    robot, records, _scene, _path, msgs = plan_log
    model, data = robot.model, robot.model.createData()
    static = {
        t.child_frame_id: (t.header.frame_id, _xf(t)) for t in msgs["/tf_static"][0][1].transforms
    }
    assert len(msgs["/tf"]) == len(records)
    worst_pos = worst_rot = 0.0
    for (log_time, tf), rec in zip(msgs["/tf"], records, strict=True):
        assert log_time == round(rec.t * _NS)
        stamp = tf.transforms[0].header.stamp
        assert stamp.sec * _NS + stamp.nanosec == log_time
        edges = dict(static)
        edges.update({t.child_frame_id: (t.header.frame_id, _xf(t)) for t in tf.transforms})
        world = _compose(edges)

        pin.forwardKinematics(model, data, rec.q)
        pin.updateFramePlacements(model, data)
        for frame in edges:
            ours = world[frame]
            theirs = data.oMf[model.getFrameId(frame, pin.FrameType.BODY)]
            worst_pos = max(worst_pos, float(np.abs(ours.translation - theirs.translation).max()))
            worst_rot = max(worst_rot, float(np.abs(ours.rotation - theirs.rotation).max()))
    assert worst_pos < 1e-9  # [m]
    assert worst_rot < 1e-9


def test_robot_description_is_the_same_urdf(plan_log: Any) -> None:
    robot, _recs, scene, _path, msgs = plan_log
    assert len(msgs["/robot_description"]) == 1
    text = msgs["/robot_description"][0][1].data
    assert text == scene.urdf_xml
    ours, theirs = parse_urdf_tree(text, "log"), parse_urdf_tree(robot.urdf_xml, "model")
    assert ours.links == theirs.links and ours.joints == theirs.joints and ours.root == theirs.root
    model = pin.buildModelFromXML(text)
    assert list(model.names) == list(robot.model.names)
    assert np.allclose(
        [m.translation for m in model.jointPlacements],
        [m.translation for m in robot.model.jointPlacements],
    )


def test_thrust_markers_are_one_arrow_per_rotor_scaled_by_lambda(plan_log: Any) -> None:
    robot, records, scene, _path, msgs = plan_log
    assert len(msgs["/dynarm/thrust_markers"]) == len(records)
    model, data = robot.model, robot.model.createData()
    for (log_time, arr), rec in zip(msgs["/dynarm/thrust_markers"], records, strict=True):
        assert len(arr.markers) == robot.nr
        pin.forwardKinematics(model, data, rec.q)
        pin.updateFramePlacements(model, data)
        for i, (marker, rotor) in enumerate(zip(arr.markers, robot.rotors, strict=True)):
            assert (marker.ns, marker.id, marker.type, marker.frame_locked) == (
                "thrust",
                i,
                0,
                True,
            )
            assert marker.header.stamp.sec * _NS + marker.header.stamp.nanosec == log_time
            assert (marker.scale.x, marker.scale.y, marker.scale.z) == THRUST_ARROW_SIZE
            start, end = (np.array([p.x, p.y, p.z]) for p in marker.points)
            # the arrow, taken to the world frame, runs from the rotor along its +z by λ·scale
            link = data.oMf[model.getFrameId(marker.header.frame_id, pin.FrameType.BODY)]
            rotor_world = data.oMf[rotor.frame_id]
            np.testing.assert_allclose(link.act(start), rotor_world.translation, atol=1e-12)
            np.testing.assert_allclose(
                link.act(end) - link.act(start),
                rotor_world.rotation[:, 2] * rec.thrust[i] * scene.thrust_scale,
                atol=1e-12,
            )


def test_link_markers_join_the_frames(plan_log: Any) -> None:
    _robot, _recs, scene, _path, msgs = plan_log
    (log_time, arr), *rest = msgs["/dynarm/link_markers"]
    assert not rest and log_time == 0
    assert len(arr.markers) == len(scene.link_segments) > 0
    for marker, (frame, end) in zip(arr.markers, scene.link_segments, strict=True):
        assert marker.header.frame_id == frame and marker.type == 5
        assert [(p.x, p.y, p.z) for p in marker.points] == [(0.0, 0.0, 0.0), end]


def test_dynarms_reader_ignores_the_scene_channels(plan_log: Any) -> None:
    _robot, records, _scene, path, _msgs = plan_log
    log = read_log(path)
    assert log.n_steps == len(records)


def test_sim_frames_follow_the_true_state_and_arrows_the_applied_thrust(
    dynarm3: RobotModel, tmp_path: Path
) -> None:
    records = _records(dynarm3, 5, sim=True)
    scene = _write(tmp_path / "sim.mcap", dynarm3, records, tf_rate_hz=1000.0, kind="sim")
    msgs = _decoded(tmp_path / "sim.mcap")
    for (_, tf), rec in zip(msgs["/tf"], records, strict=True):
        assert rec.q_true is not None and not np.allclose(rec.q_true, rec.q)
        got = np.array([_xf(t) for t in tf.transforms])
        np.testing.assert_array_equal(got, scene.placements(rec.q_true)[0])
    for (_, arr), rec in zip(msgs["/dynarm/thrust_markers"], records, strict=True):
        assert rec.thrust_applied is not None
        lengths = [
            np.linalg.norm([m.points[1].x, m.points[1].y, m.points[1].z]) for m in arr.markers
        ]
        np.testing.assert_allclose(lengths, rec.thrust_applied * scene.thrust_scale, rtol=1e-12)


@pytest.mark.parametrize(
    ("tf_rate_hz", "rate_hz", "expected"),
    [
        (100.0, 1000.0, list(range(0, 50, 10))),
        (1000.0, 1000.0, list(range(50))),
        (5000.0, 1000.0, list(range(50))),
        (300.0, 1000.0, [0, 4, 7, 10, 14, 17, 20, 24, 27, 30, 34, 37, 40, 44, 47]),
        (0.0, 1000.0, []),
    ],
)
def test_tf_rate(
    dynarm3: RobotModel, tmp_path: Path, tf_rate_hz: float, rate_hz: float, expected: list[int]
) -> None:
    records = _records(dynarm3, 50, sim=False)
    _write(tmp_path / "p.mcap", dynarm3, records, tf_rate_hz=tf_rate_hz, kind="plan")
    msgs = _decoded(tmp_path / "p.mcap")
    times = [round(records[i].t * _NS) for i in expected]
    assert [t for t, _ in msgs["/tf"]] == times
    assert [t for t, _ in msgs["/dynarm/thrust_markers"]] == times
    assert len(msgs["/tf_static"]) == len(msgs["/robot_description"]) == 1


@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_bad_tf_rate_is_refused(dynarm3: RobotModel, tmp_path: Path, bad: float) -> None:
    with pytest.raises(ValueError, match="tf_rate_hz must be a finite number >= 0"):
        McapLogWriter(
            tmp_path / "x.mcap", _meta(dynarm3), scene=robot_scene(dynarm3), tf_rate_hz=bad
        )
    assert not list(tmp_path.iterdir())


def test_scenario_tf_rate_key(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    src = (ROOT / "scenarios" / "fig5_case_C.yaml").read_text()
    bad = tmp_path / "bad.yaml"
    bad.write_text(src + "log:\n  tf_rate_hz: -5\n")
    with pytest.raises(ScenarioError, match=r"log\.tf_rate_hz.*>= 0"):
        load_scenario(bad)
    assert main(["plan", str(bad), "-o", str(tmp_path / "out")]) != 0
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "log.tf_rate_hz" in err[0]
    good = tmp_path / "good.yaml"
    good.write_text(src + "log:\n  tf_rate_hz: 20\n")
    assert load_scenario(good).log.tf_rate_hz == 20.0
    assert load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml").log.tf_rate_hz == 100.0


def test_scene_rejects_inconsistent_arrays() -> None:
    def placements(q: np.ndarray) -> np.ndarray:
        return np.zeros((1, 0, 7))

    base: dict[str, Any] = {
        "urdf_xml": "",
        "root_frame": "world",
        "static_edges": (("world", "a"),),
        "static_transforms": np.zeros((1, 7)),
        "moving_edges": (),
        "moving_joints": (),
        "placements": placements,
        "rotor_frames": ("a",),
        "rotor_poses": np.zeros((1, 7)),
    }
    RobotScene(**base)
    for change, pattern in (
        ({"static_transforms": np.zeros((2, 7))}, "2 static transforms for 1 edges"),
        ({"rotor_poses": np.zeros((0, 7))}, "0 rotor poses for 1 rotors"),
        ({"moving_joints": ("j",)}, "one joint name per moving edge"),
        ({"thrust_scale": 0.0}, "thrust_scale must be > 0"),
    ):
        with pytest.raises(ValueError, match=pattern):
            RobotScene(**{**base, **change})


def test_plan_command_writes_the_scene(tmp_path: Path) -> None:
    """`dynarm plan` logs draw the robot at the scenario's default 100 Hz."""
    scenario = tmp_path / "s.yaml"
    text = (ROOT / "scenarios" / "fig5_case_C.yaml").read_text()
    scenario.write_text(text.replace("rate_hz: 1000", "rate_hz: 200"))
    assert main(["plan", str(scenario), "-o", str(tmp_path / "out")]) == 0
    msgs = _decoded(tmp_path / "out" / "plan.mcap")
    log = read_log(tmp_path / "out" / "plan.mcap")
    assert len(msgs["/tf"]) == len(range(0, log.n_steps, 2))
    assert all(len(m.markers) == 3 for _, m in msgs["/dynarm/thrust_markers"])


def test_a_rotor_frame_that_is_not_a_link_is_drawn_from_its_link(tmp_path: Path) -> None:
    """A rotor on a fixed joint's frame (not a URDF link): its arrow sits in the link that carries
    it, at the frame's pose there."""
    from tests.conftest import ONE_LINK_URDF, ONE_LINK_YAML

    (tmp_path / "onelink.urdf").write_text(ONE_LINK_URDF)
    (tmp_path / "robot.yaml").write_text(
        ONE_LINK_YAML.replace("frame: rotor,", "frame: rotor_mount,")
    )
    robot = RobotModel.from_file(tmp_path / "robot.yaml")
    assert robot.model.frames[robot.rotors[0].frame_id].type == pin.FrameType.FIXED_JOINT
    scene = robot_scene(robot)
    (frame,) = scene.rotor_frames
    assert frame in parse_urdf_tree(scene.urdf_xml, "x").links
    model, data = robot.model, robot.model.createData()
    q = np.array([0.7])
    pin.forwardKinematics(model, data, q)
    pin.updateFramePlacements(model, data)
    rotor_in_world = data.oMf[model.getFrameId(frame, pin.FrameType.BODY)] * _se3(
        scene.rotor_poses[0]
    )
    theirs = data.oMf[robot.rotors[0].frame_id]
    np.testing.assert_allclose(rotor_in_world.translation, theirs.translation, atol=1e-12)
    np.testing.assert_allclose(rotor_in_world.rotation, theirs.rotation, atol=1e-12)


def test_moving_edges_with_a_child_offset_match_se3_products() -> None:
    """T(q) = A · Rot(axis, q) · B for a child frame off its joint frame (B not the identity)."""
    from dynarm_cli.model.tf_tree import _MovingEdges, se3_row

    rng = np.random.default_rng(5)
    a = [pin.SE3.Random() for _ in range(3)]
    b = [pin.SE3.Random() for _ in range(3)]
    axes = rng.standard_normal((3, 3))
    axes /= np.linalg.norm(axes, axis=1, keepdims=True)
    edges = _MovingEdges(
        np.array([2, 0, 1]),
        np.array([se3_row(m) for m in a]),
        axes,
        np.array([se3_row(m) for m in b]),
    )
    assert not edges.b_identity
    q = rng.uniform(-3, 3, (4, 3))
    got = edges(q)
    for n in range(4):
        for e, j in enumerate((2, 0, 1)):
            want = a[e] * pin.SE3(pin.exp3(axes[e] * q[n, j]), np.zeros(3)) * b[e]
            np.testing.assert_allclose(_se3(got[n, e]).translation, want.translation, atol=1e-12)
            np.testing.assert_allclose(_se3(got[n, e]).rotation, want.rotation, atol=1e-12)
