"""Robot description file (``robots/<name>/robot.yaml``): rotor data and actuator limits.

The file names the URDF or xacro file (``urdf``, with ``xacro_args`` for a xacro file), the
end-effector frame, the skeleton joints, the joints locked out of the dynamics (``locked_joints``:
welded at angle 0, e.g. the propeller joints of an imported robot) and the rotors *in the order
written* (never sorted): each rotor's frame (thrust along its +z), thrust bounds [N], signed
counter-torque coefficient sigma [m] and its thrust-vectoring joints. Every joint carries both limit
sets (rated and peak torque [N·m]) and a velocity limit [rad/s]; the scenario selects the set.

Optional power-model keys (``dynarm tune``'s ``energy`` objective, docs/robots.md): a joint's
``motor_constant`` k_m [N·m/√W] (copper loss τ²/k_m² at the joint output), a rotor's
``diameter`` [m] and ``figure_of_merit`` (momentum-theory power λ^{3/2}/√(2ρA)/FoM), and the
robot's ``air_density`` ρ [kg/m³] (default 1.225: sea level, 15 °C).
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

from dynarm_cli.config import read_yaml, require_mapping, validate_model
from dynarm_cli.errors import RobotModelError

_NAME = r"^[A-Za-z_][A-Za-z0-9_]*$"


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _finite(v: float) -> float:
    if not math.isfinite(v):
        raise ValueError(f"must be finite, got {v}")
    return v


def _finite_or_none(v: float | None) -> float | None:
    return None if v is None else _finite(v)


class JointEntry(_Strict):
    """One actuated joint and its limits."""

    name: str = Field(pattern=_NAME)
    rated_torque: float = Field(gt=0)  # [N·m]
    peak_torque: float = Field(gt=0)  # [N·m]
    velocity: float = Field(gt=0)  # [rad/s]
    #: Motor constant k_m at the joint output [N·m/√W]: copper loss τ²/k_m² (power model only).
    motor_constant: float | None = Field(default=None, gt=0)

    _f = field_validator("rated_torque", "peak_torque", "velocity")(_finite)
    _fk = field_validator("motor_constant")(_finite_or_none)

    @model_validator(mode="after")
    def _rated_le_peak(self) -> JointEntry:
        if self.rated_torque > self.peak_torque:
            raise ValueError(
                f"rated_torque {self.rated_torque} > peak_torque {self.peak_torque} for {self.name}"
            )
        return self


class RotorEntry(_Strict):
    """One rotor: thrust along the +z axis of ``frame``, counter-torque sigma·λ about it."""

    name: str = Field(pattern=_NAME)
    frame: str
    thrust_min: float = Field(ge=0)  # [N]
    thrust_max: float = Field(gt=0)  # [N]
    sigma: float  # [m]
    vectoring_joints: tuple[JointEntry, ...] = ()
    #: Propeller diameter [m] (power model only): disk area A = π d² / 4.
    diameter: float | None = Field(default=None, gt=0)
    #: Figure of merit FoM in (0, 1] (power model only): P = λ^{3/2} / √(2ρA) / FoM.
    figure_of_merit: float | None = Field(default=None, gt=0, le=1)

    _f = field_validator("thrust_min", "thrust_max", "sigma")(_finite)
    _fp = field_validator("diameter", "figure_of_merit")(_finite_or_none)

    @model_validator(mode="after")
    def _min_le_max(self) -> RotorEntry:
        if self.thrust_min > self.thrust_max:
            raise ValueError(f"thrust_min {self.thrust_min} > thrust_max {self.thrust_max}")
        return self


class RobotSpec(_Strict):
    """Validated content of a robot description file."""

    name: str = Field(pattern=_NAME)
    urdf: str  # URDF or xacro file, relative to the robot file
    xacro_args: dict[str, str] = Field(default_factory=dict)  # xacro arguments of ``urdf``
    end_effector_frame: str
    skeleton_joints: tuple[JointEntry, ...] = Field(min_length=1)
    locked_joints: tuple[str, ...] = ()  # welded at angle 0: not degrees of freedom
    rotors: tuple[RotorEntry, ...] = Field(min_length=1)
    #: Root of the robot: welded to the world (the paper's arm) or a free-flyer (flight, issue #15).
    base: Literal["fixed", "floating"] = "fixed"
    #: Air density ρ [kg/m³] of the rotor power model (sea level, 15 °C).
    air_density: float = Field(default=1.225, gt=0)

    @field_validator("xacro_args", mode="before")
    @classmethod
    def _arg_strings(cls, v: object) -> object:
        """YAML scalars (``n_links: 3``, ``mirror: true``) as the strings xacro receives."""
        if not isinstance(v, dict):
            return v
        out: dict[object, object] = {}
        for key, value in v.items():
            if isinstance(value, bool):
                value = "true" if value else "false"
            elif isinstance(value, int | float):
                value = str(value)
            out[key] = value
        return out

    @field_validator("xacro_args")
    @classmethod
    def _arg_names(cls, v: dict[str, str]) -> dict[str, str]:
        bad = [k for k in v if not re.match(_NAME, k)]
        if bad:
            raise ValueError(f"xacro argument name {bad[0]!r} is not an identifier")
        return v

    @field_validator("locked_joints")
    @classmethod
    def _locked_names(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        bad = [n for n in v if not re.match(_NAME, n)]
        if bad:
            raise ValueError(f"joint name {bad[0]!r} is not an identifier")
        return v

    @model_validator(mode="after")
    def _unique(self) -> RobotSpec:
        names = [j.name for j in self.skeleton_joints]
        names += [j.name for r in self.rotors for j in r.vectoring_joints]
        names += list(self.locked_joints)
        dup = sorted({n for n in names if names.count(n) > 1})
        if dup:
            raise ValueError(f"joint listed more than once: {', '.join(dup)}")
        rotor_names = [r.name for r in self.rotors]
        dup = sorted({n for n in rotor_names if rotor_names.count(n) > 1})
        if dup:
            raise ValueError(f"rotor listed more than once: {', '.join(dup)}")
        return self


def load_robot_spec(path: Path) -> RobotSpec:
    """Read and validate a robot description file; any problem raises :class:`RobotModelError`.

    The file is read by :func:`dynarm_cli.config.read_yaml` (size bound, duplicate keys
    rejected, YAML 1.2 numbers; libyaml's parser where available, about 5x faster than PyYAML's
    own) and its errors translated by :func:`dynarm_cli.config.format_validation_error`.
    """
    doc = read_yaml(Path(path), kind="robot", error=RobotModelError)
    data = require_mapping(doc.data, doc.source, RobotSpec, error=RobotModelError)
    return validate_model(RobotSpec, data, doc.source, error=RobotModelError, label_key="name")
