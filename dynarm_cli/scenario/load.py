"""Reading a scenario: from a file, from parsed data, the embedded default; its canonical YAML.

Files are read by the one config loader (:func:`dynarm_cli.config.read_yaml`: size bound, UTF-8,
duplicate keys rejected, YAML 1.2 numbers) and validated by :class:`~.schema.ScenarioSpec`; every
failure is a :class:`~dynarm_cli.errors.ScenarioError` with one line
``<file>: <dotted.key>: <what is wrong> (allowed: <what is allowed>)``.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from dynarm_cli.config import (
    allowed_keys,
    dump_yaml,
    name_from_source,
    one_line,
    read_yaml,
    require_mapping,
    validate_model,
)
from dynarm_cli.errors import ScenarioError
from dynarm_cli.resources import default_scenario_file
from dynarm_cli.scenario.robots import resolve_robot_file, robot_not_found_message
from dynarm_cli.scenario.schema import DERIVED_KEYS, Scenario, ScenarioSpec, spec_keys

__all__ = [
    "build_scenario",
    "default_scenario",
    "load_scenario",
    "parse_scenario",
    "scenario_to_yaml",
]

_EMPTY_HINT = "a YAML mapping with at least the keys robot and task"


def _error(source: str, message: str) -> ScenarioError:
    """A :class:`ScenarioError` with a one-line ``<source>: <message>``."""
    return ScenarioError(one_line(f"{source}: {message}"))


def _spec_yaml(spec: ScenarioSpec) -> str:
    """Canonical YAML of the user-facing keys of ``spec`` (all defaults written out)."""
    return dump_yaml(spec.model_dump(mode="json", include=spec_keys(spec)))


def build_scenario(
    data: object,
    source: str,
    base_dir: Path,
    *,
    source_text: str | None,
    scenario_hash: str | None,
) -> Scenario:
    """Validate ``data`` and attach the provenance fields (text and hash default to canonical).

    Raises:
        ScenarioError: any invalid key or value, or the robot cannot be found (one line).
    """
    mapping = require_mapping(
        data, source, ScenarioSpec, error=ScenarioError, empty_hint=_EMPTY_HINT
    )
    for key in mapping:
        if key in DERIVED_KEYS:
            raise _error(source, f"{key}: unknown key (allowed: {allowed_keys(ScenarioSpec)})")
    fields = dict(mapping)
    fields.setdefault("name", name_from_source(source, "scenario"))
    spec = validate_model(ScenarioSpec, fields, source, error=ScenarioError)

    base_dir = base_dir.resolve()
    robot_file = resolve_robot_file(spec.robot, base_dir)
    if robot_file is None:
        raise _error(source, robot_not_found_message(spec.robot, base_dir))

    canonical = _spec_yaml(spec)
    return Scenario(
        **dict(spec),
        robot_file=robot_file,
        source=source,
        base_dir=base_dir,
        source_text=canonical if source_text is None else source_text,
        scenario_hash=(
            hashlib.sha256(canonical.encode()).hexdigest()
            if scenario_hash is None
            else scenario_hash
        ),
    )


def parse_scenario(data: object, source: str, base_dir: Path) -> Scenario:
    """Validate an already-parsed YAML document.

    Args:
        data: the parsed document (should be a mapping).
        source: names the file in error messages (e.g. ``"scen.yaml"``); its stem is the default
            scenario name.
        base_dir: directory a relative ``robot`` path is resolved against.

    Raises:
        ScenarioError: on any invalid key or value (one-line message).
    """
    return build_scenario(data, source, base_dir, source_text=None, scenario_hash=None)


def load_scenario(path: Path) -> Scenario:
    """Read, parse and validate a scenario YAML file.

    The scenario's ``scenario_hash`` is the sha256 of the file bytes, ``source_text`` the decoded
    text, and relative robot paths resolve against the file's directory.

    Raises:
        ScenarioError: file missing or unreadable, too large, not UTF-8, not valid YAML, or
            invalid content.
    """
    doc = read_yaml(Path(path), kind="scenario", error=ScenarioError)
    return build_scenario(
        doc.data,
        doc.source,
        doc.path.resolve().parent,
        source_text=doc.text,
        scenario_hash=doc.sha256,
    )


def default_scenario() -> Scenario:
    """The embedded default: the paper's Fig. 5/6 min-jerk swing-up on dynarm3, case C.

    Read from the package's ``data/default_scenario.yaml`` with ``base_dir`` = that folder; its
    ``scenario_hash`` is the sha256 of its canonical YAML (:func:`scenario_to_yaml`).
    """
    doc = read_yaml(default_scenario_file(), kind="scenario", error=ScenarioError)
    return build_scenario(
        doc.data, doc.source, doc.path.parent, source_text=doc.text, scenario_hash=None
    )


def scenario_to_yaml(s: ScenarioSpec) -> str:
    """Canonical YAML of a validated scenario: every key, defaults included, in schema order.

    Parsing the result (with the same ``base_dir``) gives back an equal scenario specification.
    Provenance fields (``robot_file``, ``source``, hash ...) are not part of it.
    """
    return _spec_yaml(s)
