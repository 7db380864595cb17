"""The CDR of the robot-drawing channels is byte-identical to ``mcap_ros2``'s generic encoder."""

from __future__ import annotations

import io
from typing import Any

import numpy as np
import pinocchio as pin
from mcap.reader import make_reader
from mcap_ros2.writer import Writer as Ros2Writer

from dynarm_cli.log.channels import SCENE_MESSAGE_TYPES
from dynarm_cli.log.mcap_writer import ros2_msgdef
from dynarm_cli.log.scene import RobotScene
from dynarm_cli.log.scene_cdr import (
    THRUST_ARROW_SIZE,
    TfMessageEncoder,
    ThrustArrowsEncoder,
    encode_link_markers,
    encode_string,
)
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.model.tf_tree import robot_scene

_NS = 1_000_000_000


def test_encoders_match_mcap_ros2(dynarm4x2: RobotModel) -> None:
    """The scene templates are byte-identical to mcap_ros2's generic encoder."""
    rng = np.random.default_rng(3)
    scene = robot_scene(dynarm4x2)
    t_ns = 7 * _NS + 123_456_789
    stamp = {"sec": 7, "nanosec": 123_456_789}
    ours: list[bytes] = []
    msgs: list[tuple[str, dict[str, Any]]] = []
    for text in ("", "<robot name='ü'/>", scene.urdf_xml):
        ours.append(encode_string(text))
        msgs.append(("std_msgs/msg/String", {"data": text}))
    for edges in (scene.moving_edges, scene.static_edges, (), (("a", "bc"), ("", "d"))):
        xf = rng.standard_normal((len(edges), 7))
        ours.append(TfMessageEncoder(edges).encode(t_ns, xf))
        msgs.append(
            (
                "tf2_msgs/msg/TFMessage",
                {
                    "transforms": [
                        {
                            "header": {"stamp": stamp, "frame_id": p},
                            "child_frame_id": c,
                            "transform": {
                                "translation": dict(zip("xyz", x[:3], strict=True)),
                                "rotation": dict(zip("xyzw", x[3:], strict=True)),
                            },
                        }
                        for (p, c), x in zip(edges, xf, strict=True)
                    ]
                },
            )
        )
    thrust = rng.uniform(0, 30, dynarm4x2.nr)
    arrows = ThrustArrowsEncoder(scene.rotor_frames, scene.rotor_poses, scene.thrust_scale)
    ours.append(arrows.encode(t_ns, thrust))
    msgs.append(
        (
            "visualization_msgs/msg/MarkerArray",
            {"markers": _arrow_markers(arrows, thrust, stamp, scene)},
        )
    )
    ours.append(encode_link_markers(t_ns, scene.link_segments))
    msgs.append(("visualization_msgs/msg/MarkerArray", {"markers": _link_markers(scene, stamp)}))
    ours.append(encode_link_markers(t_ns, ()))
    msgs.append(("visualization_msgs/msg/MarkerArray", {"markers": []}))
    buf = io.BytesIO()
    writer = Ros2Writer(buf)
    schemas = {t: writer.register_msgdef(t, ros2_msgdef(t)) for t in SCENE_MESSAGE_TYPES}
    for i, (msgtype, msg) in enumerate(msgs):
        writer.write_message(f"/m{i}", schemas[msgtype], msg, log_time=i)
    writer.finish()
    buf.seek(0)
    theirs = [m.data for _s, _c, m in make_reader(buf).iter_messages(log_time_order=True)]
    assert len(theirs) == len(ours)
    for i, (a, b) in enumerate(zip(ours, theirs, strict=True)):
        assert a == b, (i, msgs[i][0])


def _marker(
    frame: str,
    ns: str,
    i: int,
    kind: int,
    stamp: dict[str, int],
    scale: Any,
    color: Any,
    points: list[np.ndarray],
) -> dict[str, Any]:
    return {
        "header": {"stamp": stamp, "frame_id": frame},
        "ns": ns,
        "id": i,
        "type": kind,
        "action": 0,
        "pose": {
            "position": {"x": 0.0, "y": 0.0, "z": 0.0},
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
        },
        "scale": dict(zip("xyz", scale, strict=True)),
        "color": dict(zip("rgba", color, strict=True)),
        "lifetime": {"sec": 0, "nanosec": 0},
        "frame_locked": True,
        "points": [dict(zip("xyz", map(float, p), strict=True)) for p in points],
        "colors": [],
        "texture_resource": "",
        "texture": {
            "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": ""},
            "format": "",
            "data": b"",
        },
        "uv_coordinates": [],
        "text": "",
        "mesh_resource": "",
        "mesh_file": {"filename": "", "data": b""},
        "mesh_use_embedded_materials": False,
    }


def _arrow_markers(
    arrows: ThrustArrowsEncoder, thrust: np.ndarray, stamp: dict[str, int], scene: RobotScene
) -> list[dict[str, Any]]:
    from dynarm_cli.log.scene_cdr import THRUST_COLOR

    out = []
    for i, frame in enumerate(scene.rotor_frames):
        start = scene.rotor_poses[i, :3]
        axis = pin.Quaternion(scene.rotor_poses[i, 6], *scene.rotor_poses[i, 3:6]).matrix()[:, 2]
        end = start + axis * thrust[i] * scene.thrust_scale
        out.append(
            _marker(frame, "thrust", i, 0, stamp, THRUST_ARROW_SIZE, THRUST_COLOR, [start, end])
        )
    return out


def _link_markers(scene: RobotScene, stamp: dict[str, int]) -> list[dict[str, Any]]:
    from dynarm_cli.log.scene_cdr import LINK_COLOR, LINK_WIDTH

    return [
        _marker(
            frame,
            "links",
            i,
            5,
            stamp,
            (LINK_WIDTH, 0.0, 0.0),
            LINK_COLOR,
            [np.zeros(3), np.array(end)],
        )
        for i, (frame, end) in enumerate(scene.link_segments)
    ]
