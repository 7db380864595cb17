"""Inputs and results of the whole-body flight ID (:mod:`dynarm_cli.control.flight_qp`).

Weights, limits and per-step acceleration targets of the QP over x = (q̈, τ, f), and its result.
Frames: q̈ in the model's coordinates (free-flyer: base block [v̇_B; ω̇_B] in the base frame),
end-effector accelerations and thrust vectors in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from dynarm_cli.model.floating import FlightModel

FloatArray = NDArray[np.float64]
ThrustModel = Literal["vector", "axis"]
ConeForm = Literal["cone", "polyhedral"]
TaskName = Literal["base", "ee", "joints"]
TASK_NAMES: tuple[TaskName, ...] = ("base", "ee", "joints")


@dataclass(frozen=True)
class FlightWeights:
    """Cost weights of the flight ID.

    Attributes:
        torque: W1 diagonal over the joints (n,) [1/(N·m)²] (paper eq. 3).
        thrust: W2 diagonal over the rotors (Nr,) [1/N²]; in the vector model it weighs ‖f_i‖².
        base: weight of ‖q̈_base − a_base‖² (6,) (ignored when the base task is hard or fixed).
        ee: weight of ‖J q̈ + J̇ q̇ − a_ee‖² (3,).
        joints: weight of ‖q̈_joints − a_joints‖² (n,).
        acceleration: regularisation of ‖q̈‖² (scalar) keeping P positive definite when the
            soft tasks leave accelerations free; it has no effect on accelerations that hard
            tasks fix.
    """

    torque: FloatArray
    thrust: FloatArray
    base: FloatArray
    ee: FloatArray
    joints: FloatArray
    acceleration: float = 1e-6

    @classmethod
    def uniform(
        cls,
        model: FlightModel,
        torque: float = 1.0,
        thrust: float = 0.1,
        base: float = 100.0,
        ee: float = 100.0,
        joints: float = 1.0,
        acceleration: float = 1e-6,
    ) -> FlightWeights:
        """Scalar weights broadcast to every joint, rotor and task axis."""
        n, nr = model.n_joints, model.nr
        return cls(
            torque=np.full(n, torque),
            thrust=np.full(nr, thrust),
            base=np.full(6, base),
            ee=np.full(3, ee),
            joints=np.full(n, joints),
            acceleration=acceleration,
        )


@dataclass(frozen=True)
class FlightLimits:
    """Joint-torque bounds (n,) [N·m] and per-rotor thrust bounds (Nr,) [N].

    In the vector model ``thrust_max`` bounds the magnitude ‖f_i‖ and ``thrust_min`` the component
    along the nominal axis, f_i·n_i ≥ λ_min (a convex inner bound of ‖f_i‖ ≥ λ_min).
    """

    tau_min: FloatArray
    tau_max: FloatArray
    thrust_min: FloatArray
    thrust_max: FloatArray

    @classmethod
    def of(cls, model: FlightModel, limit_set: Literal["peak", "rated"] = "peak") -> FlightLimits:
        """The robot file's limits."""
        lo, hi = model.robot.torque_limits(limit_set)
        return cls(
            tau_min=lo,
            tau_max=hi,
            thrust_min=model.robot.thrust_min.copy(),
            thrust_max=model.robot.thrust_max.copy(),
        )


@dataclass(frozen=True)
class FlightTargets:
    """Desired accelerations of one step (None: the task is off this step).

    Attributes:
        base: base acceleration [v̇_B; ω̇_B] (6,) [m/s², rad/s²] in the base frame.
        ee: end-effector point acceleration (3,) [m/s²] in the world frame.
        joints: joint accelerations (n,) [rad/s²].
    """

    base: FloatArray | None = None
    ee: FloatArray | None = None
    joints: FloatArray | None = None


@dataclass(slots=True)
class FlightIDResult:
    """One solved step of the flight ID; treat as read-only.

    Not ``frozen`` (as :class:`~dynarm_cli.control.id_result.IDResult`): a frozen dataclass's
    ``__init__`` sets each of these 14 fields through ``object.__setattr__``, ~3 µs more per step.

    Attributes:
        qdd: accelerations (nv,) in the model's coordinates.
        tau: joint torques (n,) [N·m].
        thrust: world-frame thrust vectors (Nr, 3) [N] (axis model: λ_i times the rotor axis).
        thrust_magnitude: ‖f_i‖ (Nr,) [N].
        status: "optimal"; "unconstrained" when no limit binds and the backend was skipped
            (``FlightID(skip_qp_when_inactive=True)``); or the backend's status when it is not
            a clean optimum.
        residual: max |M q̈ + h − Sᵀτ − B f| over all rows, base rows included [N, N·m].
        solver_residual: the same residual at the backend's own (q̈, τ, u), before the
            consistency step [N, N·m].
        qdd_correction: max change of q̈ by the consistency step (base rows solved exactly).
        active_limits: binding limits, e.g. ``tau.joint1_pitch:max``, ``thrust.thrust2:max``,
            ``gimbal.thrust1:range``.
        solve_time: wall time of :meth:`FlightID.solve` [s].
        objective: value of the cost at the returned point.
        solver: backend name; form: "cone" or "polyhedral"; thrust_model: "vector" or "axis".
    """

    qdd: FloatArray
    tau: FloatArray
    thrust: FloatArray
    thrust_magnitude: FloatArray
    status: str
    residual: float
    solver_residual: float
    qdd_correction: float
    active_limits: tuple[str, ...]
    solve_time: float
    objective: float
    solver: str
    form: ConeForm
    thrust_model: ThrustModel
