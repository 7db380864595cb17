"""The one way to edit a scenario: dotted-key edits of its data, then re-validation.

``with_overrides`` (the CLI's ``--solver``, ``--case``, ``--form``, ``--controller``, a suite's
``controller``) and the sweep's ``set`` and axes (:mod:`dynarm_cli.sweep.points`) all edit the
scenario's file-level data with :func:`set_dotted` and validate the result again.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from dynarm_cli.config import one_line
from dynarm_cli.errors import ScenarioError
from dynarm_cli.scenario.load import build_scenario
from dynarm_cli.scenario.schema import Scenario

__all__ = ["apply_edits", "set_dotted", "with_edits", "with_overrides"]

CLI_OVERRIDE = " (CLI override)"
"""Appended to the scenario's source in the messages of an invalid override."""


def _kind(value: Any) -> str:
    """``a number``, ``a string`` …"""
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, (int, float)):
        return "a number"
    if isinstance(value, str):
        return "a string"
    return f"a {type(value).__name__}"


def set_dotted(data: dict[str, Any], key: str, value: Any) -> None:
    """Set ``data[a][b][c] = value`` for ``key = "a.b.c"`` (in place; ``value`` is copied).

    Integer parts index lists (``task.start.2``). A missing or ``null`` intermediate becomes an
    empty mapping (the scenario validation reports a key that does not exist).

    Raises:
        KeyError: a part cannot be followed; the message names the prefix and the reason.
    """
    parts = key.split(".")
    cur: Any = data
    for depth, part in enumerate(parts):
        last = depth == len(parts) - 1
        prefix = ".".join(parts[:depth]) or "(top level)"
        if isinstance(cur, list):
            if not part.isdigit():
                raise KeyError(f"{prefix} is a list, so {part!r} must be an index")
            index = int(part)
            if index >= len(cur):
                raise KeyError(f"{prefix} has {len(cur)} item(s), index {index} is out of range")
            if last:
                cur[index] = copy.deepcopy(value)
            else:
                cur = cur[index]
            continue
        if not isinstance(cur, dict):
            raise KeyError(f"{prefix} is {_kind(cur)}, not a mapping, so it has no key {part!r}")
        if last:
            cur[part] = copy.deepcopy(value)
        else:
            if cur.get(part) is None:
                cur[part] = {}
            cur = cur[part]


def apply_edits(data: Mapping[str, Any], edits: Mapping[str, Any]) -> dict[str, Any]:
    """A deep copy of ``data`` with every ``dotted.key -> value`` of ``edits`` set, in order.

    Raises:
        KeyError: see :func:`set_dotted`.
    """
    out = copy.deepcopy(dict(data))
    for key, value in edits.items():
        set_dotted(out, key, value)
    return out


def with_edits(s: Scenario, edits: Mapping[str, Any], *, label: str = CLI_OVERRIDE) -> Scenario:
    """``s`` with the dotted-key ``edits`` applied, re-validated; ``s`` itself if nothing changed.

    When anything changes, ``scenario_hash`` becomes the sha256 of the canonical YAML of the
    result; ``source_text`` keeps the original file text.

    Raises:
        ScenarioError: an edit is invalid; the message names ``<source><label>``.
    """
    source = f"{s.source}{label}"
    try:
        data = apply_edits(s.spec_dict(), edits)
    except KeyError as exc:
        raise ScenarioError(one_line(f"{source}: {exc.args[0]}")) from None
    result = build_scenario(data, source, s.base_dir, source_text=s.source_text, scenario_hash=None)
    if result.spec_dict() == s.spec_dict():
        return s
    return result.model_copy(update={"source": s.source})


def with_overrides(
    s: Scenario,
    *,
    solver: str | None = None,
    case: str | None = None,
    form: str | None = None,
    controller: str | None = None,
) -> Scenario:
    """Apply CLI overrides of ``id.solver``, ``id.case``, ``id.form``, ``sim.controller``.

    The result is re-validated (:func:`with_edits`). A ``case`` given on the command line replaces
    explicit ``id.weights`` from the file (the CLI is the more specific request).

    Raises:
        ScenarioError: an override value is invalid; the message names ``<source> (CLI override)``.
    """
    edits: dict[str, Any] = {}
    if solver is not None:
        edits["id.solver"] = solver
    if form is not None:
        edits["id.form"] = form
    if case is not None:
        edits["id.case"] = case
        edits["id.weights"] = None
    if controller is not None:
        edits["sim.controller"] = controller
    return with_edits(s, edits) if edits else s
