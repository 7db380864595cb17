"""Tests of the one config loader and validation-error translator (``dynarm_cli.config``).

Every config file type (scenario, sweep, topic map, robot file, suite) is read by the same loader,
so the file-level rules are checked here once per file type: size bound, duplicate keys, YAML 1.2
numbers.
"""

from __future__ import annotations

import datetime
import hashlib
import math
import re
from collections.abc import Callable
from pathlib import Path
from typing import Annotated, Any, Literal

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator

from dynarm_cli.config import (
    MAX_YAML_BYTES,
    MAX_YAML_VALUES,
    ConfigLoader,
    PyConfigLoader,
    dump_yaml,
    fail,
    format_validation_error,
    parse_yaml,
    read_yaml,
    require_mapping,
)
from dynarm_cli.errors import DynarmError, RobotModelError, ScenarioError
from dynarm_cli.ingest.errors import TopicMapError
from dynarm_cli.ingest.topic_map import load_topic_map
from dynarm_cli.model.robot_spec import load_robot_spec
from dynarm_cli.pipeline.suite import load_suite
from dynarm_cli.resources import robots_dir, scenarios_dir
from dynarm_cli.scenario import load_scenario, parse_scenario, scenario_to_yaml
from dynarm_cli.sweep import SweepError, load_sweep


class ConfigTestError(DynarmError):
    """The error class handed to the loader in these tests."""


def write(directory: Path, text: str | bytes, name: str = "c.yaml") -> Path:
    path = directory / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def read(path: Path, **kwargs: Any) -> object:
    return read_yaml(path, kind="test", error=ConfigTestError, **kwargs).data


# ----------------------------------------------------------------------------------------------
# the loader
# ----------------------------------------------------------------------------------------------


def test_read_returns_data_text_and_hash_of_the_bytes(tmp_path: Path) -> None:
    raw = b"\xef\xbb\xbfa: 1\nb: [x, 2.5]\n"
    path = write(tmp_path, raw)
    doc = read_yaml(path, kind="test", error=ConfigTestError)
    assert doc.data == {"a": 1, "b": ["x", 2.5]}
    assert doc.text == "a: 1\nb: [x, 2.5]\n"
    assert doc.sha256 == hashlib.sha256(raw).hexdigest()
    assert doc.path == path and doc.source == str(path)


def test_loader_is_safe_and_uses_libyaml_where_available() -> None:
    assert issubclass(ConfigLoader, yaml.SafeLoader) or issubclass(
        ConfigLoader, getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    )
    if yaml.__with_libyaml__:
        assert issubclass(ConfigLoader, yaml.CSafeLoader)
    assert issubclass(PyConfigLoader, yaml.SafeLoader)


@pytest.mark.parametrize(
    ("setup", "pattern"),
    [
        (
            lambda d: d / "missing.yaml",
            r"missing\.yaml: file not found \(allowed: path to a test YAML",
        ),
        (lambda d: d, r": is a directory \(allowed: path to a test YAML file\)$"),
        (
            lambda d: write(d, "x", "plain.txt") / "c.yaml",
            r"c\.yaml: cannot read file: Not a directory$",
        ),
        (
            lambda d: write(d, b"a: \xff\n"),
            r"c\.yaml: not UTF-8 text \(invalid byte at offset 3\)$",
        ),
        (lambda d: write(d, "a: [1\n"), r"c\.yaml: not valid YAML: while parsing a flow sequence"),
        (lambda d: write(d, "\ta: 1\n"), r"not valid YAML: .*found character '\\t' that cannot"),
        (lambda d: write(d, "a: {b: 1, b: 2}\n"), r"not valid YAML: .*duplicate key 'b', line 1"),
        (lambda d: write(d, "a: !!python/name:os.system\n"), r"not valid YAML: .*constructor"),
    ],
    ids=["missing", "directory", "unreadable", "not-utf8", "syntax", "tab", "nested-dup", "tag"],
)
def test_file_error_branches(tmp_path: Path, setup: Callable[[Path], Path], pattern: str) -> None:
    path = setup(tmp_path)
    with pytest.raises(ConfigTestError, match=pattern) as info:
        read(path)
    message = str(info.value)
    assert message.startswith(f"{path}: ") and "\n" not in message


def test_size_bound(tmp_path: Path) -> None:
    assert MAX_YAML_BYTES == 4 * 1024 * 1024 and MAX_YAML_VALUES == 1_000_000
    path = write(tmp_path, "a: 1\n" + "#" * 20)
    assert read(path, max_bytes=25) == {"a": 1}
    with pytest.raises(
        ConfigTestError,
        match=r"c\.yaml: file is larger than the 24 bytes limit of a config file "
        r"\(allowed: a test YAML file of at most 24 bytes\)$",
    ):
        read(path, max_bytes=24)


def test_alias_bombs_and_recursive_aliases_are_rejected(tmp_path: Path) -> None:
    lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 7)]
    pattern = (
        r"c\.yaml: not valid YAML: its aliases \(\*name\) expand to more than 1000000 values, or "
        r"refer to themselves \(allowed: at most 1000000 values, no recursive alias\)$"
    )
    with pytest.raises(ConfigTestError, match=pattern):
        read(write(tmp_path, "\n".join(lines) + "\n"))
    small = read(write(tmp_path, "\n".join(lines[:5]) + "\n"))
    assert isinstance(small, dict) and len(small["a4"]) == 10
    with pytest.raises(ConfigTestError, match=pattern):
        read(write(tmp_path, "a: &a {b: *a}\n"))


def test_merge_keys_may_be_overridden(tmp_path: Path) -> None:
    text = "base: &b {x: 1, y: 2}\nitem:\n  <<: *b\n  y: 3\n"
    assert read(write(tmp_path, text)) == {"base": {"x": 1, "y": 2}, "item": {"x": 1, "y": 3}}


YAML12_NUMBERS: list[tuple[str, object]] = [
    ("1e9", 1e9),
    ("1.0e9", 1e9),
    ("-1E-3", -1e-3),
    ("2e+2", 200.0),
    (".5", 0.5),
    ("1.", 1.0),
    ("+2.5", 2.5),
    ("12", 12),
    ("-7", -7),
    ("010", 10),  # YAML 1.1: octal 8
    ("0o17", 15),
    ("0x1F", 31),
    ("-0x10", "-0x10"),  # YAML 1.2: hex has no sign
    ("1_000", "1_000"),  # YAML 1.1: 1000
    ("1:30", "1:30"),  # YAML 1.1: 90 (base 60)
    ("0b101", "0b101"),  # YAML 1.1: 5
    ("1e", "1e"),
    ("e9", "e9"),
    ("'1e9'", "1e9"),
    (".inf", math.inf),
    ("-.Inf", -math.inf),
    ("yes", True),  # YAML 1.1 booleans are kept
    ("~", None),
    ("2020-01-02", datetime.date(2020, 1, 2)),
]


@pytest.mark.parametrize(("text", "expected"), YAML12_NUMBERS)
@pytest.mark.parametrize("loader", [ConfigLoader, PyConfigLoader], ids=["default", "pure"])
def test_yaml12_numbers(text: str, expected: object, loader: type[yaml.SafeLoader]) -> None:
    value = yaml.load(f"v: {text}\n", Loader=loader)["v"]  # a SafeLoader subclass: safe
    assert value == expected and type(value) is type(expected)


def test_nan_and_long_integers() -> None:
    value = parse_yaml("v: .nan\n", "x.yaml", error=ConfigTestError)
    assert isinstance(value, dict) and math.isnan(value["v"])
    with pytest.raises(ConfigTestError, match=r"x\.yaml: not valid YAML: integer literal with too"):
        parse_yaml("v: " + "9" * 5000 + "\n", "x.yaml", error=ConfigTestError)


@pytest.mark.parametrize("text", ["1e3", "0o7", "1.", ".5", "1_000", "010", "yes", "null"])
def test_dump_quotes_strings_that_read_as_other_types(text: str) -> None:
    dumped = dump_yaml({"name": text})
    assert parse_yaml(dumped, "d", error=ConfigTestError) == {"name": text}
    assert yaml.safe_load(dumped) == {"name": text}


def test_scenario_name_that_looks_like_a_number_round_trips(tmp_path: Path) -> None:
    (tmp_path / "robot.yaml").write_text("name: r\n")
    data = {
        "name": "1e3",
        "robot": "robot.yaml",
        "task": {"type": "min_jerk", "start": [0, 0, 0], "goal": [0, 0, 1], "duration": 1},
    }
    s = parse_scenario(data, "s.yaml", tmp_path)
    again = load_scenario(write(tmp_path, scenario_to_yaml(s), "s.yaml"))
    assert again.name == "1e3"


# ----------------------------------------------------------------------------------------------
# the same rules for every config file type
# ----------------------------------------------------------------------------------------------

ROBOT_TEXT = (robots_dir() / "dynarm3" / "robot.yaml").read_text()
FIG5 = scenarios_dir() / "fig5_case_C.yaml"

Loader = Callable[[Path], object]
FILE_TYPES: list[tuple[str, Loader, type[DynarmError], str]] = [
    ("scenario", load_scenario, ScenarioError, FIG5.read_text()),
    ("sweep", load_sweep, SweepError, f"name: sw\nbase: {FIG5}\naxes: {{task.duration: [1.0]}}\n"),
    ("topic map", load_topic_map, TopicMapError, "name: m\ntopics: [{topic: a, use: false}]\n"),
    ("robot", load_robot_spec, RobotModelError, ROBOT_TEXT),
    ("suite", load_suite, ScenarioError, f"name: s\nruns: [{{scenario: {FIG5}, mode: plan}}]\n"),
]
FILE_TYPE_IDS = [f[0] for f in FILE_TYPES]


@pytest.mark.parametrize(("kind", "load", "error", "text"), FILE_TYPES, ids=FILE_TYPE_IDS)
def test_every_file_type_loads_and_rejects_duplicate_keys_the_same_way(
    tmp_path: Path, kind: str, load: Loader, error: type[DynarmError], text: str
) -> None:
    if kind == "robot":
        (tmp_path / "dynarm3.urdf").write_text(
            (robots_dir() / "dynarm3" / "dynarm3.urdf").read_text()
        )
    load(write(tmp_path, text))  # valid as written
    lines = text.count("\n")
    path = write(tmp_path, text + "name: again\n")
    pattern = (
        rf"^{re.escape(str(path))}: not valid YAML: while constructing a mapping: found duplicate "
        rf"key 'name', line {lines + 1}, column 1$"
    )
    with pytest.raises(error, match=pattern):
        load(path)


@pytest.mark.parametrize(("kind", "load", "error", "text"), FILE_TYPES, ids=FILE_TYPE_IDS)
def test_every_file_type_has_the_size_bound(
    tmp_path: Path, kind: str, load: Loader, error: type[DynarmError], text: str
) -> None:
    path = write(tmp_path, text + "#" * MAX_YAML_BYTES)
    with pytest.raises(
        error,
        match=rf"^{re.escape(str(path))}: file is larger than the 4 MiB limit of a config file "
        rf"\(allowed: a {kind} YAML file of at most 4194304 bytes\)$",
    ):
        load(path)


@pytest.mark.parametrize(("kind", "load", "error", "text"), FILE_TYPES, ids=FILE_TYPE_IDS)
def test_every_file_type_names_a_missing_file_the_same_way(
    tmp_path: Path, kind: str, load: Loader, error: type[DynarmError], text: str
) -> None:
    path = tmp_path / "none.yaml"
    with pytest.raises(
        error, match=rf"^{re.escape(str(path))}: file not found \(allowed: path to a {kind} YAML"
    ):
        load(path)


def test_yaml12_numbers_in_topic_map_and_robot_file(tmp_path: Path) -> None:
    tmap = write(
        tmp_path,
        "name: m\ntopics: [{topic: a, fields: {data: {quantity: solve_time, scale: 1e-6}}}]\n",
    )
    assert load_topic_map(tmap).topics[0].fields["data"].scale == 1e-6
    (tmp_path / "dynarm3.urdf").write_text((robots_dir() / "dynarm3" / "dynarm3.urdf").read_text())
    robot = write(tmp_path, ROBOT_TEXT.replace("thrust_max: 38", "thrust_max: 3.8e1", 1), "r.yaml")
    assert load_robot_spec(robot).rotors[0].thrust_max == 38.0


# ----------------------------------------------------------------------------------------------
# suite files
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "pattern"),
    [
        ("", r"file is empty \(allowed: a YAML mapping with keys name, runs\)$"),
        ("- 1\n", r"top level must be a mapping of keys to values, got a list of 1 item"),
        ("name: s\n", r"runs: required key is missing \(allowed: list of runs"),
        ("name: s\nruns: []\n", r"runs: must not be empty"),
        ("name: a b\nruns: [{scenario: x.yaml, mode: plan}]\n", r"name: invalid characters in"),
        (
            "name: s\nruns: [{scenario: x.yaml, mode: fly}]\n",
            r"runs\[0\]\(x\.yaml\)\.mode: invalid value 'fly' \(allowed: plan, simulate\)$",
        ),
        (
            "name: s\nruns: [{scenario: x.yaml, mode: plan, ctrl: separated}]\n",
            r"runs\[0\]\(x\.yaml\)\.ctrl: unknown key \(allowed: scenario, mode, controller, set, "
            r"label\)$",
        ),
        (
            "name: s\nruns: [{scenario: x.yaml, mode: simulate, controller: pid}]\n",
            r"controller: invalid value 'pid' \(allowed: integrated, separated, quasi_static\)$",
        ),
        ("name: s\nruns: [{scenario: nope.yaml, mode: plan}]\n", r"nope\.yaml: file not found"),
        (
            "name: s\nruns: [{scenario: x.yaml, mode: plan, label: 'a b'}]\n",
            r"runs\[0\]\(x\.yaml\)\.label: .*\[A-Za-z0-9_\.-\]\+",
        ),
        (
            "name: s\nruns: [{scenario: x.yaml, mode: plan, set: [1]}]\n",
            r"runs\[0\]\(x\.yaml\)\.set: .*mapping of dotted scenario keys",
        ),
    ],
)
def test_suite_errors(tmp_path: Path, text: str, pattern: str) -> None:
    path = write(tmp_path, text, "suite.yaml")
    with pytest.raises(ScenarioError, match=pattern) as info:
        load_suite(path)
    assert "\n" not in str(info.value)


def test_suite_scenarios_relative_to_the_suite(tmp_path: Path) -> None:
    (tmp_path / "sub").mkdir()
    write(tmp_path / "sub", FIG5.read_text().replace("robot: dynarm3", "robot: dynarm3"), "f.yaml")
    name, runs = load_suite(
        write(
            tmp_path,
            "name: s\nruns: [{scenario: sub/f.yaml, mode: simulate, controller: separated}]\n",
            "suite.yaml",
        )
    )
    assert name == "s" and runs[0].folder == "00_fig5_case_C_simulate_separated"
    assert runs[0].scenario.sim.controller == "separated"


def test_suite_run_sets_scenario_keys_and_labels_its_folder(tmp_path: Path) -> None:
    """``set`` edits the scenario as a sweep's ``set`` does; ``label`` names the folder."""
    write(tmp_path, FIG5.read_text(), "f.yaml")
    text = (
        "name: s\nruns:\n  - {scenario: f.yaml, mode: simulate, set: {task.duration: 0.5, "
        "sim.controller: separated}, label: short}\n  - {scenario: f.yaml, mode: plan}\n"
    )
    _, runs = load_suite(write(tmp_path, text, "suite.yaml"))
    assert runs[0].folder == "00_fig5_case_C_simulate_short"
    assert runs[0].scenario.task.duration == 0.5
    assert runs[0].scenario.sim.controller == "separated"
    assert runs[1].folder == "01_fig5_case_C_plan" and runs[1].scenario.task.duration != 0.5


def test_suite_run_with_a_bad_set_names_the_suite_run(tmp_path: Path) -> None:
    write(tmp_path, FIG5.read_text(), "f.yaml")
    path = write(
        tmp_path, "name: s\nruns: [{scenario: f.yaml, mode: plan, set: {task.nope: 1}}]\n", "s.yaml"
    )
    with pytest.raises(
        ScenarioError, match=r"f\.yaml \(set by .*s\.yaml runs\[0\]\).*nope"
    ) as info:
        load_suite(path)
    assert "\n" not in str(info.value)


# ----------------------------------------------------------------------------------------------
# the translator
# ----------------------------------------------------------------------------------------------


class Leaf(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: Literal["leaf"] = "leaf"
    flag: bool = Field(default=False, description="true or false")
    ratio: float = Field(default=1.0, description="a number")
    tags: list[str] = Field(default_factory=list, max_length=2, description="up to 2 tags")

    @field_validator("ratio")
    @classmethod
    def _not_seven(cls, value: float) -> float:
        if value == 7:
            raise ValueError("seven is not allowed (allowed: anything else)")
        return value


class Other(BaseModel):
    model_config = ConfigDict(extra="forbid")
    kind: Literal["other"]


class Root(BaseModel):
    model_config = ConfigDict(extra="forbid")
    name: str = Field(description="a name")
    items: list[Leaf] = Field(default_factory=list, description="list of leaves")
    by_key: dict[str, Annotated[Leaf, Field(description="a leaf")]] = Field(
        default_factory=dict, alias="map", description="mapping"
    )
    pick: Annotated[Leaf | Other, Field(discriminator="kind")] | None = None
    count: int = Field(default=0, ge=0, le=10, description="integer 0..10")


def translate(data: object) -> str:
    try:
        Root.model_validate(data)
    except ValidationError as exc:
        return format_validation_error("r.yaml", exc, Root, data=data, label_key="kind")
    raise AssertionError("valid")


@pytest.mark.parametrize(
    ("data", "expected"),
    [
        (
            {"name": "x", "nam": 1},
            "r.yaml: nam: unknown key (allowed: name, items, map, pick, count)",
        ),
        ({}, "r.yaml: name: required key is missing (allowed: a name)"),
        ({"name": 1}, "r.yaml: name: must be a string, got 1 (allowed: a name)"),
        (
            {"name": "x", "items": [{"kind": "leaf", "flag": "maybe"}]},
            "r.yaml: items[0](leaf).flag: must be true or false, got string 'maybe' (allowed: "
            "true or false)",
        ),
        (
            {"name": "x", "map": {"a": {"ratio": "big"}}},
            "r.yaml: map.a.ratio: must be a number, got string 'big' (allowed: a number)",
        ),
        (
            {"name": "x", "map": {"a": {"ratio": 7}}},
            "r.yaml: map.a.ratio: seven is not allowed (allowed: anything else)",
        ),
        (
            {"name": "x", "map": {"a": {"zz": 7}}},
            "r.yaml: map.a.zz: unknown key (allowed: kind, flag, ratio, tags)",
        ),
        (
            {"name": "x", "items": [{"tags": ["a", "b", "c"]}]},
            "r.yaml: items[0].tags: must have at most 2 item(s), got 3 (allowed: up to 2 tags)",
        ),
        (
            {"name": "x", "pick": {"kind": "third"}},
            "r.yaml: pick.kind: unknown pick kind 'third' (allowed: leaf, other)",
        ),
        (
            {"name": "x", "pick": {}},
            "r.yaml: pick.kind: required key is missing (allowed: leaf, other)",
        ),
        (
            {"name": "x", "pick": {"kind": "other", "flag": True}},
            "r.yaml: pick.flag: unknown key (allowed: kind)",
        ),
        ({"name": "x", "count": 11}, "r.yaml: count: must be <= 10, got 11"),
        (
            {"name": "x", "map": {"a": 3}},
            "r.yaml: map.a: must be a mapping, got 3 (allowed: a leaf)",
        ),
        (
            {"name": "x", "count": 1.5},
            "r.yaml: count: must be an integer, got 1.5 (allowed: integer 0..10)",
        ),
        (
            {"name": "x", "items": {}},
            "r.yaml: items: must be a list, got a mapping with 0 key(s) (allowed: list of leaves)",
        ),
        (
            {"name": "x", "map": []},
            "r.yaml: map: must be a mapping, got a list of 0 item(s) (allowed: mapping)",
        ),
        (
            {"name": "x", "count": -1, "items": 3, "map": 3, "pick": 3},
            "r.yaml: items: must be a list, got 3 (allowed: list of leaves); map: must be a "
            "mapping, got 3 (allowed: mapping); pick: must be a mapping, got 3; ... and 1 more "
            "error(s)",
        ),
        ({"name": "x\ny", 5: 1}, "r.yaml: [5]: unknown key"),
    ],
)
def test_translator_branches(data: object, expected: str) -> None:
    assert translate(data).startswith(expected)


def test_translator_reports_unknown_keys_first_and_custom_errors_verbatim() -> None:
    message = translate({"items": [], "nam": "x"})
    assert message.startswith("r.yaml: nam: unknown key (allowed: ")
    assert message.endswith("; name: required key is missing (allowed: a name)")

    class Checked(BaseModel):
        a: int

        @field_validator("a")
        @classmethod
        def _custom(cls, value: int) -> int:
            raise fail("a: must be even {with braces}")

    with pytest.raises(ValidationError) as info:
        Checked.model_validate({"a": 1})
    assert format_validation_error("c.yaml", info.value, Checked) == (
        "c.yaml: a: a: must be even {with braces}"
    )


def test_require_mapping_branches() -> None:
    assert require_mapping({"a": 1}, "r.yaml", Root, error=ConfigTestError) == {"a": 1}
    with pytest.raises(ConfigTestError, match=r"^r\.yaml: file is empty \(allowed: only this\)$"):
        require_mapping(None, "r.yaml", Root, error=ConfigTestError, empty_hint="only this")
    with pytest.raises(
        ConfigTestError,
        match=r"^r\.yaml: top level must be a mapping of keys to "
        r"values, got string 'x' \(allowed: keys name, items, map, pick, count\)$",
    ):
        require_mapping("x", "r.yaml", Root, error=ConfigTestError)


# ----------------------------------------------------------------------------------------------
# round trip of the dumper and the loader (hypothesis)
# ----------------------------------------------------------------------------------------------

PLAIN_DATA = st.recursive(
    st.none()
    | st.booleans()
    | st.integers(min_value=-(10**30), max_value=10**30)
    | st.floats(allow_nan=False)
    | st.text(max_size=12)
    | st.sampled_from(["1e3", "1.", ".5", "0o17", "0x1F", "+1", "-.inf", ".NaN", "010", "1_0"]),
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(PLAIN_DATA)
def test_dump_then_parse_gives_the_same_data(data: object) -> None:
    """Whatever :func:`dump_yaml` writes, :func:`parse_yaml` reads back as the same data."""
    text = dump_yaml({"v": data})
    assert parse_yaml(text, "d.yaml", error=ConfigTestError) == {"v": data}
