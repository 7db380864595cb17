"""Tests of the scenario schema, loader and validation (``dynarm_cli.scenario``)."""

from __future__ import annotations

import copy
import hashlib
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from dynarm_cli.config import dump_yaml
from dynarm_cli.errors import DynarmError, ScenarioError
from dynarm_cli.resources import default_scenario_file, robots_dir
from dynarm_cli.scenario import (
    TABLE_III_WEIGHTS,
    CircleTask,
    FigureEightTask,
    MinJerkTask,
    Scenario,
    WaypointsTask,
    apply_edits,
    default_scenario,
    load_scenario,
    parse_scenario,
    scenario_to_yaml,
    with_edits,
    with_overrides,
)

ROBOT_YAML = "name: test_robot\n"
MIN_JERK: dict[str, Any] = {
    "type": "min_jerk",
    "start": [1.5, 0, -0.5],
    "goal": [1.5, 0, 0.8],
    "duration": 1,
}
DYNARM3 = robots_dir() / "dynarm3" / "robot.yaml"
DYNARM4X2 = robots_dir() / "dynarm4x2" / "robot.yaml"
DEFAULT_SCENARIO_FILE = default_scenario_file()


# ----------------------------------------------------------------------------------------------
# helpers and fixtures
# ----------------------------------------------------------------------------------------------


@pytest.fixture
def base(tmp_path: Path) -> Path:
    """A scenario directory holding ``robot.yaml``."""
    (tmp_path / "robot.yaml").write_text(ROBOT_YAML)
    return tmp_path


@pytest.fixture(scope="module")
def module_base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A module-wide scenario directory holding ``robot.yaml`` (for hypothesis tests)."""
    directory = tmp_path_factory.mktemp("scenarios")
    (directory / "robot.yaml").write_text(ROBOT_YAML)
    return directory


def minimal(**extra: Any) -> dict[str, Any]:
    """A minimal valid scenario mapping (robot ``robot.yaml`` relative to the base dir)."""
    data: dict[str, Any] = {"robot": "robot.yaml", "task": copy.deepcopy(MIN_JERK)}
    data.update(extra)
    return data


def parse(data: object, base_dir: Path, source: str = "scen.yaml") -> Scenario:
    """Shorthand for :func:`parse_scenario`."""
    return parse_scenario(data, source, base_dir)


def write(directory: Path, text: str | bytes, name: str = "scen.yaml") -> Path:
    """Write a scenario file and return its path."""
    path = directory / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def assert_one_line(message: str, source: str) -> None:
    """The error contract: a single line that starts with the file name."""
    assert len(message.splitlines()) == 1, message
    assert "\n" not in message and "\r" not in message
    assert message.startswith(f"{source}: "), message


def with_key(key: object, value: object = 1) -> dict[object, object]:
    """A minimal scenario with one extra (possibly non-string) top-level key."""
    data: dict[object, object] = {}
    data.update(minimal())
    data[key] = value
    return data


# ----------------------------------------------------------------------------------------------
# valid scenarios
# ----------------------------------------------------------------------------------------------


def test_minimal_scenario_defaults(base: Path) -> None:
    s = parse(minimal(), base)
    assert s.name == "scen"
    assert s.robot_file == (base / "robot.yaml").resolve()
    assert s.base_dir == base.resolve()
    assert s.source == "scen.yaml"
    assert s.rate_hz == 1000.0
    assert s.dt == pytest.approx(1e-3)
    assert isinstance(s.task, MinJerkTask)
    assert s.task.start == (1.5, 0.0, -0.5)
    assert all(isinstance(v, float) for v in s.task.start)
    assert isinstance(s.task.duration, float)
    assert s.task.hold_after == 0.0
    assert s.planner.initial_posture == {}
    assert s.planner.acceleration == "pinv"
    assert s.planner.kp == 0.0 and s.planner.kd == 0.0
    assert s.planner.ik.max_iterations == 100
    assert s.planner.ik.tolerance == 1.0e-9
    assert s.planner.ik.damping == 1.0e-8
    assert s.planner.ik.max_step == 0.2
    assert s.planner.vectoring == "vertical"
    assert s.id.form == "reduced"
    assert s.id.solver == "daqp"
    assert s.id.case is None and s.id.weights is None
    assert s.id.torque_limits == "peak"
    assert s.id.on_infeasible == "stop"
    assert s.id.solver_options == {}
    assert s.duration == 1.0


def test_full_scenario(base: Path) -> None:
    data = minimal(
        name="fig5_case_C",
        rate_hz=500,
        planner={
            "initial_posture": {"joint1_pitch": 1.19, "joint2_pitch": -1},
            "acceleration": "consistent",
            "kp": {"joint1_pitch": 100, "joint2_pitch": 50.5},
            "kd": 20,
            "ik": {"max_iterations": 50, "tolerance": 1e-6, "damping": 0, "max_step": 0.1},
            "vectoring": "hold",
        },
        id={
            "form": "full",
            "solver": "osqp",
            "case": "A",
            "weights": {"thrust": [0.5, 0.5, 1]},
            "torque_limits": "rated",
            "on_infeasible": "least_violation",
            "solver_options": {"eps_abs": 1e-8, "max_iter": 4000, "polish": True, "mode": "x"},
        },
    )
    s = parse(data, base)
    assert s.name == "fig5_case_C"
    assert s.rate_hz == 500.0 and s.dt == pytest.approx(0.002)
    assert s.planner.initial_posture == {"joint1_pitch": 1.19, "joint2_pitch": -1.0}
    assert s.planner.kp == {"joint1_pitch": 100.0, "joint2_pitch": 50.5}
    assert s.planner.kd == 20.0
    assert s.planner.ik.damping == 0.0
    assert s.id.solver_options == {"eps_abs": 1e-8, "max_iter": 4000, "polish": True, "mode": "x"}
    assert isinstance(s.id.solver_options["max_iter"], int)
    assert s.weights_resolved() == (1.0, (0.5, 0.5, 1.0))


def test_scenario_is_frozen(base: Path) -> None:
    s = parse(minimal(), base)
    assert isinstance(s.task, MinJerkTask)
    with pytest.raises(ValidationError):
        s.rate_hz = 10.0
    with pytest.raises(ValidationError):
        s.task.duration = 2.0


def test_name_defaults_to_sanitized_stem(base: Path) -> None:
    assert parse(minimal(), base, source="dir/my scen+1.yaml").name == "my_scen_1"
    assert parse(minimal(), base, source="").name == "scenario"


# ----------------------------------------------------------------------------------------------
# durations
# ----------------------------------------------------------------------------------------------


def test_duration_min_jerk_with_hold(base: Path) -> None:
    s = parse(minimal(task={**MIN_JERK, "duration": 1.5, "hold_after": 0.25}), base)
    assert s.task.motion_time() == 1.5
    assert s.duration == pytest.approx(1.75)


def test_duration_waypoints(base: Path) -> None:
    task = {
        "type": "waypoints",
        "points": [[0, 0, 0], [1, 0, 0], [1, 1, 0]],
        "times": [0, 0.5, 2],
        "stop_at_waypoints": True,
        "hold_after": 1,
    }
    s = parse(minimal(task=task), base)
    assert isinstance(s.task, WaypointsTask)
    assert s.task.stop_at_waypoints is True
    assert s.task.points[2] == (1.0, 1.0, 0.0)
    assert s.duration == pytest.approx(3.0)


def test_duration_circle_formula(base: Path) -> None:
    task = {"type": "circle", "center": [1.5, 0, 0.15], "radius": 0.4, "speed": 2.5, "laps": 2}
    s = parse(minimal(task=task), base)
    assert isinstance(s.task, CircleTask)
    assert s.task.plane == "yz" and s.task.ramp_time == 0.5 and s.task.start_angle == 0.0
    arc = 2 * 2 * math.pi * 0.4
    assert s.task.path_length() == pytest.approx(arc)
    assert s.duration == pytest.approx(arc / 2.5 + 0.5)


def test_duration_figure_eight_formula(base: Path) -> None:
    task = {
        "type": "figure_eight",
        "center": [1.5, 0, 0.15],
        "radius": 0.4,
        "speed": 2.5,
        "plane": "xz",
        "ramp_time": 0.2,
        "hold_after": 0.3,
    }
    s = parse(minimal(task=task), base)
    assert isinstance(s.task, FigureEightTask)
    arc = 4 * math.pi * 0.4  # one lap = two circles
    assert s.duration == pytest.approx(arc / 2.5 + 0.2 + 0.3)


# ----------------------------------------------------------------------------------------------
# weights
# ----------------------------------------------------------------------------------------------


def test_table_iii() -> None:
    assert TABLE_III_WEIGHTS == {
        "A": (1.0, 10.0),
        "B": (1.0, 1.0),
        "C": (1.0, 0.1),
        "D": (1.0, 0.01),
    }


@pytest.mark.parametrize("case", ["A", "B", "C", "D"])
def test_weights_from_case(base: Path, case: str) -> None:
    s = parse(minimal(id={"case": case}), base)
    assert s.weights_resolved() == TABLE_III_WEIGHTS[case]


def test_weights_default_is_case_c(base: Path) -> None:
    assert parse(minimal(), base).weights_resolved() == (1.0, 0.1)
    assert parse(minimal(id={"weights": {}}), base).weights_resolved() == (1.0, 0.1)


def test_explicit_weights_override_case(base: Path) -> None:
    s = parse(minimal(id={"case": "D", "weights": {"torque": 2, "thrust": 3}}), base)
    assert s.weights_resolved() == (2.0, 3.0)
    s = parse(minimal(id={"case": "D", "weights": {"torque": [1, 2.5]}}), base)
    assert s.weights_resolved() == ((1.0, 2.5), 0.01)
    s = parse(minimal(id={"weights": {"thrust": {"thrust1": 0.5, "thrust2": 1}}}), base)
    assert s.weights_resolved() == (1.0, {"thrust1": 0.5, "thrust2": 1.0})


# ----------------------------------------------------------------------------------------------
# robot resolution
# ----------------------------------------------------------------------------------------------


def test_robot_relative_absolute_and_directory(base: Path) -> None:
    (base / "sub").mkdir()
    (base / "sub" / "robot.yaml").write_text(ROBOT_YAML)
    (base / "other.yaml").write_text(ROBOT_YAML)
    scen_dir = base / "scenarios"
    scen_dir.mkdir()
    path = write(scen_dir, yaml.safe_dump(minimal(robot="../other.yaml")))
    assert load_scenario(path).robot_file == (base / "other.yaml").resolve()
    assert parse(minimal(robot="sub"), base).robot_file == (base / "sub" / "robot.yaml").resolve()
    absolute = str((base / "other.yaml").resolve())
    assert parse(minimal(robot=absolute), scen_dir).robot_file == Path(absolute)


@pytest.mark.parametrize("path", [DYNARM3, DYNARM4X2], ids=["dynarm3", "dynarm4x2"])
def test_builtin_robot_names(tmp_path: Path, path: Path) -> None:
    if not path.is_file():
        pytest.skip(f"builtin robot not created yet: {path}")
    s = parse(minimal(robot=path.parent.name), tmp_path)
    assert s.robot_file == path
    assert s.robot == path.parent.name


def test_missing_robot_file(base: Path) -> None:
    expected = str((base / "nothere.yaml").resolve())
    with pytest.raises(ScenarioError) as info:
        parse(minimal(robot="nothere.yaml"), base)
    message = str(info.value)
    assert message.startswith(f"scen.yaml: robot: file not found: {expected}")
    assert "(allowed: " in message
    assert_one_line(message, "scen.yaml")


def test_unknown_builtin_name(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r"^scen\.yaml: robot: file not found: .*no_such_bot"):
        parse(minimal(robot="no_such_bot"), tmp_path)


# ----------------------------------------------------------------------------------------------
# error branches of the mapping validation
# ----------------------------------------------------------------------------------------------

CIRCLE = {"type": "circle", "center": [1.5, 0, 0.15], "radius": 0.4, "speed": 2.5}
WAYPOINTS = {"type": "waypoints", "points": [[0, 0, 0], [1, 0, 0]], "times": [0, 1]}
TOP_KEYS = (
    r"\(allowed: name, robot, base, rate_hz, task, planner, id, sim, limits, flight, log, expect\)"
)

ERROR_CASES: list[tuple[str, Callable[[], object], str]] = [
    # unknown keys at every level
    ("unknown-top", lambda: minimal(rate=1), r"^scen\.yaml: rate: unknown key " + TOP_KEYS + "$"),
    (
        "unknown-id",
        lambda: minimal(id={"solverr": "osqp"}),
        r"^scen\.yaml: id\.solverr: unknown key \(allowed: form, solver, case, weights, "
        r"torque_limits, on_infeasible, solver_options\)$",
    ),
    (
        "unknown-task",
        lambda: minimal(task={**MIN_JERK, "speed": 1}),
        r"^scen\.yaml: task\.speed: unknown key \(allowed: type, start, goal, duration, "
        r"hold_after\)$",
    ),
    (
        "unknown-circle",
        lambda: minimal(task={**CIRCLE, "goal": [0, 0, 0]}),
        r"task\.goal: unknown key \(allowed: type, center, radius, speed, plane, laps, "
        r"ramp_time, start_angle, hold_after\)",
    ),
    (
        "unknown-planner",
        lambda: minimal(planner={"gain": 1}),
        r"planner\.gain: unknown key \(allowed: initial_posture, acceleration, kp, kd, ik, "
        r"vectoring, acceleration_step_threshold\)",
    ),
    (
        "unknown-ik",
        lambda: minimal(planner={"ik": {"iters": 1}}),
        r"planner\.ik\.iters: unknown key \(allowed: max_iterations, tolerance, damping, "
        r"max_step\)",
    ),
    (
        "unknown-weights",
        lambda: minimal(id={"weights": {"W1": 1}}),
        r"id\.weights\.W1: unknown key \(allowed: torque, thrust\)",
    ),
    ("derived-key", lambda: minimal(robot_file="x"), r"^scen\.yaml: robot_file: unknown key"),
    ("non-string-key", lambda: with_key(5), r"unknown key 5, keys must be strings"),
    # required keys and types
    ("missing-robot", lambda: {"task": MIN_JERK}, r"^scen\.yaml: robot: required key is missing"),
    ("missing-task", lambda: {"robot": "robot.yaml"}, r"^scen\.yaml: task: required key"),
    (
        "missing-duration",
        lambda: minimal(task={k: v for k, v in MIN_JERK.items() if k != "duration"}),
        r"task\.duration: required key is missing \(allowed: number > 0 \[s\]\)",
    ),
    ("robot-int", lambda: minimal(robot=5), r"^scen\.yaml: robot: must be a string, got 5"),
    ("robot-empty", lambda: minimal(robot=""), r"robot: must not be empty"),
    ("name-pattern", lambda: minimal(name="a b"), r"name: invalid characters in string 'a b'"),
    ("name-int", lambda: minimal(name=3), r"name: must be a string, got 3"),
    ("duration-str", lambda: minimal(task={**MIN_JERK, "duration": "1.0"}), r"got string '1\.0'"),
    ("duration-bool", lambda: minimal(task={**MIN_JERK, "duration": True}), r"got true"),
    ("duration-null", lambda: minimal(task={**MIN_JERK, "duration": None}), r"got null"),
    ("start-len", lambda: minimal(task={**MIN_JERK, "start": [1, 2]}), r"task\.start: .*2 item"),
    ("start-str", lambda: minimal(task={**MIN_JERK, "start": "1,2,3"}), r"task\.start: must be a"),
    ("start-item", lambda: minimal(task={**MIN_JERK, "goal": [1, "x", 3]}), r"task\.goal\[1\]"),
    ("rate-str", lambda: minimal(rate_hz="1000"), r"rate_hz: must be a number, got string"),
    ("laps-float", lambda: minimal(task={**CIRCLE, "laps": 1.5}), r"task\.laps: must be an integ"),
    ("laps-bool", lambda: minimal(task={**CIRCLE, "laps": True}), r"task\.laps: must be an integ"),
    ("laps-zero", lambda: minimal(task={**CIRCLE, "laps": 0}), r"task\.laps: must be >= 1, got 0"),
    ("stop-str", lambda: minimal(task={**WAYPOINTS, "stop_at_waypoints": "yes"}), r"true or false"),
    ("task-list", lambda: minimal(task=[1]), r"^scen\.yaml: task: must be a mapping"),
    ("planner-str", lambda: minimal(planner="x"), r"planner: must be a mapping, got string"),
    ("ik-int", lambda: minimal(planner={"ik": 3}), r"planner\.ik: must be a mapping, got 3"),
    ("iters-0", lambda: minimal(planner={"ik": {"max_iterations": 0}}), r"must be >= 1, got 0"),
    (
        "tol-0",
        lambda: minimal(planner={"ik": {"tolerance": 0}}),
        r"tolerance: must be > 0, got 0\.0",
    ),
    ("solver-int", lambda: minimal(id={"solver": 1}), r"id\.solver: must be a string, got 1"),
    ("solver-empty", lambda: minimal(id={"solver": ""}), r"id\.solver: must not be empty"),
    ("opts-key", lambda: minimal(id={"solver_options": {"a b": 1}}), r"must be an identifier"),
    ("opts-value", lambda: minimal(id={"solver_options": {"a": [1]}}), r"id\.solver_options\.a"),
    ("opts-nan", lambda: minimal(id={"solver_options": {"a": math.nan}}), r"finite"),
    ("opts-type", lambda: minimal(id={"solver_options": []}), r"solver_options: must be a"),
    ("posture-str", lambda: minimal(planner={"initial_posture": {"j": "1"}}), r"posture\.j: must"),
    ("posture-list", lambda: minimal(planner={"initial_posture": [1]}), r"initial_posture: must"),
    # NaN / inf
    ("nan", lambda: minimal(task={**MIN_JERK, "duration": math.nan}), r"must be a finite number"),
    ("inf", lambda: minimal(rate_hz=math.inf), r"rate_hz: must be a finite number, got inf"),
    ("-inf", lambda: minimal(task={**MIN_JERK, "start": [0, -math.inf, 0]}), r"start\[1\]"),
    ("posture-inf", lambda: minimal(planner={"initial_posture": {"j": math.inf}}), r"finite"),
    ("huge-int", lambda: minimal(rate_hz=10**400), r"too large for a float"),
    # ranges
    (
        "negative-duration",
        lambda: minimal(task={**MIN_JERK, "duration": -1}),
        r"^scen\.yaml: task\.duration: must be > 0, got -1\.0$",
    ),
    ("zero-duration", lambda: minimal(task={**MIN_JERK, "duration": 0}), r"must be > 0, got 0\.0"),
    ("hold-neg", lambda: minimal(task={**MIN_JERK, "hold_after": -0.1}), r"hold_after: must be >="),
    ("rate-0", lambda: minimal(rate_hz=0), r"rate_hz: must be >= 10, got 0\.0"),
    # defects (issue 12): 1e-9 Hz ended in a ValueError traceback, 0.001 Hz logged a 1 s task
    # over 1000 s
    (
        "rate-1e-9",
        lambda: minimal(rate_hz=1.0e-9),
        r"^scen\.yaml: rate_hz: must be >= 10, got 1e-09$",
    ),
    (
        "rate-milli",
        lambda: minimal(rate_hz=0.001),
        r"^scen\.yaml: rate_hz: must be >= 10, got 0\.001$",
    ),
    ("rate-9.99", lambda: minimal(rate_hz=9.99), r"rate_hz: must be >= 10, got 9\.99"),
    (
        "step-hz-low",
        lambda: minimal(sim={"step_hz": 5}),
        r"^scen\.yaml: sim\.step_hz: must be >= 10, got 5\.0$",
    ),
    (
        "step-hz-high",
        lambda: minimal(sim={"step_hz": 200_000}),
        r"^scen\.yaml: sim\.step_hz: must be <= 100000, got 200000\.0$",
    ),
    # defects (issue 12): duration 1e6 s ended in "Unable to allocate 7.45 GiB", 1e4 s in a
    # MemoryError past 2.4 GB
    (
        "duration-1e6",
        lambda: minimal(task={**MIN_JERK, "duration": 1.0e6}),
        r"^scen\.yaml: task: lasts 1e\+06 s \(motion 1e\+06 s \+ hold_after 0 s\) "
        r"\(allowed: at most 3600 s in all\)$",
    ),
    (
        "duration-1e4",
        lambda: minimal(task={**MIN_JERK, "duration": 1.0e4}),
        r"^scen\.yaml: task: lasts 10000 s \(motion 10000 s",
    ),
    (
        "hold-after-long",
        lambda: minimal(task={**MIN_JERK, "duration": 1.0, "hold_after": 3600}),
        r"task: lasts 3601 s \(motion 1 s \+ hold_after 3600 s\)",
    ),
    (
        "circle-long",
        lambda: minimal(task={**CIRCLE, "speed": 1e-4}),
        r"task: lasts 25133\.2 s",
    ),
    (
        "limits-zero",
        lambda: minimal(limits={"max_memory_mib": 0}),
        r"^scen\.yaml: limits\.max_memory_mib: must be >= 1, got 0$",
    ),
    (
        "limits-unknown",
        lambda: minimal(limits={"max_log_mib": 5}),
        r"^scen\.yaml: limits\.max_log_mib: unknown key \(allowed: max_memory_mib\)$",
    ),
    ("rate-high", lambda: minimal(rate_hz=100_001), r"rate_hz: must be <= 100000"),
    (
        "radius-0",
        lambda: minimal(task={**CIRCLE, "radius": 0}),
        r"task\.radius: must be > 0, got 0",
    ),
    ("speed-neg", lambda: minimal(task={**CIRCLE, "speed": -2}), r"task\.speed: must be > 0"),
    ("ramp-neg", lambda: minimal(task={**CIRCLE, "ramp_time": -1}), r"ramp_time: must be >= 0"),
    (
        "ramp-too-long",
        lambda: minimal(task={**CIRCLE, "radius": 0.01}),
        r"task\.ramp_time: must be <= path length / speed = 0\.0251327 s",
    ),
    (  # one lap of a figure eight is two circles: 4 pi r of arc
        "eight-ramp-too-long",
        lambda: minimal(task={**CIRCLE, "type": "figure_eight", "radius": 0.01}),
        r"task\.ramp_time: must be <= path length / speed = 0\.0502655 s \(the ramps would overlap\)",
    ),
    (
        "eight-radius",
        lambda: minimal(task={**CIRCLE, "type": "figure_eight", "radius": -1}),
        r"task\.radius: must be > 0",
    ),
    ("kp-neg", lambda: minimal(planner={"kp": -1}), r"planner\.kp: must be >= 0, got -1\.0"),
    ("kd-neg-map", lambda: minimal(planner={"kd": {"j": -1}}), r"planner\.kd: j: must be >= 0"),
    ("kp-str", lambda: minimal(planner={"kp": "1"}), r"planner\.kp: must be a number >= 0"),
    ("damping-neg", lambda: minimal(planner={"ik": {"damping": -1}}), r"damping: must be >= 0"),
    ("step-0", lambda: minimal(planner={"ik": {"max_step": 0}}), r"max_step: must be > 0"),
    # waypoint times
    (
        "times-equal",
        lambda: minimal(task={**WAYPOINTS, "times": [1, 1]}),
        r"^scen\.yaml: task\.times: must be strictly increasing",
    ),
    (
        "times-decreasing",
        lambda: minimal(task={**WAYPOINTS, "points": [[0, 0, 0]] * 3, "times": [0, 2, 1]}),
        r"task\.times: must be strictly increasing, but times\[2\] = 1\.0 <= "
        r"times\[1\] = 2\.0 \(allowed",
    ),
    ("times-len", lambda: minimal(task={**WAYPOINTS, "times": [0]}), r"one time per point"),
    ("times-neg", lambda: minimal(task={**WAYPOINTS, "times": [-1, 1]}), r"task\.times\[0\]"),
    ("times-str", lambda: minimal(task={**WAYPOINTS, "times": "0 1"}), r"task\.times: must be"),
    ("points-one", lambda: minimal(task={**WAYPOINTS, "points": [[0, 0, 0]]}), r"at least 2"),
    ("points-bad", lambda: minimal(task={**WAYPOINTS, "points": [[0, 0], [0, 0, 0]]}), r"points"),
    # enumerations
    (
        "unknown-case",
        lambda: minimal(id={"case": "E"}),
        r"^scen\.yaml: id\.case: invalid value 'E' \(allowed: A, B, C, D\)$",
    ),
    ("case-lower", lambda: minimal(id={"case": "c"}), r"id\.case: invalid value 'c'"),
    ("case-int", lambda: minimal(id={"case": 1}), r"id\.case: invalid value 1"),
    ("form", lambda: minimal(id={"form": "dense"}), r"id\.form: .*\(allowed: reduced, full\)"),
    ("limits", lambda: minimal(id={"torque_limits": "max"}), r"\(allowed: peak, rated\)"),
    ("infeasible", lambda: minimal(id={"on_infeasible": "x"}), r"stop, least_violation"),
    ("accel", lambda: minimal(planner={"acceleration": "x"}), r"\(allowed: pinv, consistent\)"),
    ("vectoring", lambda: minimal(planner={"vectoring": "x"}), r"\(allowed: vertical, hold\)"),
    ("plane", lambda: minimal(task={**CIRCLE, "plane": "zy"}), r"\(allowed: yz, xz, xy\)"),
    (
        "unknown-task-type",
        lambda: minimal(task={"type": "spiral"}),
        r"^scen\.yaml: task\.type: unknown task type 'spiral' \(allowed: min_jerk, circle, "
        r"figure_eight, waypoints\)$",
    ),
    ("task-no-type", lambda: minimal(task={"duration": 1}), r"task\.type: required key is miss"),
    ("task-type-list", lambda: minimal(task={"type": [1]}), r"task\.type: unknown task type"),
    # weights
    ("w-zero", lambda: minimal(id={"weights": {"torque": 0}}), r"weights\.torque: must be > 0"),
    ("w-list", lambda: minimal(id={"weights": {"thrust": [1, -1]}}), r"thrust: item 1: must be >"),
    ("w-list-str", lambda: minimal(id={"weights": {"thrust": [1, "a"]}}), r"item 1: must be a n"),
    ("w-empty-list", lambda: minimal(id={"weights": {"thrust": []}}), r"must not be an empty list"),
    ("w-empty-map", lambda: minimal(id={"weights": {"thrust": {}}}), r"must not be an empty map"),
    ("w-map", lambda: minimal(id={"weights": {"torque": {"j1": 0}}}), r"torque: j1: must be > 0"),
    ("w-map-key", lambda: minimal(id={"weights": {"torque": {1: 1}}}), r"must be a non-empty str"),
    ("w-str", lambda: minimal(id={"weights": {"torque": "big"}}), r"must be a number > 0, a list"),
    ("w-nan", lambda: minimal(id={"weights": {"torque": math.nan}}), r"must be a finite number"),
    ("w-top-list", lambda: minimal(id={"weights": [1, 2]}), r"id\.weights: must be a mapping"),
    # top level
    ("top-list", lambda: [1, 2], r"^scen\.yaml: top level must be a mapping"),
    (
        "top-str",
        lambda: "robot: x",
        r"^scen\.yaml: top level must be a mapping of keys to values, got string 'robot: x'",
    ),
    ("top-none", lambda: None, r"^scen\.yaml: file is empty"),
]


@pytest.mark.parametrize(
    ("data_factory", "pattern"),
    [pytest.param(f, p, id=i) for i, f, p in ERROR_CASES],
)
def test_error_branches(base: Path, data_factory: Callable[[], object], pattern: str) -> None:
    with pytest.raises(ScenarioError, match=pattern) as info:
        parse(data_factory(), base)
    assert_one_line(str(info.value), "scen.yaml")
    assert isinstance(info.value, DynarmError)


def test_several_errors_joined_on_one_line(base: Path) -> None:
    data = minimal(rate_hz=-1, id={"case": "Z", "form": "x", "solver": 3, "torque_limits": 0})
    with pytest.raises(ScenarioError) as info:
        parse(data, base)
    message = str(info.value)
    assert_one_line(message, "scen.yaml")
    assert "rate_hz: must be >= 10" in message and "; " in message
    assert message.endswith("... and 2 more error(s)")


def test_newlines_in_input_stay_on_one_line(base: Path) -> None:
    with pytest.raises(ScenarioError) as info:
        parse({**minimal(), "bad\nkey\u2028": 1, "name": "x\ny"}, base, source="a\nb.yaml")
    assert len(str(info.value).splitlines()) == 1


# ----------------------------------------------------------------------------------------------
# file-level errors
# ----------------------------------------------------------------------------------------------

FILE_ERROR_CASES: list[tuple[str, str | bytes, str]] = [
    ("malformed", "robot: robot.yaml\ntask: {type: min_jerk\n", r"not valid YAML: .*line 3"),
    ("bad-indent", "robot: a\n  task: b\n", r"not valid YAML: .*line 2, column"),
    ("tab", "\trobot: a\n", r"not valid YAML: .*'\\t'"),
    ("duplicate-key", "robot: a\nid: {}\nid: {}\n", r"not valid YAML: .*duplicate key 'id'"),
    ("two-documents", "a: 1\n---\nb: 2\n", r"not valid YAML: .*single document"),
    ("python-tag", "a: !!python/object/apply:os.system [ls]\n", r"not valid YAML: .*constructor"),
    ("control-char", "a: \x01\n", r"not valid YAML: unacceptable character"),
    ("unhashable-key", "? [a, b]\n: 1\n", r"not valid YAML: .*unhashable key"),
    ("bad-date", "a: 2020-13-45\n", r"not valid YAML: month must be in 1\.\.12"),
    ("long-int", "rate_hz: " + "9" * 5000 + "\n", r"not valid YAML: integer literal"),
    ("deep", "[" * 3000, r"not valid YAML: "),
    ("not-utf8", b"robot: \xff\xfe\n", r"not UTF-8 text"),
    ("empty", "", r"file is empty"),
    ("comment-only", "# nothing here\n", r"file is empty"),
    ("null-document", "null\n", r"file is empty"),
    ("top-list", "- robot: a\n", r"top level must be a mapping of keys to values, got a list"),
    ("top-scalar", "42\n", r"top level must be a mapping of keys to values, got 42"),
    ("nan-literal", "robot: robot.yaml\nrate_hz: .nan\ntask: {}\n", r"rate_hz: must be a finite"),
    (
        "date-value",
        "robot: robot.yaml\ntask: {type: min_jerk, start: [0,0,0], goal: [0,0,1], "
        "duration: 2020-01-01}\n",
        r"task\.duration: must be a number, got a value of type date",
    ),
    (
        "yaml-string-number",
        "robot: robot.yaml\nrate_hz: '1000'\ntask: {}\n",
        r"rate_hz: must be a number, got string '1000'",
    ),
]


@pytest.mark.parametrize(
    ("text", "pattern"),
    [pytest.param(t, p, id=i) for i, t, p in FILE_ERROR_CASES],
)
def test_file_errors(base: Path, text: str | bytes, pattern: str) -> None:
    path = write(base, text)
    with pytest.raises(ScenarioError, match=pattern) as info:
        load_scenario(path)
    assert_one_line(str(info.value), str(path))


def test_file_not_found(tmp_path: Path) -> None:
    path = tmp_path / "missing.yaml"
    with pytest.raises(ScenarioError, match=r"missing\.yaml: file not found") as info:
        load_scenario(path)
    assert_one_line(str(info.value), str(path))


def test_directory_instead_of_file(tmp_path: Path) -> None:
    with pytest.raises(ScenarioError, match=r": is a directory"):
        load_scenario(tmp_path)


def test_load_valid_file_hash_text_and_merge_keys(base: Path) -> None:
    text = (
        "common: &b {type: min_jerk, start: [0, 0, 0], goal: [0, 0, 1], duration: 1}\n"
        "robot: robot.yaml\n"
    )
    with pytest.raises(ScenarioError, match=r"common: unknown key"):
        load_scenario(write(base, text))
    text = (
        "robot: robot.yaml\n"
        "task: &t {type: min_jerk, start: [0, 0, 0], goal: [0, 0, 1], duration: 1}\n"
        "planner: {initial_posture: {j1: 1}}\n"
    )
    path = write(base, text, "fig.yaml")
    s = load_scenario(path)
    assert s.name == "fig"
    assert s.source == str(path)
    assert s.source_text == text
    assert s.scenario_hash == hashlib.sha256(path.read_bytes()).hexdigest()
    assert s.base_dir == base.resolve()
    merged = write(
        base,
        "robot: robot.yaml\n"
        "_shared: &m {type: min_jerk, start: [0, 0, 0], goal: [0, 0, 1], duration: 1}\n",
        "merge.yaml",
    )
    with pytest.raises(ScenarioError, match=r"_shared: unknown key"):
        load_scenario(merged)
    merged = write(
        base,
        "robot: robot.yaml\n"
        "task:\n  <<: {type: min_jerk, start: [0, 0, 0], goal: [0, 0, 1], duration: 1}\n"
        "  duration: 2\n",
        "merge2.yaml",
    )
    assert load_scenario(merged).duration == 2.0


def test_utf8_bom_is_accepted(base: Path) -> None:
    path = write(base, b"\xef\xbb\xbf" + yaml.safe_dump(minimal()).encode())
    assert load_scenario(path).robot_file == (base / "robot.yaml").resolve()


# ----------------------------------------------------------------------------------------------
# round trip, overrides, default
# ----------------------------------------------------------------------------------------------

ROUND_TRIP_CASES: list[dict[str, Any]] = [
    minimal(),
    minimal(task=CIRCLE, id={"case": "B"}),
    minimal(task={**CIRCLE, "type": "figure_eight", "laps": 3, "plane": "xy"}),
    minimal(task={**CIRCLE, "start_angle": -1.5, "ramp_time": 0}),
    minimal(task={**WAYPOINTS, "stop_at_waypoints": True, "hold_after": 2}),
    minimal(
        name="x.y-z",
        rate_hz=250.5,
        planner={"kp": {"a": 1}, "kd": 3, "initial_posture": {"a": 0.1}, "ik": {"damping": 0}},
        id={
            "weights": {"torque": [1, 2], "thrust": {"t1": 1e-3}},
            "solver_options": {"eps": 1e-9, "n": 3, "flag": False, "s": "x"},
        },
    ),
]


@pytest.mark.parametrize("data", ROUND_TRIP_CASES)
def test_round_trip(base: Path, data: dict[str, Any]) -> None:
    s = parse(data, base)
    text = scenario_to_yaml(s)
    again = parse(yaml.safe_load(text), base)
    assert again.spec_dict() == s.spec_dict()
    assert again.robot_file == s.robot_file
    assert again == s.model_copy(
        update={"source_text": again.source_text, "scenario_hash": again.scenario_hash}
    )
    assert scenario_to_yaml(again) == text
    # every key is written out, so the YAML is a complete record
    for key in ("name", "robot", "rate_hz", "task", "planner", "id"):
        assert f"{key}:" in text
    loaded = load_scenario(write(base, text, "rt.yaml"))
    assert loaded.spec_dict() == {**s.spec_dict(), "name": s.name}


def test_overrides(base: Path) -> None:
    s = parse(minimal(id={"case": "A", "weights": {"torque": 5}}), base)
    assert with_overrides(s) is s
    assert with_overrides(s, solver="daqp", form="reduced") is s
    o = with_overrides(s, solver="osqp", form="full")
    assert (o.id.solver, o.id.form, o.id.case) == ("osqp", "full", "A")
    assert o.weights_resolved() == (5.0, 10.0)
    assert o.source == s.source and o.robot_file == s.robot_file
    assert o.source_text == s.source_text
    assert o.scenario_hash != s.scenario_hash
    assert o.scenario_hash == hashlib.sha256(scenario_to_yaml(o).encode()).hexdigest()
    c = with_overrides(s, case="D")
    assert c.id.case == "D" and c.id.weights is None
    assert c.weights_resolved() == TABLE_III_WEIGHTS["D"]
    assert s.id.solver == "daqp"  # the original is unchanged


@pytest.mark.parametrize(
    ("kwargs", "pattern"),
    [
        ({"case": "E"}, r"^scen\.yaml \(CLI override\): id\.case: invalid value 'E'"),
        ({"solver": ""}, r"id\.solver: must not be empty"),
        ({"form": "sparse"}, r"id\.form: invalid value 'sparse' \(allowed: reduced, full\)"),
    ],
)
def test_invalid_overrides(base: Path, kwargs: dict[str, str], pattern: str) -> None:
    s = parse(minimal(), base)
    with pytest.raises(ScenarioError, match=pattern) as info:
        with_overrides(s, **kwargs)
    assert len(str(info.value).splitlines()) == 1


def test_default_scenario() -> None:
    assert DEFAULT_SCENARIO_FILE.is_file()
    assert "robot: dynarm3" in DEFAULT_SCENARIO_FILE.read_text()
    if not DYNARM3.is_file():
        pytest.skip(f"builtin robot not created yet: {DYNARM3}")
    s = default_scenario()
    assert s.name == "fig5_default"
    assert s.robot_file == DYNARM3
    assert s.base_dir == DEFAULT_SCENARIO_FILE.parent.resolve()
    assert s.rate_hz == 1000.0
    assert isinstance(s.task, MinJerkTask)
    assert s.task.start == (1.5, 0.0, -0.5) and s.task.goal == (1.5, 0.0, 0.8)
    assert s.duration == 1.0
    assert s.id.case == "C" and s.weights_resolved() == (1.0, 0.1)
    assert set(s.planner.initial_posture) == {"joint1_pitch", "joint2_pitch", "joint3_pitch"}
    assert s.scenario_hash == hashlib.sha256(scenario_to_yaml(s).encode()).hexdigest()
    assert s.source_text == DEFAULT_SCENARIO_FILE.read_text()
    assert default_scenario() == s


# ----------------------------------------------------------------------------------------------
# property tests
# ----------------------------------------------------------------------------------------------

coordinate = st.one_of(
    st.integers(min_value=-3, max_value=3),
    st.floats(min_value=-3, max_value=3, allow_nan=False, allow_infinity=False),
)
point = st.lists(coordinate, min_size=3, max_size=3)
positive = st.floats(min_value=1e-3, max_value=10, allow_nan=False, allow_infinity=False)
non_negative = st.one_of(st.just(0), positive)
weight = st.one_of(
    positive,
    st.integers(min_value=1, max_value=100),
    st.lists(positive, min_size=1, max_size=4),
    st.dictionaries(st.sampled_from(["j1", "j2", "thrust1"]), positive, min_size=1),
)
gain = st.one_of(non_negative, st.dictionaries(st.sampled_from(["j1", "j2"]), non_negative))


@st.composite
def tasks(draw: st.DrawFn) -> dict[str, Any]:
    """A random valid task mapping of any type."""
    kind = draw(st.sampled_from(["min_jerk", "circle", "figure_eight", "waypoints"]))
    task: dict[str, Any] = {"type": kind}
    if kind == "min_jerk":
        task.update(start=draw(point), goal=draw(point), duration=draw(positive))
    elif kind in ("circle", "figure_eight"):
        radius = draw(st.floats(min_value=0.05, max_value=2))
        speed = draw(st.floats(min_value=0.1, max_value=5))
        laps = draw(st.integers(min_value=1, max_value=3))
        task.update(center=draw(point), radius=radius, speed=speed)
        if draw(st.booleans()):
            task["laps"] = laps
        else:
            laps = 1
        arc = (2 if kind == "circle" else 4) * math.pi * radius * laps
        task["ramp_time"] = draw(st.floats(min_value=0, max_value=arc / speed * 0.999))
        if draw(st.booleans()):
            task["plane"] = draw(st.sampled_from(["yz", "xz", "xy"]))
        if kind == "circle" and draw(st.booleans()):
            task["start_angle"] = draw(coordinate)
    else:
        n = draw(st.integers(min_value=2, max_value=6))
        steps = draw(st.lists(st.floats(min_value=1e-2, max_value=2), min_size=n, max_size=n))
        start = draw(st.floats(min_value=0, max_value=1))
        times = [start + sum(steps[:i]) for i in range(n)]
        task.update(points=draw(st.lists(point, min_size=n, max_size=n)), times=times)
        if draw(st.booleans()):
            task["stop_at_waypoints"] = draw(st.booleans())
    if draw(st.booleans()):
        task["hold_after"] = draw(non_negative)
    return task


def optional(draw: st.DrawFn, target: dict[str, Any], key: str, strategy: Any) -> None:
    """Set ``target[key]`` from ``strategy`` half of the time."""
    if draw(st.booleans()):
        target[key] = draw(strategy)


@st.composite
def scenarios(draw: st.DrawFn) -> dict[str, Any]:
    """A random valid scenario mapping."""
    data: dict[str, Any] = {"robot": "robot.yaml", "task": draw(tasks())}
    optional(draw, data, "name", st.from_regex(r"\A[A-Za-z0-9_.-]{1,12}\Z"))
    optional(
        draw,
        data,
        "rate_hz",
        st.one_of(st.integers(10, 100_000), st.floats(min_value=10, max_value=100_000)),
    )
    planner: dict[str, Any] = {}
    optional(draw, planner, "initial_posture", st.dictionaries(st.text(min_size=1), coordinate))
    optional(draw, planner, "acceleration", st.sampled_from(["pinv", "consistent"]))
    optional(draw, planner, "kp", gain)
    optional(draw, planner, "kd", gain)
    ik: dict[str, Any] = {}
    optional(draw, ik, "max_iterations", st.integers(1, 1000))
    optional(draw, ik, "tolerance", positive)
    optional(draw, ik, "damping", non_negative)
    optional(draw, ik, "max_step", positive)
    optional(draw, planner, "ik", st.just(ik))
    optional(draw, planner, "vectoring", st.sampled_from(["vertical", "hold"]))
    optional(draw, data, "planner", st.just(planner))
    ident: dict[str, Any] = {}
    optional(draw, ident, "form", st.sampled_from(["reduced", "full"]))
    optional(draw, ident, "solver", st.sampled_from(["daqp", "osqp", "quadprog", "proxqp"]))
    optional(draw, ident, "case", st.sampled_from(["A", "B", "C", "D", None]))
    weights: dict[str, Any] = {}
    optional(draw, weights, "torque", weight)
    optional(draw, weights, "thrust", weight)
    optional(draw, ident, "weights", st.one_of(st.none(), st.just(weights)))
    optional(draw, ident, "torque_limits", st.sampled_from(["peak", "rated"]))
    optional(draw, ident, "on_infeasible", st.sampled_from(["stop", "least_violation"]))
    option_value = st.one_of(st.booleans(), st.integers(), st.text(), positive)
    options = st.dictionaries(st.from_regex(r"\A[a-z_][a-z0-9_]{0,8}\Z"), option_value)
    optional(draw, ident, "solver_options", options)
    optional(draw, data, "id", st.just(ident))
    return data


PROPERTY_SETTINGS = settings(
    max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)


@PROPERTY_SETTINGS
@given(data=scenarios())
def test_random_valid_scenarios_load(module_base: Path, data: dict[str, Any]) -> None:
    s = parse(data, module_base)
    assert s.duration >= s.task.motion_time() > 0
    assert math.isfinite(s.duration)
    again = parse(yaml.safe_load(scenario_to_yaml(s)), module_base)
    assert again.spec_dict() == s.spec_dict()
    # Written as dynarm writes config files: YAML 1.2 numbers, so a string such as "0E0" is quoted.
    path = write(module_base, dump_yaml(data), "random.yaml")
    loaded = load_scenario(path)
    assert loaded.task == s.task and loaded.id == s.id and loaded.planner == s.planner


KNOWN_WORDS = [
    "name", "robot", "rate_hz", "task", "planner", "id", "type", "min_jerk", "circle",
    "figure_eight", "waypoints", "start", "goal", "duration", "center", "radius", "speed",
    "plane", "laps", "ramp_time", "points", "times", "hold_after", "initial_posture", "kp", "ik",
    "weights", "torque", "thrust", "case", "solver_options", "robot.yaml", "yz", "A", "pinv",
    "robot_file", "[key]",
]  # fmt: skip
scalars = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(),
    st.floats(),
    st.text(max_size=10),
    st.sampled_from(KNOWN_WORDS),
)
keys = st.one_of(st.sampled_from(KNOWN_WORDS), st.text(max_size=8), st.integers(), st.none())
junk = st.recursive(
    scalars,
    lambda children: st.one_of(
        st.lists(children, max_size=4), st.dictionaries(keys, children, max_size=5)
    ),
    max_leaves=25,
)


def check_loads_or_scenario_error(data: object, base_dir: Path) -> None:
    """Parsing ``data`` gives a Scenario or a one-line ScenarioError naming the file."""
    try:
        result = parse(data, base_dir, source="junk.yaml")
    except ScenarioError as exc:
        assert_one_line(str(exc), "junk.yaml")
    else:
        assert isinstance(result, Scenario)


@PROPERTY_SETTINGS
@given(data=junk)
def test_junk_never_crashes(module_base: Path, data: object) -> None:
    check_loads_or_scenario_error(data, module_base)


@st.composite
def mutated_scenarios(draw: st.DrawFn) -> dict[str, Any]:
    """A valid scenario with junk put at a random place (replaced value or added key)."""
    data = draw(scenarios())
    node: Any = data
    while True:
        if not isinstance(node, dict) or not node:
            break
        key = draw(st.sampled_from(sorted(node, key=str)))
        if not isinstance(node[key], dict) or draw(st.booleans()):
            if draw(st.booleans()):
                node[key] = draw(junk)
            else:
                node[draw(keys)] = draw(junk)
            break
        node = node[key]
    return data


@PROPERTY_SETTINGS
@given(data=mutated_scenarios())
@example(  # found by hypothesis in CI: a negative int key in a mapping of joint names
    data={**minimal(), "planner": {"initial_posture": {"0": 0, -2: None}}}
)
def test_mutated_scenarios_never_crash(module_base: Path, data: dict[str, Any]) -> None:
    check_loads_or_scenario_error(data, module_base)


@PROPERTY_SETTINGS
@given(text=st.one_of(st.text(max_size=200), st.binary(max_size=100)))
def test_random_file_content_never_crashes(module_base: Path, text: str | bytes) -> None:
    path = write(module_base, text, "junk.yaml")
    try:
        load_scenario(path)
    except ScenarioError as exc:
        assert_one_line(str(exc), str(path))


@PROPERTY_SETTINGS
@given(data=st.one_of(junk, mutated_scenarios()))
def test_junk_yaml_files_never_crash(module_base: Path, data: object) -> None:
    try:
        text = yaml.safe_dump(data)
    except yaml.YAMLError:  # e.g. a None key cannot be emitted in every position
        return
    path = write(module_base, text, "junk.yaml")
    try:
        load_scenario(path)
    except ScenarioError as exc:
        assert_one_line(str(exc), str(path))


# ----------------------------------------------------------------------------------------------
# issue #11 §4 defects: YAML 1.2 numbers, a robot directory without robot.yaml
# ----------------------------------------------------------------------------------------------

SCENARIO_WITH_RATE = (
    "robot: robot.yaml\n"
    "rate_hz: {rate}\n"
    "task: {{type: min_jerk, start: [0, 0, 0], goal: [0, 0, 1], duration: 1}}\n"
)


@pytest.mark.parametrize(
    ("rate", "expected"),
    [("1.0e3", 1000.0), ("1e3", 1000.0), ("2E+2", 200.0), ("5.e2", 500.0), ("0x3E8", 1000.0)],
)
def test_yaml12_numbers_are_numbers(base: Path, rate: str, expected: float) -> None:
    """Defect: PyYAML (YAML 1.1) reads ``1e3`` and ``1.0e3`` as strings; dynarm reads YAML 1.2."""
    s = load_scenario(write(base, SCENARIO_WITH_RATE.format(rate=rate)))
    assert s.rate_hz == expected


@pytest.mark.parametrize("rate", ["1.0e9", "1e9"])
def test_rate_1e9_gets_the_range_error(base: Path, rate: str) -> None:
    """Defect: ``rate_hz: 1.0e9`` was reported as "must be a number, got string"."""
    path = write(base, SCENARIO_WITH_RATE.format(rate=rate))
    with pytest.raises(ScenarioError, match=r"rate_hz: must be <= 100000, got 1000000000\.0$"):
        load_scenario(path)


def test_robot_directory_without_robot_yaml(base: Path) -> None:
    """Defect: a ``robot:`` naming a directory without robot.yaml said "file not found"."""
    (base / "arm").mkdir()
    expected = str((base / "arm").resolve())
    with pytest.raises(
        ScenarioError,
        match=r"^scen\.yaml: robot: " + re.escape(expected) + r" is a directory without "
        r"robot\.yaml \(allowed: a builtin robot name \(.*\), a robot YAML file or a directory "
        r"holding robot\.yaml, relative to ",
    ) as info:
        parse(minimal(robot="arm"), base)
    assert "file not found" not in str(info.value)
    assert_one_line(str(info.value), "scen.yaml")


def test_dotted_edits_are_the_one_way_to_edit(base: Path) -> None:
    s = parse(minimal(), base)
    edited = with_edits(s, {"rate_hz": 500, "task.goal.2": 2.0, "id.weights.thrust": 0.5})
    assert (edited.rate_hz, edited.task.goal[2], edited.weights_resolved()[1]) == (500.0, 2.0, 0.5)
    assert edited.source == s.source and edited.scenario_hash != s.scenario_hash
    assert with_edits(s, {"rate_hz": 1000}) is s
    assert apply_edits({"a": {"b": [1, 2]}}, {"a.b.1": 5}) == {"a": {"b": [1, 5]}}
    with pytest.raises(
        ScenarioError,
        match=r"^scen\.yaml \(CLI override\): rate_hz is a number, not a mapping, "
        r"so it has no key 'x'$",
    ):
        with_edits(s, {"rate_hz.x": 1})
    with pytest.raises(
        ScenarioError,
        match=r"^scen\.yaml \(sweep\): rate_hz: must be <= 100000, got 1000000000\.0$",
    ):
        with_edits(s, {"rate_hz": 1e9}, label=" (sweep)")
