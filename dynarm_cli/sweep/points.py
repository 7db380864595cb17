"""Expand a sweep into points, each a complete, validated scenario with a stable id.

A point's id is the first 12 hex digits of the sha256 of its varied values (canonical JSON, keys
sorted, numbers as floats), so it does not depend on the order of the axes in the file or on the
other points: re-running a sweep finds the outputs of the points it already finished
(``<out>/points/<id>/``).

Every point's scenario is validated up front — the schema (:func:`~dynarm_cli.scenario.parse_scenario`)
and the robot-dependent checks of the pipeline (joint and rotor names, list lengths, the QP backend,
the trajectory) — so a wrong dotted path or value fails before anything runs, naming the axis.
"""

from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from dynarm_cli.errors import DynarmError
from dynarm_cli.scenario import Scenario, WeightSpec, load_scenario, parse_scenario, set_dotted
from dynarm_cli.sweep.errors import SweepError
from dynarm_cli.sweep.spec import Sweep

__all__ = [
    "ID_LENGTH",
    "SweepPoint",
    "canonical_json",
    "expand_points",
    "expand_values",
    "point_id",
    "set_dotted",
    "task_hash",
]

#: Hex digits of a point id.
ID_LENGTH = 12
#: Placeholder source used while validating, stripped from the scenario's error messages.
_CHECK_SOURCE = "<sweep point>"


@dataclass(frozen=True)
class SweepPoint:
    """One point of a sweep.

    Attributes:
        index: position in the expansion order (0-based); rows of the table follow it.
        point_id: stable id (see the module docstring).
        values: dotted key -> value of every axis, in axis order.
        spec: the point's scenario file data (base + ``set`` + ``values``), ready for
            :func:`~dynarm_cli.scenario.parse_scenario`.
        scenario_hash: sha256 of the point scenario's canonical YAML.
        w1: the resolved torque weight W1 when it is one number for every joint, else ``None``.
        w2: the resolved thrust weight W2 when it is one number for every rotor, else ``None``.
        robot_file: the point's robot description file.
        task_hash: :func:`task_hash` of the point; finished outputs are reused only when their
            ``point.json`` records the same hash.
    """

    index: int
    point_id: str
    values: dict[str, Any]
    spec: dict[str, Any]
    scenario_hash: str
    w1: float | None
    w2: float | None
    robot_file: Path
    task_hash: str

    def label(self) -> str:
        """``key=value, …`` of the varied values (for messages and reports)."""
        return ", ".join(f"{k}={_short(v)}" for k, v in self.values.items())


def _short(value: Any) -> str:
    """Compact text of a value."""
    text = json.dumps(value, separators=(",", ":")) if not isinstance(value, str) else value
    return text if len(text) <= 40 else text[:37] + "..."


def _canonical(value: Any) -> Any:
    """Numbers as floats (``1`` and ``1.0`` give the same id); containers recursively."""
    if isinstance(value, bool) or value is None or isinstance(value, str):
        return value
    if isinstance(value, (int, float)):
        return float(value)
    if isinstance(value, Mapping):
        return {str(k): _canonical(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_canonical(v) for v in value]
    return value


def canonical_json(value: Any) -> str:
    """Canonical JSON of plain data: sorted keys, no spaces, numbers as floats (repr)."""
    return json.dumps(_canonical(value), sort_keys=True, separators=(",", ":"), allow_nan=False)


def point_id(values: Mapping[str, Any]) -> str:
    """The stable id of a point with varied ``values`` (:data:`ID_LENGTH` hex digits)."""
    return hashlib.sha256(canonical_json(dict(values)).encode("utf-8")).hexdigest()[:ID_LENGTH]


def task_hash(scenario_hash: str, mode: str, robot_file: Path) -> str:
    """sha256 hex of a point's scenario hash, its mode and the bytes of its robot file."""
    h = hashlib.sha256()
    h.update(scenario_hash.encode())
    h.update(b"\0" + mode.encode() + b"\0")
    try:
        h.update(Path(robot_file).read_bytes())
    except OSError:
        h.update(b"<unreadable robot file>")
    return h.hexdigest()


def expand_values(sweep: Sweep) -> list[dict[str, Any]]:
    """The varied values of every point, in expansion order (see :mod:`dynarm_cli.sweep.spec`)."""
    spec = sweep.spec
    expanded = {key: axis.expand(key, spec.seed) for key, axis in spec.axes.items()}
    factors: list[list[dict[str, Any]]] = []
    zip_keys = [k for k, a in spec.axes.items() if a.kind != "grid"]
    zip_placed = False
    for key, axis in spec.axes.items():
        if spec.combine == "zip" and axis.kind != "grid":
            if zip_placed:
                continue
            zip_placed = True
            columns = [expanded[k] for k in zip_keys]
            factors.append(
                [dict(zip(zip_keys, row, strict=True)) for row in zip(*columns, strict=True)]
            )
        else:
            factors.append([{key: v} for v in expanded[key]])
    points: list[dict[str, Any]] = []
    for combo in itertools.product(*factors):
        merged: dict[str, Any] = {}
        for part in combo:
            merged.update(part)
        points.append({k: merged[k] for k in spec.axes})
    return points


def _scenario_message(exc: DynarmError, source: str) -> str:
    """The message of a scenario/pipeline error without its source prefix."""
    text = str(exc)
    for prefix in (f"{source} (CLI override): ", f"{source}: "):
        if text.startswith(prefix):
            return text[len(prefix) :]
    return text


def _apply(base: dict[str, Any], where: str, key: str, value: Any, sweep: Sweep) -> None:
    """``set_dotted`` with the failure as a :class:`SweepError` naming ``where``."""
    try:
        set_dotted(base, key, value)
    except KeyError as exc:
        raise SweepError(f"{sweep.source}: {where}: {exc.args[0]}") from None


def _parse(spec: dict[str, Any], base_dir: Path) -> Scenario:
    """Validate a point's scenario data with the placeholder source."""
    return parse_scenario(spec, _CHECK_SOURCE, base_dir)


def _uniform(weight: WeightSpec) -> float | None:
    """A weight diagonal given as one number (or a list / mapping of equal numbers), else None."""
    if isinstance(weight, (int, float)):
        return float(weight)
    values = list(weight.values()) if isinstance(weight, Mapping) else list(weight)
    if values and all(math.isclose(v, values[0], rel_tol=0.0, abs_tol=0.0) for v in values):
        return float(values[0])
    return None


def _deep_check(s: Scenario, mode: str) -> None:
    """The pipeline's robot-dependent checks (names, lengths, solver, trajectory; fixed or
    floating base); no run."""
    from dynarm_cli.pipeline.runs import prepare_run

    prepare_run(s, mode)


def _with_values(base: dict[str, Any], values: Mapping[str, Any], sweep: Sweep) -> dict[str, Any]:
    """A copy of the scenario data ``base`` with the axis ``values`` set."""
    data = copy.deepcopy(base)
    for key, value in values.items():
        _apply(data, f"axes.{key}", key, value, sweep)
    return data


def _checked(data: dict[str, Any], base_dir: Path, deep_mode: str | None) -> Scenario:
    """The scenario of a point's data, validated; with ``deep_mode`` (``"plan"`` or
    ``"simulate"``) also through the pipeline's robot-dependent checks of that mode."""
    s = _parse(data, base_dir)
    if deep_mode is not None:
        _deep_check(s, deep_mode)
    return s


def _blame(
    sweep: Sweep, base: dict[str, Any], base_dir: Path, values: Mapping[str, Any], deep: bool
) -> None:
    """Raise a :class:`SweepError` naming the axis when one varied value is invalid on its own."""
    for key, value in values.items():
        data = _with_values(base, {key: value}, sweep)
        try:
            _checked(data, base_dir, sweep.mode if deep else None)
        except DynarmError as exc:
            inner = _scenario_message(exc, _CHECK_SOURCE)
            if inner.startswith(f"{key}: "):
                inner = inner[len(key) + 2 :]
            what = "" if "unknown key" in inner else f"value {_short(value)}: "
            raise SweepError(f"{sweep.source}: axes.{key}: {what}{inner}") from None


def expand_points(sweep: Sweep, *, deep_check: bool = True) -> list[SweepPoint]:
    """All points of ``sweep``, validated, in expansion order.

    Each point's scenario is the base scenario with ``set`` and the point's values applied and
    ``name`` = ``<sweep name>.<point id>`` (unless ``name`` is varied).

    Args:
        sweep: a loaded sweep.
        deep_check: also run the pipeline's robot-dependent checks for every point (about 15 ms
            per point); otherwise only the scenario schema is checked.

    Raises:
        SweepError: the base scenario is invalid, a ``set`` or axis key is not a scenario key or
            gives an invalid value (the message names ``axes.<key>`` and the value), a
            combination of values is invalid (the message names the point), or two points have
            the same values.
    """
    try:
        base_scenario = load_scenario(sweep.base_path)
    except DynarmError as exc:
        raise SweepError(f"{sweep.source}: base: {exc}") from None
    base = base_scenario.spec_dict()
    base.pop("expect", None)  # bounds do not change a run: not part of a point (its hash)
    base_dir = base_scenario.base_dir
    for key, value in sweep.spec.overrides.items():
        _apply(base, f"set.{key}", key, value, sweep)
        try:
            _parse(copy.deepcopy(base), base_dir)
        except DynarmError as exc:
            inner = _scenario_message(exc, _CHECK_SOURCE)
            raise SweepError(f"{sweep.source}: set.{key}: {inner}") from None
    all_values = expand_values(sweep)
    points: list[SweepPoint] = []
    seen: dict[str, int] = {}
    for index, values in enumerate(all_values):
        pid = point_id(values)
        if pid in seen:
            raise SweepError(
                f"{sweep.source}: axes: points {seen[pid]} and {index} have the same values "
                f"({', '.join(f'{k}={_short(v)}' for k, v in values.items())}) "
                f"(allowed: distinct values per axis)"
            )
        seen[pid] = index
        data = _with_values(base, values, sweep)
        if "name" not in values:
            data["name"] = f"{sweep.name}.{pid}"
        try:
            s = _checked(data, base_dir, sweep.mode if deep_check else None)
        except DynarmError as exc:
            _blame(sweep, base, base_dir, values, deep_check)
            label = ", ".join(f"{k}={_short(v)}" for k, v in values.items())
            inner = _scenario_message(exc, _CHECK_SOURCE)
            raise SweepError(f"{sweep.source}: point {index} ({label}): {inner}") from None
        w1, w2 = s.weights_resolved()
        points.append(
            SweepPoint(
                index=index,
                point_id=pid,
                values=values,
                spec=s.spec_dict(),
                scenario_hash=s.scenario_hash,
                w1=_uniform(w1),
                w2=_uniform(w2),
                robot_file=s.robot_file,
                task_hash=task_hash(s.scenario_hash, sweep.mode, s.robot_file),
            )
        )
    return points
