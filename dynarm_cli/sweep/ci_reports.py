"""Reports a CI system reads: a JUnit XML file and a Markdown summary of a gate sweep.

JUnit (``--junit out.xml``): one ``<testsuite>`` named after the sweep; one ``<testcase>`` per
point × expectation (``classname`` = ``<sweep>.<point id>``, ``name`` = the expectation, e.g.
``tracking.ee_pos_error_max <= 0.01``), with a ``<failure>`` whose message names the point, the
metric, the bound and the value; a crashed point's test cases carry an ``<error>`` instead. With
a baseline, each point has one more test case, ``baseline``; a point without expectations and
baseline has one, ``run``. Read by GitHub (e.g. ``mikepenz/action-junit-report``), GitLab
(``artifacts:reports:junit``) and Jenkins alike.

Markdown (``--summary-md out.md``): the verdict, the failures, the crashed points, the baseline
changes and the worst margin of every expectation over the points — fit for
``$GITHUB_STEP_SUMMARY``.
"""

from __future__ import annotations

import socket
import xml.etree.ElementTree as ET
from datetime import datetime, timezone
from pathlib import Path

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.metrics.expect import Expectation, ExpectationCheck, MetricCheck
from dynarm_cli.sweep.gate import GateResult, PointGate

__all__ = ["MAX_MARKDOWN_ROWS", "junit_xml", "summary_markdown", "write_junit", "write_summary_md"]

#: Rows of each Markdown table (the rest is counted).
MAX_MARKDOWN_ROWS = 50


def _case(suite: ET.Element, gate: PointGate, name: str, sweep: str, time_s: float) -> ET.Element:
    """A ``<testcase>`` of one point."""
    return ET.SubElement(
        suite,
        "testcase",
        {"classname": f"{sweep}.{gate.point.point_id}", "name": name, "time": f"{time_s:.3f}"},
    )


def _details(check: ExpectationCheck) -> str:
    """Every covered metric of a check, one per line."""
    lines = []
    for m in check.metrics:
        value = "null" if m.value is None else f"{m.value:.9g}"
        state = "ok" if m.ok else "FAIL"
        margin = "" if m.margin is None else f" (margin {m.margin:.3g})"
        lines.append(f"{state} {m.metric} = {value}{margin}")
    return "\n".join(lines)


def junit_xml(result: GateResult) -> str:
    """The JUnit XML text of a gate (see the module docstring)."""
    sweep = result.sweep_name
    root = ET.Element("testsuites", {"name": f"dynarm sweep {sweep}"})
    suite = ET.SubElement(
        root,
        "testsuite",
        {
            "name": sweep,
            "timestamp": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%S"),
            "hostname": socket.gethostname(),
        },
    )
    tests = failures = errors = 0
    total_time = 0.0
    for gate in result.points:
        names = [e.label() for e in gate.expectations]
        if gate.baseline is not None or (gate.crashed and result.baseline_path is not None):
            names.append("baseline")
        if not names:
            names = ["run"]
        share = gate.wall_time / len(names)
        total_time += gate.wall_time
        checks = {c.expectation.label(): c for c in gate.checks}
        for name in names:
            case = _case(suite, gate, name, sweep, share)
            tests += 1
            if gate.crashed:
                errors += 1
                error_type, _, message = gate.error.partition(": ")
                el = ET.SubElement(
                    case,
                    "error",
                    {"message": f"point {gate.name()}: crashed: {gate.error}", "type": error_type},
                )
                el.text = message
                continue
            if name == "baseline" and gate.baseline is not None and not gate.baseline.ok:
                failures += 1
                el = ET.SubElement(
                    case,
                    "failure",
                    {
                        "message": f"point {gate.name()}: baseline: {gate.baseline.message()}",
                        "type": "BaselineChanged",
                    },
                )
                el.text = "\n".join(c.message() for c in gate.baseline.changes)
                continue
            check = checks.get(name)
            if check is not None and not check.ok:
                failures += 1
                el = ET.SubElement(
                    case,
                    "failure",
                    {
                        "message": f"point {gate.name()}: {check.message()}",
                        "type": "ExpectationFailed",
                    },
                )
                el.text = _details(check)
            elif check is not None:
                ET.SubElement(case, "system-out").text = _details(check)
    for el in (root, suite):
        el.set("tests", str(tests))
        el.set("failures", str(failures))
        el.set("errors", str(errors))
        el.set("time", f"{total_time:.3f}")
    suite.set("skipped", "0")
    ET.indent(root)
    return ET.tostring(root, encoding="unicode", xml_declaration=True) + "\n"


def write_junit(result: GateResult, path: Path) -> None:
    """Write :func:`junit_xml` to ``path`` atomically."""
    with atomic_write(Path(path)) as tmp:
        tmp.write_text(junit_xml(result), encoding="utf-8")


def _cell(text: str) -> str:
    """A Markdown table cell (``|`` escaped, one line)."""
    return " ".join(str(text).split()).replace("|", "\\|")


def _num(value: float | None) -> str:
    """A number in a table, ``null`` when undefined."""
    return "null" if value is None else f"{value:.6g}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    """A Markdown table, at most :data:`MAX_MARKDOWN_ROWS` rows (the rest counted)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in rows[:MAX_MARKDOWN_ROWS]]
    if len(rows) > MAX_MARKDOWN_ROWS:
        lines.append(f"\n… and {len(rows) - MAX_MARKDOWN_ROWS} more rows (see the JUnit file).")
    return lines


def _relative(m: MetricCheck) -> str:
    """A relative margin in percent of the bound, ``–`` for a zero bound."""
    return "–" if m.relative_margin is None else f"{100 * m.relative_margin:+.1f} %"


def _worst_margins(result: GateResult) -> list[list[str]]:
    """Per expectation, the point and metric closest to (or furthest beyond) the bound."""
    worst: dict[str, tuple[Expectation, PointGate, MetricCheck]] = {}
    for gate in result.points:
        for check in gate.checks:
            m = check.worst()
            key = check.expectation.label()
            seen = worst.get(key)
            if seen is None or _key(m) < _key(seen[2]):
                worst[key] = (check.expectation, gate, m)
    rows = sorted(worst.values(), key=lambda t: _key(t[2]))
    return [
        [
            f"`{e.label()}`",
            g.name(),
            f"`{m.metric}`",
            _num(m.value),
            _num(m.margin),
            _relative(m),
            "✅" if m.ok else "❌",
        ]
        for e, g, m in rows
    ]


def _key(m: MetricCheck) -> tuple[int, float]:
    """Sort key of margins: undefined first, then the smallest relative (else absolute)."""
    if m.margin is None:
        return (0, 0.0)
    return (1, m.relative_margin if m.relative_margin is not None else m.margin)


def summary_markdown(result: GateResult) -> str:
    """The Markdown summary of a gate (see the module docstring)."""
    verdict = result.verdict()
    icon = {"passed": "✅", "failed": "❌"}.get(verdict, "💥")
    crashed, failed, changed = result.crashed(), result.failed_checks(), result.baseline_changes()
    lines = [
        f"## {icon} dynarm sweep gate `{result.sweep_name}`: {verdict} (exit code {result.exit_code})",
        "",
        f"- points: {len(result.points)}, crashed: {len(crashed)}",
        f"- expectation checks (point × expectation): {result.checks}, failed: {len(failed)}",
    ]
    if result.baseline_path is not None and result.tolerances is not None:
        lines.append(
            f"- baseline `{result.baseline_path}` ({result.tolerances.text()}): "
            f"{len(changed)} point(s) differ"
        )
    if result.baseline_only_columns or result.current_only_columns:
        lines.append(
            f"- metric columns only in the baseline: {len(result.baseline_only_columns)}, "
            f"only in this run: {len(result.current_only_columns)} (not compared)"
        )
    if failed:
        lines += ["", "### Failed expectations", ""]
        lines += _table(
            ["point", "expectation", "metric", "value", "bound", "margin"],
            [
                [
                    g.name(),
                    f"`{c.expectation.pattern}`",
                    f"`{m.metric}`",
                    _num(m.value),
                    c.expectation.bound.text(),
                    _num(m.margin),
                ]
                for g, c in failed
                for m in c.failed()
            ],
        )
    if crashed:
        lines += ["", "### Crashed points", ""]
        lines += _table(["point", "error"], [[g.name(), g.error] for g in crashed])
    if changed:
        lines += ["", "### Baseline changes", ""]
        rows = []
        for g in changed:
            assert g.baseline is not None
            if not g.baseline.in_baseline:
                rows.append([g.name(), "(the point)", "absent", "present", "–", "–"])
            for c in g.baseline.changes:
                rel = c.relative_difference
                rows.append(
                    [
                        g.name(),
                        f"`{c.metric}`",
                        _num(c.baseline),
                        _num(c.current),
                        "–" if rel is None else f"{rel:+.3g}",
                        f"rtol {c.rtol:g}, atol {c.atol:g}",
                    ]
                )
        lines += _table(
            ["point", "metric", "baseline", "current", "relative difference", "tolerance"], rows
        )
    margins = _worst_margins(result)
    if margins:
        lines += ["", "### Worst margin of each expectation", ""]
        lines += _table(
            ["expectation", "point", "metric", "value", "margin", "margin / bound", ""], margins
        )
    return "\n".join(lines) + "\n"


def write_summary_md(result: GateResult, path: Path) -> None:
    """Write :func:`summary_markdown` to ``path`` atomically."""
    with atomic_write(Path(path)) as tmp:
        tmp.write_text(summary_markdown(result), encoding="utf-8")
