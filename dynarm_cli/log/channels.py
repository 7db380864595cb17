"""The channel table of a dynarm log: the one place that maps StepRecord fields to ROS 2 topics.

Writer, reader and docs all derive from :data:`CHANNELS`. Each row names a topic, its standard
ROS 2 message type, the frame written in ``header.frame_id``, which name list a
``sensor_msgs/msg/JointState`` carries (joints or rotors) and which message field holds which
:class:`~dynarm_cli.log.records.StepRecord` field.
"""

from __future__ import annotations

from dataclasses import dataclass

#: Version of the log layout (topics, types, metadata keys). Bump on incompatible changes.
FORMAT_VERSION = 1
#: Name of the MCAP metadata record with the run description.
METADATA_NAME = "dynarm"
#: Name of the MCAP attachment holding the scenario text.
SCENARIO_ATTACHMENT = "scenario.yaml"
#: Media type of the scenario attachment.
SCENARIO_MEDIA_TYPE = "application/yaml"
#: Metadata key holding the hex sha256 of the ``scenario.yaml`` attachment bytes.
SCENARIO_SHA256_KEY = "scenario_yaml_sha256"
#: Frame of every end-effector quantity.
WORLD_FRAME = "world"
#: ``name`` of the inverse-dynamics ``DiagnosticStatus`` messages.
ID_STATUS_NAME = "dynarm/id"
#: First ``KeyValue`` of every status message: ``flagged`` = ``"true"`` / ``"false"``.
FLAGGED_KEY = "flagged"
#: Statuses written with ``DiagnosticStatus.level`` 2 (ERROR).
ERROR_STATUSES: frozenset[str] = frozenset(
    {"error", "failed", "infeasible", "solver_error", "diverged", "not_solved"}
)

JOINT_STATE = "sensor_msgs/msg/JointState"
POINT_STAMPED = "geometry_msgs/msg/PointStamped"
VECTOR3_STAMPED = "geometry_msgs/msg/Vector3Stamped"
FLOAT64 = "std_msgs/msg/Float64"
DIAGNOSTIC_STATUS = "diagnostic_msgs/msg/DiagnosticStatus"
#: Every message type of the per-step channels (:data:`CHANNELS`).
MESSAGE_TYPES: tuple[str, ...] = (
    JOINT_STATE,
    POINT_STAMPED,
    VECTOR3_STAMPED,
    FLOAT64,
    DIAGNOSTIC_STATUS,
)

STRING = "std_msgs/msg/String"
TF_MESSAGE = "tf2_msgs/msg/TFMessage"
MARKER_ARRAY = "visualization_msgs/msg/MarkerArray"
#: Message types of the robot-drawing channels (:data:`SCENE_CHANNELS`).
SCENE_MESSAGE_TYPES: tuple[str, ...] = (STRING, TF_MESSAGE, MARKER_ARRAY)

#: Default rate of ``/tf`` and ``/dynarm/thrust_markers`` [Hz] (the scenario's
#: ``log.tf_rate_hz`` default is the same).
DEFAULT_TF_RATE_HZ = 100.0


@dataclass(frozen=True)
class SceneChannel:
    """One robot-drawing channel (written when the writer is given a robot scene).

    Attributes:
        topic: topic name.
        msgtype: ROS 2 message type.
        once: written once, at log time 0, before the first step (else at ``log.tf_rate_hz``).
        description: meaning, frames and units (used in docs).
    """

    topic: str
    msgtype: str
    once: bool
    description: str


ROBOT_DESCRIPTION_TOPIC = "/robot_description"
TF_STATIC_TOPIC = "/tf_static"
TF_TOPIC = "/tf"
THRUST_MARKERS_TOPIC = "/dynarm/thrust_markers"
LINK_MARKERS_TOPIC = "/dynarm/link_markers"

#: The channels that let Foxglove draw the robot with no set-up (docs/log-format.md).
SCENE_CHANNELS: tuple[SceneChannel, ...] = (
    SceneChannel(
        ROBOT_DESCRIPTION_TOPIC,
        STRING,
        True,
        "the URDF text of the run's kinematic tree (locked joints welded, geometry kept)",
    ),
    SceneChannel(
        TF_STATIC_TOPIC,
        TF_MESSAGE,
        True,
        "fixed transforms: world → root link (identity) and every fixed URDF joint [m]",
    ),
    SceneChannel(
        TF_TOPIC,
        TF_MESSAGE,
        False,
        "parent link → child link of every movable joint [m], from the logged q "
        "(simulator: the true joint state)",
    ),
    SceneChannel(
        THRUST_MARKERS_TOPIC,
        MARKER_ARRAY,
        False,
        "one ARROW per rotor (namespace thrust, id = rotor index) in the rotor's link frame, "
        "along its thrust axis, length λ · 0.01 m/N (simulator: the applied thrust)",
    ),
    SceneChannel(
        LINK_MARKERS_TOPIC,
        MARKER_ARRAY,
        True,
        "one LINE_LIST per URDF joint with an offset (namespace links), from the parent "
        "link's origin to the child's, frame-locked",
    ),
)


@dataclass(frozen=True)
class Channel:
    """One topic of the log.

    Attributes:
        topic: topic name.
        msgtype: ROS 2 message type (``pkg/msg/Name``).
        fields: ``(message field, StepRecord field)`` pairs. For ``JointState`` the message
            fields are ``position`` / ``velocity`` / ``effort``; for ``PointStamped`` ``point``,
            for ``Vector3Stamped`` ``vector``, for ``Float64`` ``data``; for ``DiagnosticStatus``
            ``message`` (status), ``values[0]`` (``flagged`` KeyValue) and ``values[1:]``
            (active limits, key = label before the last ``:``, value = side).
        names: ``"joints"`` or ``"rotors"``: the ``JointState.name`` list (``None`` otherwise).
        frame_id: ``header.frame_id`` written (``""`` for joint-space topics).
        optional: written only when the StepRecord fields are not ``None`` (simulator).
        description: one-line meaning with units (used in docs).
    """

    topic: str
    msgtype: str
    fields: tuple[tuple[str, str], ...]
    names: str | None = None
    frame_id: str = ""
    optional: bool = False
    description: str = ""

    @property
    def record_fields(self) -> tuple[str, ...]:
        """StepRecord fields this channel carries."""
        return tuple(rec for _, rec in self.fields)


def _effort(
    topic: str, record_field: str, names: str, description: str, *, optional: bool = False
) -> Channel:
    """A ``JointState`` channel carrying one StepRecord field in ``effort``."""
    return Channel(
        topic,
        JOINT_STATE,
        (("effort", record_field),),
        names=names,
        optional=optional,
        description=description,
    )


def _in_world(topic: str, msgtype: str, record_field: str, description: str) -> Channel:
    """A world-frame ``PointStamped`` (in ``point``) or ``Vector3Stamped`` (in ``vector``)."""
    member = "point" if msgtype == POINT_STAMPED else "vector"
    return Channel(
        topic, msgtype, ((member, record_field),), frame_id=WORLD_FRAME, description=description
    )


def _float64(topic: str, record_field: str, description: str) -> Channel:
    """A ``Float64`` channel carrying one scalar StepRecord field in ``data``."""
    return Channel(topic, FLOAT64, (("data", record_field),), description=description)


CHANNELS: tuple[Channel, ...] = (
    Channel(
        "/dynarm/joints",
        JOINT_STATE,
        (("position", "q"), ("velocity", "qd"), ("effort", "tau")),
        names="joints",
        description="state the ID used: q [rad], q̇ [rad/s]; ID joint torque τ [N·m]",
    ),
    Channel(
        "/dynarm/joints_target",
        JOINT_STATE,
        (("position", "q_des"), ("velocity", "qd_des"), ("effort", "qdd")),
        names="joints",
        description="joint targets q_des [rad], q̇_des [rad/s]; effort = q̈ the ID used [rad/s²]",
    ),
    _effort(
        "/dynarm/tau_by_thrust",
        "tau_by_thrust",
        "joints",
        "B(q)λ, moment of the thrust on each joint [N·m]",
    ),
    _effort(
        "/dynarm/rnea", "rnea", "joints", "M(q)q̈ + h(q, q̇), joint moment the motion needs [N·m]"
    ),
    _effort("/dynarm/thrust", "thrust", "rotors", "rotor thrust λ [N], names = rotors"),
    _in_world(
        "/dynarm/ee/pos",
        POINT_STAMPED,
        "ee_pos",
        "actual end-effector position [m] (simulator: of the true joint state)",
    ),
    _in_world(
        "/dynarm/ee/vel", VECTOR3_STAMPED, "ee_vel", "actual end-effector linear velocity [m/s]"
    ),
    _in_world(
        "/dynarm/ee/pos_target", POINT_STAMPED, "ee_pos_target", "end-effector target position [m]"
    ),
    _in_world(
        "/dynarm/ee/vel_target",
        VECTOR3_STAMPED,
        "ee_vel_target",
        "end-effector target linear velocity [m/s]",
    ),
    _in_world(
        "/dynarm/ee/acc_target",
        VECTOR3_STAMPED,
        "ee_acc_target",
        "end-effector target linear acceleration [m/s²]",
    ),
    _float64("/dynarm/id/solve_time", "solve_time", "wall time of the inverse-dynamics solve [s]"),
    _float64("/dynarm/id/residual", "residual", "equality residual ‖τ + Bλ − (Mq̈ + h)‖∞ [N·m]"),
    Channel(
        "/dynarm/id/status",
        DIAGNOSTIC_STATUS,
        (("message", "status"), ("values[0]", "flagged"), ("values[1:]", "active_limits")),
        description=(
            "ID status text; level 0 ok / 1 flagged least-violation / 2 error status; "
            "values: flagged=true|false, then one KeyValue per active limit"
        ),
    ),
    Channel(
        "/dynarm/joint_states",
        JOINT_STATE,
        (("position", "q_meas"), ("velocity", "qd_meas")),
        names="joints",
        optional=True,
        description="measured joint state [rad], [rad/s], sensor noise included (simulator)",
    ),
    Channel(
        "/dynarm/joints_true",
        JOINT_STATE,
        (("position", "q_true"), ("velocity", "qd_true")),
        names="joints",
        optional=True,
        description="the simulator's true joint state [rad], [rad/s] (simulator)",
    ),
    Channel(
        "/dynarm/ee/pos_meas",
        POINT_STAMPED,
        (("point", "ee_pos_meas"),),
        frame_id=WORLD_FRAME,
        optional=True,
        description="end-effector position of the measured joint state [m] (simulator)",
    ),
    Channel(
        "/dynarm/ee/vel_meas",
        VECTOR3_STAMPED,
        (("vector", "ee_vel_meas"),),
        frame_id=WORLD_FRAME,
        optional=True,
        description="end-effector velocity of the measured joint state [m/s] (simulator)",
    ),
    _effort(
        "/dynarm/joints_cmd",
        "tau_cmd",
        "joints",
        "joint torque command before saturation (feed-forward + PD) [N·m]",
        optional=True,
    ),
    _effort(
        "/dynarm/thrust_cmd",
        "thrust_cmd",
        "rotors",
        "thrust command before saturation and rotor lag [N]",
        optional=True,
    ),
    _effort(
        "/dynarm/joints_applied",
        "tau_applied",
        "joints",
        "joint torque the simulator applied [N·m]",
        optional=True,
    ),
    _effort(
        "/dynarm/thrust_applied",
        "thrust_applied",
        "rotors",
        "thrust the simulator applied [N] (simulator)",
        optional=True,
    ),
)

#: Channels by topic.
CHANNELS_BY_TOPIC: dict[str, Channel] = {c.topic: c for c in CHANNELS}
