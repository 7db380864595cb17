"""A single-DoF robot plans and simulates (Pinocchio gives its Jacobians and RNEA batches as
vectors; the planner's kernels take 6×Nq matrices): the one-link robot of conftest holding its link
horizontal, where τ + Bλ = −M g D in closed form with B = −L (pitch about +y, thrust along +z at L).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from dynarm_cli.cli.main import main
from dynarm_cli.log.mcap_reader import read_log
from tests.conftest import ONE_LINK_D, ONE_LINK_L, ONE_LINK_M, ONE_LINK_URDF, ONE_LINK_YAML

G = 9.81  # [m/s²] Pinocchio's default gravity

HOLD = """\
name: one_link_hold
robot: robot.yaml
rate_hz: 100
task: {type: min_jerk, start: [0.6, 0.0, 0.0], goal: [0.6, 0.0, 0.0], duration: 0.3}
sim: {step_hz: 1000}
"""


def _scenario(tmp_path: Path) -> Path:
    (tmp_path / "onelink.urdf").write_text(ONE_LINK_URDF)
    (tmp_path / "robot.yaml").write_text(ONE_LINK_YAML)
    path = tmp_path / "hold.yaml"
    path.write_text(HOLD)
    return path


def test_a_one_dof_robot_plans_the_closed_form_hold(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path)
    assert main(["plan", str(scenario), "-o", str(tmp_path / "plan")]) == 0
    log = read_log(tmp_path / "plan" / "plan.mcap")
    assert log.q.shape == (log.n_steps, 1)
    holding = log.tau[:, 0] + (-ONE_LINK_L) * log.thrust[:, 0]
    np.testing.assert_allclose(holding, -ONE_LINK_M * G * ONE_LINK_D, atol=1e-6)
    assert np.all(log.thrust[:, 0] > 0.0)  # the rotor shares the load (case C weights)


def test_a_one_dof_robot_simulates(tmp_path: Path) -> None:
    scenario = _scenario(tmp_path)
    assert main(["simulate", str(scenario), "-o", str(tmp_path / "sim")]) == 0
    log = read_log(tmp_path / "sim" / "sim.mcap")
    assert log.complete and log.q.shape[1] == 1
    assert np.max(np.abs(log.q[:, 0])) < 1e-3  # the link stays horizontal [rad]
