"""A first flight closed loop: hover a floating robot in DART (issue #15, first slice).

:class:`~dynarm_cli.control.flight_controller.FlightController` at the measured DART state
(free-flyer coordinates, :class:`~dynarm_cli.sim.dart_flyer.DartFlyer`); one DART step per
control cycle; thrust applied along each rotor's actual axis. ``naive=True`` is the controller
that ignores gimbal lag — it applies the magnitudes of the desired thrust vectors along the
actual axes and the direction stage's torques — for comparison.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import NDArray

from dynarm_cli.control.flight_controller import FlightController, FlightControllerSettings
from dynarm_cli.control.flight_tasks import BaseTarget
from dynarm_cli.control.flight_types import FlightLimits, FlightWeights
from dynarm_cli.errors import SimulationDivergedError
from dynarm_cli.model.floating import FlightModel
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.sim.dart_flyer import DartFlyer

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class HoverOutcome:
    """Time series of a hover run (N steps).

    Attributes:
        t: control instants (N,) [s].
        base_pos_error: base position minus target, world frame (N, 3) [m].
        base_rot_error: attitude error angle ‖log(R_targetᵀ R)‖ (N,) [rad].
        thrust: applied λ along the actual axes (N, Nr) [N].
        thrust_vector_desired: the direction stage's f* (N, Nr, 3) [N], world frame.
        gimbal: measured gimbal angles (N, n_gimbal) [rad]; gimbal_command: commands (N, n_gimbal).
        tau: applied joint torques (N, n) [N·m].
        residual: max dynamics residual of the applied ID step (N,) [N, N·m].
    """

    t: FloatArray
    base_pos_error: FloatArray
    base_rot_error: FloatArray
    thrust: FloatArray
    thrust_vector_desired: FloatArray
    gimbal: FloatArray
    gimbal_command: FloatArray
    tau: FloatArray
    residual: FloatArray

    @property
    def max_position_drift(self) -> float:
        """Largest ‖base position error‖ [m]."""
        return float(np.linalg.norm(self.base_pos_error, axis=1).max())

    @property
    def max_attitude_error(self) -> float:
        """Largest attitude error [rad]."""
        return float(self.base_rot_error.max())


def simulate_hover(
    robot: RobotModel,
    posture: dict[str, float],
    duration: float,
    rate_hz: float = 1000.0,
    base_pos_world: FloatArray | None = None,
    gimbal_offset: float = 0.0,
    naive: bool = False,
    weights: FlightWeights | None = None,
    settings: FlightControllerSettings | None = None,
) -> HoverOutcome:
    """Hover ``robot`` in ``posture`` at ``base_pos_world`` for ``duration`` [s] in DART.

    The gimbals start at their hover command plus ``gimbal_offset`` [rad] on every gimbal joint
    (a lagging start). Raises :class:`SimulationDivergedError` when the base leaves its target by
    more than 1 m or the state is not finite.
    """
    fm = FlightModel(robot, "floating")
    sim = DartFlyer(robot, rate_hz)
    target_pos = np.array([0.0, 0.0, 1.5]) if base_pos_world is None else base_pos_world
    qj = robot.posture(posture)
    q = fm.configuration(qj, target_pos)
    target = BaseTarget.hold(target_pos, np.eye(3))
    ctrl = FlightController(
        fm,
        weights or FlightWeights.uniform(fm),
        FlightLimits.of(fm),
        qj,
        target,
        settings,
    )
    v = np.zeros(fm.nv)
    ctrl.step(q, v)  # the hover directions → gimbal commands at the start
    qj = qj.copy()
    qj[robot.vectoring_idx] = ctrl.gimbal_command + gimbal_offset
    ctrl.joint_reference[robot.vectoring_idx] = ctrl.gimbal_command
    q = fm.configuration(qj, target_pos)
    sim.set_state(q, v)
    n = round(duration * rate_hz) + 1
    ng, nr = len(robot.vectoring_idx), robot.nr
    rec = {
        "pos": np.empty((n, 3)),
        "rot": np.empty(n),
        "thrust": np.empty((n, nr)),
        "fdes": np.empty((n, nr, 3)),
        "gimbal": np.empty((n, ng)),
        "cmd": np.empty((n, ng)),
        "tau": np.empty((n, robot.nq)),
        "res": np.empty(n),
    }
    times = np.arange(n) / rate_hz
    for k, t in enumerate(times):
        q, v = sim.state()
        if not (np.all(np.isfinite(q)) and np.all(np.isfinite(v))):
            raise SimulationDivergedError(f"t={t:.4f} s: hover: non-finite state")
        pos, R = fm.base_pose(q)
        if np.linalg.norm(pos - target_pos) > 1.0:
            raise SimulationDivergedError(
                f"t={t:.4f} s: hover: the base left its target by "
                f"{np.linalg.norm(pos - target_pos):.3g} m (allowed: 1 m)"
            )
        cmd = ctrl.step(q, v, float(t))
        if naive:
            d = cmd.direction
            tau, thrust = d.tau, d.thrust_magnitude
        else:
            tau, thrust = cmd.tau, cmd.thrust
        rec["pos"][k] = pos - target_pos
        rec["rot"][k] = np.linalg.norm(pin.log3(target.rot_world.T @ R))
        rec["thrust"][k] = thrust
        rec["fdes"][k] = cmd.thrust_vector_desired
        rec["gimbal"][k] = fm.joints(q)[robot.vectoring_idx]
        rec["cmd"][k] = cmd.gimbal_command
        rec["tau"][k] = tau
        rec["res"][k] = cmd.applied.residual
        sim.apply(tau, thrust)
        sim.step()
    return HoverOutcome(
        t=times,
        base_pos_error=rec["pos"],
        base_rot_error=rec["rot"],
        thrust=rec["thrust"],
        thrust_vector_desired=rec["fdes"],
        gimbal=rec["gimbal"],
        gimbal_command=rec["cmd"],
        tau=rec["tau"],
        residual=rec["res"],
    )
