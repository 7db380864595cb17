"""THE registry of the quantities of a recorded run: name, unit, shape, resampling, meaning.

Every source fills these quantities: a topic map names them for bag fields
(:mod:`dynarm_cli.ingest.topic_map`), the dynarm adapter reads each from the log field named by
:attr:`QuantitySpec.log_field` (:mod:`dynarm_cli.runs.sources.dynarm`); the dataset, the exports
(column order and units) and the analysis all look them up here. A new quantity is one entry of
:data:`QUANTITIES`.

Every vector field of dynarm's own log is the ``log_field`` of a quantity here, so the log's
field shapes (:data:`LOG_VECTOR_FIELDS`, used by :mod:`dynarm_cli.log.records`) come from this
registry too. This module imports nothing of dynarm, so every layer may use it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

Shape = Literal["joints", "rotors", "xyz", "scalar", "links"]
Interp = Literal["linear", "hold"]

#: Element labels of the fixed shapes (joints and rotors are labelled by name).
XYZ: tuple[str, str, str] = ("x", "y", "z")
SCALAR: tuple[str] = ("",)


@dataclass(frozen=True)
class QuantitySpec:
    """One quantity of a recorded run.

    Attributes:
        group: the shape: ``joints`` (one column per joint), ``rotors`` (per rotor), ``xyz``
            (world x, y, z), ``scalar`` (one column) or ``links`` (per TF frame and component,
            labels ``<frame>.<component>``, from the run's TF messages).
        unit: SI unit text.
        interp: default resampling: ``hold`` (zero-order hold) for commands, per-cycle controller
            outputs and booleans; ``linear`` for continuous measured or target signals.
        description: meaning.
        log_field: the dynarm log field (``StepRecord``) it is read from (``None``: bags only).
        log_topic: the dynarm log channel that field is written to (provenance).
    """

    group: Shape
    unit: str
    interp: Interp
    description: str
    log_field: str | None = None
    log_topic: str | None = None

    @property
    def shape(self) -> Shape:
        """The element group (alias of :attr:`group`)."""
        return self.group


_J: Shape = "joints"
_R: Shape = "rotors"
_X: Shape = "xyz"
_S: Shape = "scalar"
_L: Shape = "links"
_LIN: Interp = "linear"
_HOLD: Interp = "hold"

# name, shape, unit, resampling, dynarm log field, its channel under /dynarm/, meaning
_TABLE: tuple[tuple[str, Shape, str, Interp, str | None, str | None, str], ...] = (
    ("q_meas", _J, "rad", _LIN, "q_meas", "joint_states", "measured joint angle"),
    ("qd_meas", _J, "rad/s", _LIN, "qd_meas", "joint_states", "measured joint velocity"),
    ("q_true", _J, "rad", _LIN, "q_true", "joints_true", "true joint angle (simulator)"),
    ("qd_true", _J, "rad/s", _LIN, "qd_true", "joints_true", "true joint velocity (simulator)"),
    ("tau_meas", _J, "N·m", _LIN, "tau_applied", "joints_applied", "measured joint effort"),
    ("q_des", _J, "rad", _HOLD, "q_des", "joints_target", "joint position command"),
    ("qd_des", _J, "rad/s", _HOLD, "qd_des", "joints_target", "joint velocity command"),
    ("tau_ff", _J, "N·m", _HOLD, "tau", "joints", "feed-forward joint torque command"),
    ("q_id", _J, "rad", _HOLD, "q", "joints", "joint angle the ID used"),
    ("qd_id", _J, "rad/s", _HOLD, "qd", "joints", "joint velocity the ID used"),
    ("qdd", _J, "rad/s²", _HOLD, "qdd", "joints_target", "joint acceleration the ID used"),
    ("tau", _J, "N·m", _HOLD, "tau", "joints", "ID joint torque τ"),
    ("tau_by_thrust", _J, "N·m", _HOLD, "tau_by_thrust", "tau_by_thrust", "moment B(q)λ"),
    ("rnea", _J, "N·m", _HOLD, "rnea", "rnea", "RNEA torque M q̈ + h"),
    ("thrust", _R, "N", _HOLD, "thrust_cmd", "thrust_cmd", "thrust command after clamping"),
    ("thrust_requested", _R, "N", _HOLD, "thrust_cmd", "thrust_cmd", "thrust before clamping"),
    ("thrust_id", _R, "N", _HOLD, "thrust", "thrust", "rotor thrust λ the ID computed"),
    ("tau_cmd", _J, "N·m", _HOLD, "tau_cmd", "joints_cmd", "torque command before saturation"),
    ("thrust_applied", _R, "N", _HOLD, "thrust_applied", "thrust_applied", "applied thrust"),
    ("solve_time", _S, "s", _HOLD, "solve_time", "id/solve_time", "ID solve time"),
    ("ee_pos_target", _X, "m", _LIN, "ee_pos_target", "ee/pos_target", "ee target position"),
    ("ee_vel_target", _X, "m/s", _LIN, "ee_vel_target", "ee/vel_target", "ee target velocity"),
    ("ee_acc_target", _X, "m/s²", _LIN, "ee_acc_target", "ee/acc_target", "ee target acceleration"),
    ("ee_pos_gt", _X, "m", _LIN, "ee_pos", "ee/pos", "end-effector ground-truth position"),
    ("ee_vel_gt", _X, "m/s", _LIN, "ee_vel", "ee/vel", "end-effector ground-truth velocity"),
    ("ee_pos_meas", _X, "m", _LIN, "ee_pos_meas", "ee/pos_meas", "ee position of measured q"),
    ("ee_vel_meas", _X, "m/s", _LIN, "ee_vel_meas", "ee/vel_meas", "ee velocity of measured q"),
    ("is_transforming", _S, "bool", _HOLD, None, None, "the robot is deforming"),
    ("link_pos", _L, "m", _LIN, None, None, "link frame origins in the TF root frame (/tf)"),
    ("link_quat", _L, "1", _LIN, None, None, "link frame orientations (x, y, z, w) (/tf)"),
)

#: Every quantity of a recorded run, in the canonical (export) order.
QUANTITIES: dict[str, QuantitySpec] = {
    name: QuantitySpec(shape, unit, interp, meaning, field, f"/dynarm/{topic}" if topic else None)
    for name, shape, unit, interp, field, topic, meaning in _TABLE
}


def labels_of(
    spec: QuantitySpec, joints: tuple[str, ...], rotors: tuple[str, ...]
) -> tuple[str, ...]:
    """Element labels of a quantity for a robot with these joint and rotor names (``()`` for
    ``links``: those labels come from the run's TF frames)."""
    fixed: dict[str, tuple[str, ...]] = {
        "joints": joints,
        "rotors": rotors,
        "xyz": XYZ,
        "scalar": SCALAR,
    }
    return fixed.get(spec.group, ())


def _log_vector_fields() -> dict[str, Shape]:
    out: dict[str, Shape] = {}
    for spec in QUANTITIES.values():
        if spec.log_field is not None and spec.group != "scalar":
            out.setdefault(spec.log_field, spec.group)
    return out


#: Shape of every vector field of a dynarm log record (``StepRecord``), from the registry.
LOG_VECTOR_FIELDS: dict[str, Shape] = _log_vector_fields()
