"""Write the robot-drawing channels of a dynarm log (:data:`~dynarm_cli.log.channels.SCENE_CHANNELS`).

Used by :class:`~dynarm_cli.log.mcap_writer.McapLogWriter` when it is given a
:class:`~dynarm_cli.log.scene.RobotScene`: ``/robot_description``, ``/tf_static`` and
``/dynarm/link_markers`` once at log time 0, then ``/tf`` and ``/dynarm/thrust_markers`` on the
steps due at ``tf_rate_hz``, encoded with the step's other messages (so a step is still written
whole or not at all).
"""

from __future__ import annotations

from mcap.writer import Writer as McapWriter

from dynarm_cli.log.channels import (
    LINK_MARKERS_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    SCENE_CHANNELS,
    SCENE_MESSAGE_TYPES,
    TF_STATIC_TOPIC,
    TF_TOPIC,
    THRUST_MARKERS_TOPIC,
)
from dynarm_cli.log.msgdefs import ros2_msgdef
from dynarm_cli.log.records import StepRecord
from dynarm_cli.log.scene import RobotScene
from dynarm_cli.log.scene_cdr import (
    TfMessageEncoder,
    ThrustArrowsEncoder,
    encode_link_markers,
    encode_string,
)


class SceneWriter:
    """Registers the scene channels on an open MCAP writer and encodes their messages.

    Args:
        writer: the started MCAP writer.
        scene: the robot.
        tf_rate_hz: rate of the per-step channels [Hz] (``0``: none).
    """

    def __init__(self, writer: McapWriter, scene: RobotScene, tf_rate_hz: float) -> None:
        schemas = {
            t: writer.register_schema(t, "ros2msg", ros2_msgdef(t).encode("utf-8"))
            for t in SCENE_MESSAGE_TYPES
        }
        self.ids = {
            c.topic: writer.register_channel(
                topic=c.topic, message_encoding="cdr", schema_id=schemas[c.msgtype]
            )
            for c in SCENE_CHANNELS
        }
        self.scene = scene
        self._tf = TfMessageEncoder(scene.moving_edges)
        self._arrows = ThrustArrowsEncoder(
            scene.rotor_frames, scene.rotor_poses, scene.thrust_scale
        )
        self._period_ns = round(1e9 / tf_rate_hz) if tf_rate_hz > 0.0 else 0
        self._anchor_ns = -1
        self._next_ns = -1
        once = {
            ROBOT_DESCRIPTION_TOPIC: encode_string(scene.urdf_xml),
            TF_STATIC_TOPIC: TfMessageEncoder(scene.static_edges).encode(
                0, scene.static_transforms
            ),
            LINK_MARKERS_TOPIC: encode_link_markers(0, scene.link_segments),
        }
        for topic, data in once.items():
            writer.add_message(self.ids[topic], 0, data, 0, 0)

    @staticmethod
    def prepare(scene: RobotScene) -> None:
        """Load what the writer needs (the message definitions) outside any critical section."""
        del scene
        for t in SCENE_MESSAGE_TYPES:
            ros2_msgdef(t)

    def due(self, t_ns: int) -> bool:
        """Whether the step at ``t_ns`` [ns] is drawn (the first one always, then one per
        ``1 / tf_rate_hz`` on a grid anchored at the first)."""
        if self._period_ns == 0:
            return False
        if self._anchor_ns < 0:
            self._anchor_ns = t_ns
        elif t_ns < self._next_ns:
            return False
        periods = (t_ns - self._anchor_ns) // self._period_ns + 1
        self._next_ns = self._anchor_ns + periods * self._period_ns
        return True

    def encode_step(self, t_ns: int, rec: StepRecord, out: list[tuple[int, bytes]]) -> None:
        """Append the ``/tf`` and thrust-marker messages of a due step to ``out``.

        The frames are those of the simulator's true joint state when the record has one (what
        the robot did), else of the state the inverse dynamics used; the arrows show the
        applied thrust when recorded, else the ID's ``λ``.
        """
        if not self.due(t_ns):
            return
        q = rec.q_true if rec.q_true is not None else rec.q
        thrust = rec.thrust_applied if rec.thrust_applied is not None else rec.thrust
        out.append((self.ids[TF_TOPIC], self._tf.encode(t_ns, self.scene.placements(q)[0])))
        out.append((self.ids[THRUST_MARKERS_TOPIC], self._arrows.encode(t_ns, thrust)))
