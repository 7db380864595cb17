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

Shape = Literal["joints", "rotors", "xyz", "scalar"]
Interp = Literal["linear", "hold"]

#: Element labels of the fixed shapes (joints and rotors are labelled by name).
XYZ: tuple[str, str, str] = ("x", "y", "z")
SCALAR: tuple[str] = ("",)


@dataclass(frozen=True)
class QuantitySpec:
    """One quantity of a recorded run.

    Attributes:
        group: the shape: ``joints`` (one column per joint), ``rotors`` (per rotor), ``xyz``
            (world x, y, z) or ``scalar`` (one column).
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


def _q(
    group: Shape,
    unit: str,
    interp: Interp,
    description: str,
    log_field: str | None = None,
    log_topic: str | None = None,
) -> QuantitySpec:
    return QuantitySpec(group, unit, interp, description, log_field, log_topic)


#: Every quantity of a recorded run, in the canonical (export) order.
QUANTITIES: dict[str, QuantitySpec] = {
    "q_meas": _q(
        "joints", "rad", "linear", "measured joint angle", "q_meas", "/dynarm/joint_states"
    ),
    "qd_meas": _q(
        "joints", "rad/s", "linear", "measured joint velocity", "qd_meas", "/dynarm/joint_states"
    ),
    "tau_meas": _q(
        "joints", "N·m", "linear", "measured joint effort", "tau_applied", "/dynarm/joints_applied"
    ),
    "q_des": _q(
        "joints", "rad", "hold", "joint position command", "q_des", "/dynarm/joints_target"
    ),
    "qd_des": _q(
        "joints", "rad/s", "hold", "joint velocity command", "qd_des", "/dynarm/joints_target"
    ),
    "tau_ff": _q(
        "joints", "N·m", "hold", "feed-forward joint torque command", "tau", "/dynarm/joints"
    ),
    "q_id": _q("joints", "rad", "hold", "joint angle the ID used", "q", "/dynarm/joints"),
    "qd_id": _q("joints", "rad/s", "hold", "joint velocity the ID used", "qd", "/dynarm/joints"),
    "qdd": _q(
        "joints", "rad/s²", "hold", "joint acceleration the ID used", "qdd", "/dynarm/joints_target"
    ),
    "tau": _q("joints", "N·m", "hold", "ID joint torque τ", "tau", "/dynarm/joints"),
    "tau_by_thrust": _q(
        "joints",
        "N·m",
        "hold",
        "moment of the thrust B(q)λ",
        "tau_by_thrust",
        "/dynarm/tau_by_thrust",
    ),
    "rnea": _q("joints", "N·m", "hold", "RNEA torque M q̈ + h", "rnea", "/dynarm/rnea"),
    "thrust": _q(
        "rotors",
        "N",
        "hold",
        "rotor thrust command after clamping",
        "thrust_cmd",
        "/dynarm/thrust_cmd",
    ),
    "thrust_requested": _q(
        "rotors", "N", "hold", "rotor thrust before clamping", "thrust_cmd", "/dynarm/thrust_cmd"
    ),
    "thrust_id": _q(
        "rotors", "N", "hold", "rotor thrust λ the ID computed", "thrust", "/dynarm/thrust"
    ),
    "tau_cmd": _q(
        "joints",
        "N·m",
        "hold",
        "joint torque command before saturation (feed-forward + PD)",
        "tau_cmd",
        "/dynarm/joints_cmd",
    ),
    "thrust_applied": _q(
        "rotors",
        "N",
        "hold",
        "rotor thrust the simulator applied",
        "thrust_applied",
        "/dynarm/thrust_applied",
    ),
    "solve_time": _q("scalar", "s", "hold", "ID solve time", "solve_time", "/dynarm/id/solve_time"),
    "ee_pos_target": _q(
        "xyz",
        "m",
        "linear",
        "end-effector target position",
        "ee_pos_target",
        "/dynarm/ee/pos_target",
    ),
    "ee_vel_target": _q(
        "xyz",
        "m/s",
        "linear",
        "end-effector target velocity",
        "ee_vel_target",
        "/dynarm/ee/vel_target",
    ),
    "ee_acc_target": _q(
        "xyz",
        "m/s²",
        "linear",
        "end-effector target acceleration",
        "ee_acc_target",
        "/dynarm/ee/acc_target",
    ),
    "ee_pos_gt": _q(
        "xyz", "m", "linear", "end-effector ground-truth position", "ee_pos", "/dynarm/ee/pos"
    ),
    "ee_vel_gt": _q(
        "xyz", "m/s", "linear", "end-effector ground-truth velocity", "ee_vel", "/dynarm/ee/vel"
    ),
    "is_transforming": _q("scalar", "bool", "hold", "the robot is deforming"),
}


def labels_of(
    spec: QuantitySpec, joints: tuple[str, ...], rotors: tuple[str, ...]
) -> tuple[str, ...]:
    """Element labels of a quantity for a robot with these joint and rotor names."""
    return {"joints": joints, "rotors": rotors, "xyz": XYZ, "scalar": SCALAR}[spec.group]


def _log_vector_fields() -> dict[str, Shape]:
    out: dict[str, Shape] = {}
    for spec in QUANTITIES.values():
        if spec.log_field is not None and spec.group != "scalar":
            out.setdefault(spec.log_field, spec.group)
    return out


#: Shape of every vector field of a dynarm log record (``StepRecord``), from the registry.
LOG_VECTOR_FIELDS: dict[str, Shape] = _log_vector_fields()
