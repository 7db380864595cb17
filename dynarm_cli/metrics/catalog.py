"""The named metrics of a run summary: what ``expect:`` may bound and a baseline compares.

A metric is a numeric leaf of :class:`~dynarm_cli.metrics.summary.RunSummary`, named by its
dotted path in ``summary.json`` — the same name as its column in the sweep table
(``tracking.ee_pos_error_max``, ``joints.joint1_pitch.peak_abs_tau``,
``tracking.ee_pos_error_max_xyz.2``, ``saturation.thrust.command``) — plus the table's
``derived.*`` columns. The catalogue is read off the dataclasses' type hints, so a field added to
the schema is a metric at once. Per-joint and per-rotor metrics are templates
(``joints.<joint>.peak_abs_tau``) made concrete with the robot's names; a pattern may put a glob
(``*``, ``?``, ``[…]``) in the joint or rotor name only (``rotors.*.steps_at_max``).

Left out: text and flags (``kind``, ``settings``, ``complete``), ``summary_version``, the
``status_counts`` mapping and the ``analysis`` section of ``dynarm analyze``.
"""

from __future__ import annotations

import dataclasses
import difflib
import fnmatch
import functools
import re
import types
from collections.abc import Callable, Iterable, Sequence
from typing import Any, Union, get_args, get_origin, get_type_hints

from dynarm_cli.metrics.summary import RunSummary

__all__ = [
    "DERIVED_METRICS",
    "JOINT",
    "ROTOR",
    "MetricPatternError",
    "check_template",
    "expand_pattern",
    "is_metric_name",
    "is_metric_pattern",
    "metric_names",
    "metric_templates",
    "metric_value",
    "templates_text",
]

#: Placeholders of the per-joint and per-rotor templates.
JOINT = "<joint>"
ROTOR = "<rotor>"
_SKIPPED = frozenset({"summary_version", "analysis"})
_GLOB = re.compile(r"[*?\[\]]")

#: The sweep table's ``derived.*`` columns: name -> the :class:`RunSummary` method giving it.
DERIVED_METRICS: dict[str, Callable[[RunSummary], float | None]] = {
    "derived.peak_skeleton_abs_tau": RunSummary.peak_skeleton_abs_tau,
    "derived.peak_skeleton_tau_ratio_rated": RunSummary.peak_skeleton_tau_ratio_rated,
    "derived.max_thrust": RunSummary.max_thrust_used,
}


class MetricPatternError(ValueError):
    """A metric name or pattern that names no metric; the message says what is allowed."""


def _leaf(annotation: Any) -> tuple[Any, bool]:
    """``X | None`` -> ``(X, True)``; anything else -> ``(annotation, False)``."""
    if get_origin(annotation) in (Union, types.UnionType):
        members = [a for a in get_args(annotation) if a is not type(None)]
        if len(members) == 1:
            return members[0], True
    return annotation, False


def _walk(cls: type, prefix: str) -> list[str]:
    """The numeric leaf paths of the dataclass ``cls`` under ``prefix``."""
    out: list[str] = []
    hints = get_type_hints(cls)
    for f in dataclasses.fields(cls):
        if not prefix and f.name in _SKIPPED:
            continue
        out += _paths(hints[f.name], f"{prefix}{f.name}")
    return out


def _paths(annotation: Any, name: str) -> list[str]:
    """The numeric leaf paths of one annotated value named ``name``."""
    annotation, _ = _leaf(annotation)
    if dataclasses.is_dataclass(annotation) and isinstance(annotation, type):
        return _walk(annotation, name + ".")
    origin, args = get_origin(annotation), get_args(annotation)
    if origin is dict and name in ("joints", "rotors"):
        placeholder = JOINT if name == "joints" else ROTOR
        return _paths(args[1], f"{name}.{placeholder}")
    if origin is tuple and args and args[-1] is not Ellipsis:
        return [p for i, a in enumerate(args) for p in _paths(a, f"{name}.{i}")]
    if annotation in (int, float):
        return [name]
    return []  # text, flags, free-form mappings


@functools.cache
def metric_templates() -> tuple[str, ...]:
    """Every metric name, per-joint and per-rotor ones with :data:`JOINT` / :data:`ROTOR`."""
    return (*_walk(RunSummary, ""), *DERIVED_METRICS)


def metric_names(joints: Iterable[str], rotors: Iterable[str]) -> tuple[str, ...]:
    """Every concrete metric name of a robot with these joint and rotor names."""
    joints, rotors = list(joints), list(rotors)
    out: list[str] = []
    for template in metric_templates():
        if JOINT in template:
            out += [template.replace(JOINT, j) for j in joints]
        elif ROTOR in template:
            out += [template.replace(ROTOR, r) for r in rotors]
        else:
            out.append(template)
    return tuple(out)


def _template_of(name: str) -> str:
    """``joints.X.rest`` -> ``joints.<joint>.rest`` (``rotors`` alike); others unchanged."""
    head, _, rest = name.partition(".")
    if head in ("joints", "rotors") and "." in rest:
        _, _, field = rest.partition(".")
        return f"{head}.{JOINT if head == 'joints' else ROTOR}.{field}"
    return name


def is_metric_pattern(pattern: str) -> bool:
    """Whether a glob (anywhere: ``tracking.*``, ``joints.*.peak_abs_tau``) matches a metric."""
    template = _template_of(pattern)
    return any(
        fnmatch.fnmatchcase(t, template) or fnmatch.fnmatchcase(t, pattern)
        for t in metric_templates()
    )


def is_metric_name(name: str) -> bool:
    """Whether ``name`` (a table column) is a metric of the catalogue, for any joint or rotor."""
    return _template_of(name) in metric_templates()


def templates_text() -> str:
    """The templates grouped by section: ``tracking.{ee_pos_error_max, …}; joints.<joint>.{…}``."""
    groups: dict[str, list[str]] = {}
    for template in metric_templates():
        if template.startswith(("joints.", "rotors.")):
            head, _, rest = template.partition(".")
            placeholder, _, leaf = rest.partition(".")
            section = f"{head}.{placeholder}"
        else:
            section, _, leaf = template.partition(".")
        groups.setdefault(section, []).append(leaf)
    return "; ".join(f"{s}.{{{', '.join(leaves)}}}" for s, leaves in groups.items())


def check_template(pattern: str) -> str:
    """The template of a metric name or pattern (``rotors.*.x`` -> ``rotors.<rotor>.x``),
    checked against the catalogue without a robot (joint and rotor names are not checked).

    Raises:
        MetricPatternError: a glob outside a joint or rotor name, or an unknown metric (the
            message lists the allowed names and suggests the closest one).
    """
    template = _template_of(pattern)
    if _GLOB.search(template):
        raise MetricPatternError(
            "wildcards go in the joint or rotor name only (allowed: e.g. "
            "joints.*.peak_abs_tau, rotors.thrust*.steps_at_max)"
        )
    if template not in metric_templates():
        close = difflib.get_close_matches(template, metric_templates(), n=1, cutoff=0.6)
        hint = f"did you mean {close[0]}? " if close else ""
        raise MetricPatternError(f"unknown metric ({hint}allowed: {templates_text()})")
    return template


def expand_pattern(pattern: str, joints: Sequence[str], rotors: Sequence[str]) -> tuple[str, ...]:
    """The concrete metric names a name or pattern stands for, in catalogue order.

    Raises:
        MetricPatternError: a glob outside a joint or rotor name, an unknown metric, an unknown
            joint or rotor, or a pattern matching no joint or rotor (the message lists what is
            allowed).
    """
    template = check_template(pattern)
    if template == pattern:
        return (pattern,)
    head, _, rest = pattern.partition(".")
    name_pattern, _, field = rest.partition(".")
    names = list(joints if head == "joints" else rotors)
    what = "joint" if head == "joints" else "rotor"
    matched = [n for n in names if fnmatch.fnmatchcase(n, name_pattern)]
    if not matched:
        problem = "matches no" if _GLOB.search(name_pattern) else "unknown"
        raise MetricPatternError(
            f"{problem} {what} {name_pattern!r} (allowed: {', '.join(names)} or a pattern)"
        )
    return tuple(f"{head}.{n}.{field}" for n in matched)


def metric_value(summary: RunSummary, name: str) -> float | None:
    """The value of the concrete metric ``name`` in ``summary`` (``None``: undefined or absent).

    Raises:
        MetricPatternError: ``name`` is not a metric of the catalogue.
    """
    if not is_metric_name(name):
        raise MetricPatternError(f"unknown metric {name!r}")
    if name in DERIVED_METRICS:
        return DERIVED_METRICS[name](summary)
    value: Any = summary
    for part in name.split("."):
        if value is None:
            return None
        if isinstance(value, dict):
            value = value.get(part)
        elif isinstance(value, tuple):
            value = value[int(part)]
        else:
            value = getattr(value, part)
    if value is None or isinstance(value, bool):
        return None
    return float(value)
