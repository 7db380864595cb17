"""Which logs give which figures: the report's data model and figure selection (no plotting).

Logs are grouped by **task** (the parsed ``task`` mapping of the scenario YAML stored in the log)
and robot name. Within a group:

- plan logs → ``fig5`` (the planned motion; one per group, the case C log when there is one, since
  every weight case plans the same joint motion), and ``fig6`` when at least two plan logs differ
  in their ID weights (``id.case`` / ``weights.*``);
- figure-eight and circle tasks → ``fig8`` (the reference path; from any log of the group);
- sim logs → ``fig7`` (min_jerk / waypoints) or ``fig9`` (figure_eight / circle) for the primary
  controller (``integrated`` when present, else the first log's), one per weight variant;
- sim logs of one weight variant with at least two controllers → ``baselines``;
- recorded robot runs (bags, ``kind`` ``"robot"``) → the recorded-run figures
  :data:`ROBOT_FIGURES`, whatever their task;
- flight logs (``base: floating``) → the flight figures only
  (:mod:`~dynarm_cli.report.flight_select`).

Figures are numbered as in the paper (``Fig. 5`` … ``Fig. 9`` for the first figure of each
kind), supplementary ones ``Fig. S1``, ``Fig. S2``, … (controller comparisons, the planned motion
of a second task), those of recorded robot runs ``Fig. R1``, … and the flight figures
``Fig. F1``, … (:func:`number_figures`).
A figure that cannot be drawn becomes a :class:`Skipped` entry with the reason.
"""

from __future__ import annotations

import ast
import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import yaml

from dynarm_cli.log.records import LogData
from dynarm_cli.report.captions import CAPTIONS

#: Order of the paper's Table III cases in Fig. 6.
CASE_ORDER: tuple[str, ...] = ("A", "B", "C", "D")
#: Order of the controllers (paper Table I) in the baselines figure; others follow by name.
CONTROLLER_ORDER: tuple[str, ...] = ("integrated", "separated", "quasi_static")
#: Task types with a point-to-point motion (Fig. 7) and with a closed path (Fig. 8/9).
POINT_TO_POINT_TASKS: frozenset[str] = frozenset({"min_jerk", "waypoints"})
PATH_TASKS: frozenset[str] = frozenset({"figure_eight", "circle"})
#: Figures of a recorded robot run: (key suffix, title), in report order.
ROBOT_FIGURES: tuple[tuple[str, str], ...] = (
    ("tracking", "End-effector and joint tracking"),
    ("actuators", "Joint torque and thrust against the limits"),
    ("id-check", "Inverse-dynamics consistency check"),
    ("solve-time", "Inverse-dynamics solve time"),
    ("topics", "Topic rates, gaps and dropouts"),
)
#: Figure kinds numbered as in the paper (the first of each kind).
PAPER_KINDS: frozenset[str] = frozenset({"fig5", "fig6", "fig7", "fig8", "fig9"})
#: Names of the bag formats a recorded robot run is read from.
RECORDED_FORMATS: dict[str, str] = {"ros1": "ROS 1 bag", "ros2": "ROS 2 bag"}
#: Channels Fig. 9 and the baselines figure plot (applied joint torque and thrust).
APPLIED_CHANNELS: tuple[tuple[str, str], ...] = (
    ("tau_applied", "applied joint torque"),
    ("thrust_applied", "applied thrust"),
)


@dataclass(frozen=True)
class FigureSpec:
    """A figure of the report.

    Attributes:
        key: unique id (``"fig5"``, ``"fig6"``, ``"fig7"``, ``"fig8"``, ``"fig9"``,
            ``"baselines"``; a second figure of the same kind gets ``"fig5-2"``, ...). Also the
            HTML ``<figure id>``.
        title: one-line title (names the scenario and the case or controller).
        caption: what the panels, lines and limits show.
        number: the figure's number in the report, ``"Fig. 5"``, ``"Fig. S1"``, ``"Fig. R1"``
            (set by :func:`number_figures`).
    """

    key: str
    title: str
    caption: str
    number: str = ""


@dataclass(frozen=True)
class Skipped:
    """A figure (or panel) that was not drawn, and why.

    Attributes:
        figure: what was skipped, e.g. ``"fig9"`` or ``"fig5 snapshots"``.
        reason: why, naming the log, e.g. ``"log /x/plan.mcap: robot 'foo' not found"``.
    """

    figure: str
    reason: str


@dataclass(frozen=True)
class ReportResult:
    """What :func:`~dynarm_cli.report.build_report` wrote.

    Attributes:
        files: the written report files, in the order of the requested formats.
        figures: keys of the drawn figures, in report order.
        skipped: figures and panels that could not be drawn, with reasons.
    """

    files: tuple[Path, ...]
    figures: tuple[str, ...]
    skipped: tuple[Skipped, ...]


def _number(text: str) -> float:
    """Mean of a weight setting (``"0.1"``, ``"(1.0, 2.0)"``, ``"{'a': 1.0}"``); NaN if unknown."""
    try:
        value = ast.literal_eval(text)
    except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
        return math.nan
    if isinstance(value, Mapping):
        value = list(value.values())
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        return float(value)
    if isinstance(value, (list, tuple)) and value:
        try:
            return float(sum(float(v) for v in value) / len(value))
        except (TypeError, ValueError):
            return math.nan
    return math.nan


@dataclass(frozen=True, eq=False)
class LogInfo:
    """A log plus what the report needs to know about it (parsed once).

    Attributes:
        index: 1-based position of the log in the report's input.
        log: the log.
        task: the scenario's ``task`` mapping, or ``None`` when the YAML has none.
        task_problem: why ``task`` is ``None`` ("" otherwise).
        case: Table III case (``id.case``), "" when weights were given explicitly.
        w_torque: joint-torque weight setting ``W1`` as logged.
        w_thrust: thrust weight setting ``W2`` as logged.
        controller: ``sim.controller`` of a sim log ("" for plan logs).
    """

    index: int
    log: LogData
    task: Mapping[str, Any] | None
    task_problem: str
    case: str
    w_torque: str
    w_thrust: str
    controller: str

    @property
    def source(self) -> str:
        """File the log was read from, or ``<log #i in memory>``."""
        return self.log.path or f"<log #{self.index} in memory>"

    @property
    def recorded_format(self) -> str:
        """``"ROS 1 bag"`` / ``"ROS 2 bag"`` for a recorded robot run, else ``""``."""
        return recorded_format(self.log)

    @property
    def kind(self) -> str:
        """``"plan"``, ``"sim"`` or ``"robot"`` (a recorded robot run read from a bag)."""
        return "robot" if self.recorded_format else self.log.meta.kind

    @property
    def task_type(self) -> str:
        """``task.type`` ("" when unknown)."""
        return str(self.task.get("type", "")) if self.task is not None else ""

    @property
    def group_key(self) -> tuple[str, str]:
        """(robot name, canonical JSON of the task); logs without a task get their own group."""
        if self.task is None:
            return (self.log.meta.robot_name, f"?{self.index}")
        return (self.log.meta.robot_name, json.dumps(self.task, sort_keys=True, default=str))

    @property
    def variant(self) -> tuple[str, str, str]:
        """ID weight setting: (case, W1, W2)."""
        return (self.case, self.w_torque, self.w_thrust)

    @property
    def w2(self) -> float:
        """Mean thrust weight ``W2`` (NaN when not parseable)."""
        return _number(self.w_thrust)

    @property
    def variant_label(self) -> str:
        """``"case A (W1 = 1.0, W2 = 10.0)"`` or ``"W1 = …, W2 = …"``."""
        weights = f"W1 = {self.w_torque or '?'}, W2 = {self.w_thrust or '?'}"
        return f"case {self.case} ({weights})" if self.case else weights

    @property
    def short_variant(self) -> str:
        """``"case A"`` or the weights (``""`` for a robot run: its weights are not logged)."""
        if self.kind == "robot":
            return ""
        return f"case {self.case}" if self.case else f"W2 = {self.w_thrust or '?'}"

    @property
    def w2_text(self) -> str:
        """``"W2 = 10.0"`` (the thrust weight of a Table III case or the logged one)."""
        return f"W2 = {self.w_thrust or '?'}"

    @property
    def label(self) -> str:
        """``"#1 fig5_case_A (plan, case A)"`` / ``"#5 fig5_case_C (sim, integrated, case C)"``
        / ``"#1 robot_run (robot run, ROS 1 bag robot_run.bag)"``."""
        if self.kind == "robot":
            name = Path(self.source).name
            return (
                f"#{self.index} {self.log.meta.scenario_name} "
                f"(robot run, {self.recorded_format} {name})"
            )
        parts = [self.kind]
        if self.controller:
            parts.append(self.controller)
        parts.append(self.short_variant)
        return f"#{self.index} {self.log.meta.scenario_name} ({', '.join(parts)})"

    @property
    def incomplete_note(self) -> str:
        """``"incomplete: <error>"`` for a run that stopped early, else ""."""
        if self.log.complete:
            return ""
        return f"incomplete: {self.log.error or 'run stopped early'}"


def recorded_format(log: LogData) -> str:
    """``"ROS 1 bag"`` / ``"ROS 2 bag"`` when ``log`` is the view of a recorded robot run (a bag
    read through :func:`~dynarm_cli.metrics.log_view.log_view`), else ``""``."""
    settings = log.meta.settings
    if "topic_map" not in settings or log.meta.scenario_yaml:
        return ""
    return RECORDED_FORMATS.get(settings.get("source", ""), "")


def describe_log(log: LogData, index: int) -> LogInfo:
    """Parse the scenario YAML of ``log`` once (task, case, controller)."""
    meta = log.meta
    task: Mapping[str, Any] | None = None
    problem = ""
    doc: Any = None
    try:
        doc = yaml.safe_load(meta.scenario_yaml) if meta.scenario_yaml else None
    except yaml.YAMLError as exc:
        problem = f"scenario YAML does not parse ({type(exc).__name__})"
    if isinstance(doc, Mapping) and isinstance(doc.get("task"), Mapping):
        task = dict(doc["task"])
    elif not problem:
        problem = "scenario YAML has no task mapping"
    doc_id = doc.get("id") if isinstance(doc, Mapping) else None
    doc_sim = doc.get("sim") if isinstance(doc, Mapping) else None
    case = meta.settings.get("case", "")
    if not case and isinstance(doc_id, Mapping) and doc_id.get("case"):
        case = str(doc_id["case"])
    controller = ""
    if meta.kind == "sim" and not recorded_format(log):
        controller = meta.settings.get("controller", "")
        if not controller and isinstance(doc_sim, Mapping):
            controller = str(doc_sim.get("controller", "") or "")
        controller = controller or "integrated"
    return LogInfo(
        index=index,
        log=log,
        task=task,
        task_problem=problem,
        case=case,
        w_torque=meta.settings.get("weights.torque", ""),
        w_thrust=meta.settings.get("weights.thrust", ""),
        controller=controller,
    )


@dataclass(frozen=True, eq=False)
class PlannedFigure:
    """A figure the report will draw: its spec, kind and the logs it uses (in drawing order)."""

    spec: FigureSpec
    kind: str
    logs: tuple[LogInfo, ...]


def _case_sort_key(info: LogInfo) -> tuple[int, float, int]:
    """Fig. 6 row order: cases A, B, C, D, then the others by decreasing W2, then input order."""
    if info.case in CASE_ORDER:
        return (CASE_ORDER.index(info.case), 0.0, info.index)
    w2 = info.w2
    return (len(CASE_ORDER), -w2 if math.isfinite(w2) else math.inf, info.index)


def controller_sort_key(controller: str) -> tuple[int, str]:
    """Baselines order: integrated, separated, quasi_static, then others by name."""
    if controller in CONTROLLER_ORDER:
        return (CONTROLLER_ORDER.index(controller), "")
    return (len(CONTROLLER_ORDER), controller)


def _representative_plan(plans: Sequence[LogInfo]) -> LogInfo:
    """The plan log Fig. 5 shows: case C (the paper's simulation case) if present, else the first."""
    return next((p for p in plans if p.case == "C"), plans[0])


def _task_text(info: LogInfo) -> str:
    """Short description of the task for titles, e.g. ``"min_jerk task"``."""
    return f"{info.task_type} task" if info.task_type else "task"


def _missing_applied(info: LogInfo) -> list[str]:
    """Names of the applied-actuator channels the log lacks."""
    return [label for name, label in APPLIED_CHANNELS if getattr(info.log, name) is None]


class _Keys:
    """Hands out unique figure keys: ``fig5``, then ``fig5-2``, ``fig5-3``, ..."""

    def __init__(self) -> None:
        self._count: dict[str, int] = {}

    def __call__(self, kind: str) -> str:
        n = self._count.get(kind, 0) + 1
        self._count[kind] = n
        return kind if n == 1 else f"{kind}-{n}"


def _with_note(title: str, infos: Sequence[LogInfo]) -> str:
    """Append the incomplete note(s) of ``infos`` to ``title``."""
    notes = [f"{i.label} {i.incomplete_note}" for i in infos if i.incomplete_note]
    return title if not notes else f"{title} [{'; '.join(notes)}]"


def _planned(key: str, kind: str, title: str, infos: Sequence[LogInfo]) -> PlannedFigure:
    """The figure ``kind`` of ``infos``; the title carries their incomplete notes."""
    return PlannedFigure(
        FigureSpec(key, _with_note(title, infos), CAPTIONS[kind]), kind, tuple(infos)
    )


def _fig5(key: str, rep: LogInfo) -> PlannedFigure:
    title = f"Planned dynamic motion: {rep.log.meta.scenario_name}, {rep.variant_label}"
    return _planned(key, "fig5", title, [rep])


def _fig6(key: str, rows: Sequence[LogInfo]) -> PlannedFigure:
    cases = ", ".join(r.short_variant for r in rows)
    robot = rows[0].log.meta.robot_name
    title = f"Thrust, joint torque and thrust moment per weight case ({cases}): {_task_text(rows[0])}, {robot}"
    return _planned(key, "fig6", title, rows)


def _fig7(key: str, info: LogInfo) -> PlannedFigure:
    title = f"End-effector and joint tracking in simulation: {info.label}"
    return _planned(key, "fig7", title, [info])


def _fig8(key: str, info: LogInfo) -> PlannedFigure:
    title = f"Reference path of the {_task_text(info)}: {info.log.meta.scenario_name}"
    return PlannedFigure(FigureSpec(key, title, CAPTIONS["fig8"]), "fig8", (info,))


def _fig9(key: str, info: LogInfo) -> PlannedFigure:
    return _planned(key, "fig9", f"Path tracking in simulation: {info.label}", [info])


def _baselines(key: str, sims: Sequence[LogInfo]) -> PlannedFigure:
    names = ", ".join(s.controller for s in sims)
    title = (
        f"Controller comparison ({names}): {sims[0].log.meta.scenario_name}, "
        f"{sims[0].short_variant} (logs {', '.join(f'#{s.index}' for s in sims)})"
    )
    return _planned(key, "baselines", title, sims)


def _robot_figures(keys: _Keys, info: LogInfo) -> list[PlannedFigure]:
    """The recorded-run figures of a robot run (:data:`ROBOT_FIGURES`)."""
    return [
        _planned(keys(f"robot-{suffix}"), f"robot-{suffix}", f"{title}: {info.label}", [info])
        for suffix, title in ROBOT_FIGURES
    ]


def _first_per_variant(infos: Sequence[LogInfo]) -> list[LogInfo]:
    """The first log of each weight variant, in input order."""
    seen: dict[tuple[str, str, str], LogInfo] = {}
    for info in infos:
        seen.setdefault(info.variant, info)
    return list(seen.values())


def _plan_group(
    infos: Sequence[LogInfo], keys: _Keys, skipped: list[Skipped]
) -> list[PlannedFigure]:
    """Figures of one (robot, task) group."""
    out: list[PlannedFigure] = []
    for robot_run in (i for i in infos if i.kind == "robot"):
        out.extend(_robot_figures(keys, robot_run))
    infos = [i for i in infos if i.kind != "robot"]
    from dynarm_cli.report.flight_select import is_flight, plan_flight_group

    out.extend(plan_flight_group([i for i in infos if is_flight(i)], keys, skipped))
    infos = [i for i in infos if not is_flight(i)]  # flight logs: their own figures only
    if not infos:
        return out
    plans = [i for i in infos if i.kind == "plan"]
    sims = [i for i in infos if i.kind == "sim"]
    task_type = infos[0].task_type
    if plans:
        out.append(_fig5(keys("fig5"), _representative_plan(plans)))
        rows = sorted(_first_per_variant(plans), key=_case_sort_key)
        if len(rows) >= 2:
            out.append(_fig6(keys("fig6"), rows))
        for dup in plans:
            if dup not in rows and len(rows) >= 2:
                first = next(r for r in rows if r.variant == dup.variant)
                skipped.append(
                    Skipped("fig6 row", f"log {dup.source}: same weights as log {first.source}")
                )
    if task_type in PATH_TASKS:
        out.append(_fig8(keys("fig8"), sims[0] if sims else plans[0]))
    if not sims:
        return out
    # A sim log without a known task gets both tracking figures: the time series of Fig. 7 and
    # the actuator page of Fig. 9.
    unknown_task = task_type not in POINT_TO_POINT_TASKS | PATH_TASKS
    primary = min((s.controller for s in sims), key=controller_sort_key)
    for info in _first_per_variant([s for s in sims if s.controller == primary]):
        if task_type in POINT_TO_POINT_TASKS or unknown_task:
            out.append(_fig7(keys("fig7"), info))
            if not unknown_task:
                continue
        missing = _missing_applied(info)
        if missing:
            skipped.append(Skipped("fig9", f"log {info.source}: no {' or '.join(missing)} channel"))
        else:
            out.append(_fig9(keys("fig9"), info))
    by_variant: dict[tuple[str, str, str], dict[str, LogInfo]] = {}
    for s in sims:
        by_variant.setdefault(s.variant, {}).setdefault(s.controller, s)
    for controllers in by_variant.values():
        if len(controllers) < 2:
            continue
        usable = []
        for c in sorted(controllers, key=controller_sort_key):
            missing = _missing_applied(controllers[c])
            if missing:
                skipped.append(
                    Skipped(
                        "baselines",
                        f"log {controllers[c].source}: no {' or '.join(missing)} channel",
                    )
                )
            else:
                usable.append(controllers[c])
        if len(usable) >= 2:
            out.append(_baselines(keys("baselines"), usable))
    return out


def plan_report(logs: Sequence[LogData]) -> tuple[list[PlannedFigure], list[Skipped]]:
    """Decide which figures ``logs`` give (see the module docstring) without drawing anything.

    Returns:
        The figures in report order (groups in order of their first log) and what was skipped.
    """
    return plan_indexed(list(enumerate(logs, start=1)))


def plan_indexed(
    logs: Sequence[tuple[int, LogData]],
) -> tuple[list[PlannedFigure], list[Skipped]]:
    """:func:`plan_report` of logs numbered by the caller (``(index, log)``, indices from 1
    in increasing order): the figures of some of a report's logs with the numbers they have
    in the whole report (a report drawn while its runs finish,
    :mod:`~dynarm_cli.report.suite_report`)."""
    skipped: list[Skipped] = []
    groups: dict[tuple[str, str], list[LogInfo]] = {}
    for k, log in logs:
        info = describe_log(log, k)
        if log.n_steps == 0:
            skipped.append(Skipped("all figures", f"log {info.source}: no steps"))
            continue
        groups.setdefault(info.group_key, []).append(info)
    keys = _Keys()
    figures: list[PlannedFigure] = []
    for infos in groups.values():
        figures.extend(_plan_group(infos, keys, skipped))
    return number_figures(figures), skipped


def number_figures(figures: Sequence[PlannedFigure]) -> list[PlannedFigure]:
    """Number the figures: the first of each paper kind as in the paper (``Fig. 5`` … ``Fig.
    9``), the other figures ``Fig. S1``, ``Fig. S2``, …, those of robot runs ``Fig. R1``, …
    and the flight figures ``Fig. F1``, …, each series in report order."""
    seen: set[str] = set()
    counts = {"S": 0, "R": 0, "F": 0}
    out = []
    for p in figures:
        if p.kind in PAPER_KINDS and p.kind not in seen:
            seen.add(p.kind)
            number = f"Fig. {p.kind[3:]}"
        else:
            series = "R" if p.kind.startswith("robot-") else "S"
            series = "F" if p.kind.startswith("flight-") else series
            counts[series] += 1
            number = f"Fig. {series}{counts[series]}"
        out.append(PlannedFigure(replace(p.spec, number=number), p.kind, p.logs))
    return out


def describe_logs(logs: Sequence[LogData]) -> list[LogInfo]:
    """:func:`describe_log` for each log, numbered from 1 in input order."""
    return [describe_log(log, k) for k, log in enumerate(logs, start=1)]
