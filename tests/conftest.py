"""Shared fixtures: the two built-in robots and a one-link analytic robot."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import settings

from dynarm_cli.model.robot import RobotModel
from tests.report_support import diverged, full_report, logs

__all__ = ["diverged", "full_report", "logs"]  # the report tests' session fixtures

# Property tests: random examples locally (new inputs every run, so they keep finding bugs);
# in CI (`.ci/run` sets HYPOTHESIS_PROFILE=ci) the same derandomised examples every run, so a
# gate cannot fail on one run and pass on the next. A bug found locally is pinned with @example.
settings.register_profile("ci", derandomize=True, print_blob=True)
settings.register_profile("explore", max_examples=3000, print_blob=True)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "default"))

ROOT = Path(__file__).resolve().parents[1]
ROBOT_FILES = {
    "dynarm3": ROOT / "robots" / "dynarm3" / "robot.yaml",
    "dynarm4x2": ROOT / "robots" / "dynarm4x2" / "robot.yaml",
}

# One pitch joint (about +y) at the origin, a link of mass M at D along +x, a fixed rotor at L
# along +x thrusting along +z. Holding the link horizontal needs a total moment M g D.
ONE_LINK_M, ONE_LINK_D, ONE_LINK_L = 1.5, 0.3, 0.5

ONE_LINK_URDF = f"""<?xml version="1.0"?>
<robot name="onelink">
  <link name="base"><inertial><origin xyz="0 0 0"/><mass value="1"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
  <link name="link"><inertial><origin xyz="{ONE_LINK_D} 0 0"/><mass value="{ONE_LINK_M}"/>
    <inertia ixx="1e-3" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="rotor"><inertial><origin xyz="0 0 0"/><mass value="1e-9"/>
    <inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/></inertial></link>
  <link name="tip"><inertial><origin xyz="0 0 0"/><mass value="1e-9"/>
    <inertia ixx="1e-12" ixy="0" ixz="0" iyy="1e-12" iyz="0" izz="1e-12"/></inertial></link>
  <joint name="pitch" type="revolute"><parent link="base"/><child link="link"/>
    <origin xyz="0 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-1.5" upper="1.5" effort="10" velocity="5"/></joint>
  <joint name="rotor_mount" type="fixed"><parent link="link"/><child link="rotor"/>
    <origin xyz="{ONE_LINK_L} 0 0"/></joint>
  <joint name="tip_mount" type="fixed"><parent link="link"/><child link="tip"/>
    <origin xyz="0.6 0 0"/></joint>
</robot>
"""

ONE_LINK_YAML = """name: onelink
urdf: onelink.urdf
end_effector_frame: tip
skeleton_joints:
  - {name: pitch, rated_torque: 5, peak_torque: 10, velocity: 5}
rotors:
  - {name: rotor1, frame: rotor, thrust_min: 0.0, thrust_max: 30.0, sigma: 0.0}
"""


@pytest.fixture(scope="session", params=sorted(ROBOT_FILES))
def robot(request: pytest.FixtureRequest) -> RobotModel:
    return RobotModel.from_file(ROBOT_FILES[request.param])


@pytest.fixture(scope="session")
def dynarm3() -> RobotModel:
    return RobotModel.from_file(ROBOT_FILES["dynarm3"])


@pytest.fixture(scope="session")
def dynarm4x2() -> RobotModel:
    return RobotModel.from_file(ROBOT_FILES["dynarm4x2"])


@pytest.fixture()
def one_link(tmp_path: Path) -> RobotModel:
    (tmp_path / "onelink.urdf").write_text(ONE_LINK_URDF)
    (tmp_path / "robot.yaml").write_text(ONE_LINK_YAML)
    return RobotModel.from_file(tmp_path / "robot.yaml")
