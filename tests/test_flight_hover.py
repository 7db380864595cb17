"""Flight controller with gimbal lag and the first DART hover loop (control/flight_controller.py,
pipeline/flight_hover.py)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from dynarm_cli.control.flight_controller import FlightController
from dynarm_cli.control.flight_tasks import BaseTarget
from dynarm_cli.control.flight_types import FlightLimits, FlightWeights
from dynarm_cli.errors import DynarmError
from dynarm_cli.model.floating import FlightModel
from dynarm_cli.model.robot import RobotModel
from dynarm_cli.pipeline.flight_hover import simulate_hover

HOVER_POSTURE = {"joint1_pitch": 0.2, "joint2_yaw": 2.0, "joint3_yaw": 2.0}


def test_applied_wrench_uses_the_actual_rotor_axes(dynarm3: RobotModel) -> None:
    """Gimbals 0.3 rad away from where the ideal thrust wants them: the applied thrust lies along
    the rotors' actual axes and satisfies the dynamics; the new commands point the rotors along
    the desired thrust vectors."""
    fm = FlightModel(dynarm3)
    qj = dynarm3.posture(HOVER_POSTURE)
    pos = np.array([0.0, 0.0, 1.5])
    ctrl = FlightController(
        fm,
        FlightWeights.uniform(fm),
        FlightLimits.of(fm),
        qj,
        BaseTarget.hold(pos, np.eye(3)),
    )
    qj_lag = qj.copy()
    qj_lag[dynarm3.vectoring_idx] += 0.3
    q = fm.configuration(qj_lag, pos)
    cmd = ctrl.step(q, np.zeros(fm.nv))
    terms = fm.compute(q, np.zeros(fm.nv))
    np.testing.assert_allclose(
        cmd.thrust_vector_applied, cmd.thrust[:, None] * terms.rotor_axis_world, atol=1e-12
    )
    assert cmd.applied.residual <= 1e-9
    assert np.all(cmd.thrust <= 38.0 + 1e-7) and np.all(cmd.thrust >= -1e-9)
    # the gimbal command turns every rotor's axis onto its desired thrust direction
    q_cmd = qj_lag.copy()
    q_cmd[dynarm3.vectoring_idx] = cmd.gimbal_command
    data = fm.model.createData()
    pin.framesForwardKinematics(fm.model, data, fm.configuration(q_cmd, pos))
    for i, rotor in enumerate(fm.rotors):
        want = cmd.thrust_vector_desired[i] / np.linalg.norm(cmd.thrust_vector_desired[i])
        np.testing.assert_allclose(data.oMf[rotor.frame_id].rotation[:, 2], want, atol=1e-9)
    # and the commands differ from where the gimbals are: they are being steered
    assert np.abs(cmd.gimbal_command - qj_lag[dynarm3.vectoring_idx]).max() > 0.1


def test_controller_needs_a_floating_model(dynarm3: RobotModel) -> None:
    fm = FlightModel(dynarm3, "fixed")
    with pytest.raises(ValueError, match="needs a floating-base model"):
        FlightController(
            fm,
            FlightWeights.uniform(fm),
            FlightLimits.of(fm),
            np.zeros(12),
            BaseTarget.hold(np.zeros(3), np.eye(3)),
        )


def test_dart_hover_holds_the_base(dynarm3: RobotModel) -> None:
    """dynarm3 (7.46 kg on 3 × 38 N, thrust-to-weight 1.55) hovers 0.3 s in DART."""
    out = simulate_hover(dynarm3, HOVER_POSTURE, 0.3)
    assert out.max_position_drift <= 1e-3
    assert np.degrees(out.max_attitude_error) <= 0.05
    assert out.residual.max() <= 1e-9
    assert out.thrust.max() <= 38.0 + 1e-7
    assert out.thrust.sum(axis=1).mean() >= 0.95 * 7.46 * 9.81


def test_dart_hover_handles_gimbal_lag_the_naive_controller_does_not(dynarm3: RobotModel) -> None:
    """Gimbals start 0.2 rad off: with the actual axes used for the wrench the base stays within
    3 cm and recovers while the gimbals converge; applying the ideal thrust magnitudes along the
    lagging axes (naive) drifts much farther or fails."""
    handled = simulate_hover(dynarm3, HOVER_POSTURE, 0.5, gimbal_offset=0.2)
    assert handled.max_position_drift <= 0.03
    assert np.linalg.norm(handled.base_pos_error[-1]) <= 0.01
    lag = np.abs(handled.gimbal - handled.gimbal_command).max(axis=1)
    assert lag[0] >= 0.19 and lag[-1] <= 0.06
    try:
        naive = simulate_hover(dynarm3, HOVER_POSTURE, 0.5, gimbal_offset=0.2, naive=True)
    except DynarmError:
        return  # the naive controller lost the robot
    assert naive.max_position_drift >= 3 * handled.max_position_drift
