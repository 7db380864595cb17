"""The physical power model of ``dynarm tune``: rotors by momentum theory, joints by motor constants.

Rotor ``i`` (ideal momentum theory for a hovering rotor, corrected by the figure of merit)::

    P_i = λ_i^{3/2} / (FoM_i · sqrt(2 ρ A_i)),   A_i = π d_i² / 4

Joint ``j`` with a motor constant k_m,j [N·m/√W] at the joint output (copper loss, optionally
plus the positive mechanical power)::

    P_j = τ_j² / k_m,j²  (+ max(τ_j q̇_j, 0))

The constants come from the robot file (``diameter``, ``figure_of_merit`` per rotor,
``motor_constant`` per joint, ``air_density``; docs/robots.md). Joints without a motor constant
(e.g. the thrust-vectoring servos) draw no modelled power.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from dynarm_cli.model.robot_spec import RobotSpec
from dynarm_cli.sweep.errors import TuneError


@dataclass(frozen=True)
class PowerModel:
    """Per-rotor and per-joint power coefficients of one robot.

    Attributes:
        rotor_names: the rotors, in the robot's order.
        rotor_coefficients: ``1 / (FoM sqrt(2 ρ A))`` per rotor [W/N^1.5].
        joint_names: the joints with a motor constant.
        joint_coefficients: ``1 / k_m²`` per joint [W/(N·m)²].
        mechanical: add the positive mechanical joint power ``max(τ q̇, 0)``.
        air_density: ρ [kg/m³].
    """

    rotor_names: tuple[str, ...]
    rotor_coefficients: tuple[float, ...]
    joint_names: tuple[str, ...]
    joint_coefficients: tuple[float, ...]
    mechanical: bool = False
    air_density: float = 1.225

    @classmethod
    def from_spec(cls, spec: RobotSpec, source: str, *, mechanical: bool = False) -> PowerModel:
        """The model of a robot file; a rotor without ``diameter`` or ``figure_of_merit``, or a
        robot without any joint ``motor_constant``, is a :class:`TuneError` naming the key."""
        rho = spec.air_density
        coefficients: list[float] = []
        for r in spec.rotors:
            for key in ("diameter", "figure_of_merit"):
                if getattr(r, key) is None:
                    raise TuneError(
                        f"{source}: rotors.{r.name}.{key}: missing, needed by the power model "
                        "(allowed: a number > 0; docs/robots.md, 'Power model')"
                    )
            assert r.diameter is not None and r.figure_of_merit is not None
            area = math.pi * r.diameter**2 / 4.0
            coefficients.append(1.0 / (r.figure_of_merit * math.sqrt(2.0 * rho * area)))
        joints = [*spec.skeleton_joints, *(j for r in spec.rotors for j in r.vectoring_joints)]
        powered = [j for j in joints if j.motor_constant is not None]
        if not powered:
            raise TuneError(
                f"{source}: skeleton_joints: no joint has a motor_constant, needed by the power "
                "model (allowed: motor_constant: number > 0 [N·m/√W]; docs/robots.md)"
            )
        return cls(
            rotor_names=tuple(r.name for r in spec.rotors),
            rotor_coefficients=tuple(coefficients),
            joint_names=tuple(j.name for j in powered),
            joint_coefficients=tuple(1.0 / float(j.motor_constant) ** 2 for j in powered),  # type: ignore[arg-type]
            mechanical=mechanical,
            air_density=rho,
        )

    def rotor_power(self, thrust: np.ndarray) -> np.ndarray:
        """Rotor power per step and rotor [W] from thrust ``(N, Nr)`` [N] (negative λ as 0)."""
        lam = np.clip(np.asarray(thrust, dtype=np.float64), 0.0, None)
        return np.asarray(np.asarray(self.rotor_coefficients) * lam**1.5, dtype=np.float64)

    def joint_power(self, tau: np.ndarray, qd: np.ndarray | None = None) -> np.ndarray:
        """Joint power per step and powered joint [W] from torque ``(N, J)`` [N·m] and, with
        ``mechanical``, velocity ``(N, J)`` [rad/s] (columns in :attr:`joint_names` order)."""
        tau = np.asarray(tau, dtype=np.float64)
        p = np.asarray(self.joint_coefficients) * tau**2
        if self.mechanical:
            if qd is None:
                raise TuneError("power model: mechanical joint power needs the joint velocity")
            p = p + np.clip(tau * np.asarray(qd, dtype=np.float64), 0.0, None)
        return np.asarray(p, dtype=np.float64)

    def to_dict(self) -> dict[str, object]:
        """JSON-ready constants."""
        return {
            "air_density": self.air_density,
            "mechanical": self.mechanical,
            "rotor_coefficients": dict(zip(self.rotor_names, self.rotor_coefficients, strict=True)),
            "joint_coefficients": dict(zip(self.joint_names, self.joint_coefficients, strict=True)),
        }
