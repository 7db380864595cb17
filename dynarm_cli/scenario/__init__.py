"""Scenario files: the YAML schema, the loader and its validation, and the one way to edit them.

A scenario names a robot, a control rate, an end-effector task, the joint-motion planner settings
(paper Sec. IV-A) and the torque-thrust inverse-dynamics settings (paper Sec. III-C, eq. (3)-(6)).
Every user-facing failure — missing file, malformed YAML, unknown key, wrong type, out-of-range or
non-finite number, missing robot file — is raised as :class:`~dynarm_cli.errors.ScenarioError` with
a one-line message of the form::

    <file>: <dotted.key>: <what is wrong> (allowed: <what is allowed>)

Units: lengths in m, times in s, angles in rad, rates in Hz, speeds in m/s. Numbers are validated
strictly: YAML integers are accepted wherever a float is expected, but strings, booleans, NaN and
infinities are not.

Example::

    name: fig5_case_C
    robot: dynarm3
    rate_hz: 1000
    task: {type: min_jerk, start: [1.5, 0, -0.5], goal: [1.5, 0, 0.8], duration: 1.0}
    id: {case: C}

The package, by responsibility:

- :mod:`~dynarm_cli.scenario.values`: value types and validators (finite numbers, points, weights);
- :mod:`~dynarm_cli.scenario.tasks`: the end-effector tasks;
- :mod:`~dynarm_cli.scenario.schema`: planner, ID and simulation settings, :class:`Scenario`;
- :mod:`~dynarm_cli.scenario.expect`: the ``expect:`` block (bounds on summary metrics);
- :mod:`~dynarm_cli.scenario.robots`: resolution of the ``robot:`` value;
- :mod:`~dynarm_cli.scenario.load`: reading (through :mod:`dynarm_cli.config`) and canonical YAML;
- :mod:`~dynarm_cli.scenario.edit`: dotted-key edits and CLI overrides.
"""

from __future__ import annotations

from dynarm_cli.config import describe_value, finite_float
from dynarm_cli.scenario.edit import apply_edits, set_dotted, with_edits, with_overrides
from dynarm_cli.scenario.expect import Bound
from dynarm_cli.scenario.load import (
    build_scenario,
    default_scenario,
    load_scenario,
    parse_scenario,
    scenario_to_yaml,
)
from dynarm_cli.scenario.robots import builtin_robots, resolve_robot_file
from dynarm_cli.scenario.schema import (
    DEFAULT_CASE,
    TABLE_III_WEIGHTS,
    IDConfig,
    IKConfig,
    JointPD,
    ModelMismatch,
    PlannerConfig,
    Scenario,
    ScenarioSpec,
    SensorNoise,
    SimConfig,
    Weights,
)
from dynarm_cli.scenario.tasks import (
    CircleTask,
    FigureEightTask,
    MinJerkTask,
    Task,
    WaypointsTask,
)
from dynarm_cli.scenario.values import GainSpec, Vec3, WeightSpec

__all__ = [
    "DEFAULT_CASE",
    "TABLE_III_WEIGHTS",
    "Bound",
    "CircleTask",
    "FigureEightTask",
    "GainSpec",
    "IDConfig",
    "IKConfig",
    "JointPD",
    "MinJerkTask",
    "ModelMismatch",
    "PlannerConfig",
    "Scenario",
    "ScenarioSpec",
    "SensorNoise",
    "SimConfig",
    "Task",
    "Vec3",
    "WaypointsTask",
    "WeightSpec",
    "Weights",
    "apply_edits",
    "build_scenario",
    "builtin_robots",
    "default_scenario",
    "describe_value",
    "finite_float",
    "load_scenario",
    "parse_scenario",
    "resolve_robot_file",
    "scenario_to_yaml",
    "set_dotted",
    "with_edits",
    "with_overrides",
]
