"""Suites: several runs (plan or simulate) reported together — the default of ``dynarm run``.

A suite file lists runs, each a scenario (path relative to the suite file's folder), a mode, an
optional controller override, optional dotted-key edits of the scenario (``set``, as a sweep's
``set``: e.g. ``{flight.controller: multirotor}``, ``{task.hold_after: 1.9}``) and an optional
``label`` for the run's folder. ``dynarm run SCENARIO`` is the one-scenario suite
(plan + simulate of it); ``dynarm run`` with no scenario runs the embedded paper suite
(:func:`dynarm_cli.resources.paper_suite_file`).
"""

from __future__ import annotations

import json
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field

from dynarm_cli.config import read_yaml, require_mapping, validate_model
from dynarm_cli.errors import ScenarioError
from dynarm_cli.pipeline.runs import RunFiles, plan_to_files, simulate_to_files
from dynarm_cli.scenario import (
    Scenario,
    load_scenario,
    scenario_to_yaml,
    with_edits,
    with_overrides,
)


class SuiteRun(BaseModel):
    """One run of a suite."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    scenario: str = Field(
        min_length=1, description="path of a scenario YAML, relative to the suite"
    )
    mode: Literal["plan", "simulate"] = Field(description="plan, simulate")
    controller: Literal["integrated", "separated", "quasi_static"] | None = Field(
        default=None, description="integrated, separated, quasi_static or null (the scenario's)"
    )
    set: dict[str, Any] = Field(
        default_factory=dict,
        description="mapping of dotted scenario keys to values (e.g. task.hold_after: 1.9)",
    )
    label: str | None = Field(
        default=None,
        pattern=r"^[A-Za-z0-9_.-]+$",
        description="[A-Za-z0-9_.-]+ appended to the run's folder name, or null",
    )


class SuiteSpec(BaseModel):
    """A suite file."""

    model_config = ConfigDict(extra="forbid", frozen=True)
    name: str = Field(pattern=r"^[A-Za-z0-9_.-]+$", description="[A-Za-z0-9_.-]+")
    runs: tuple[SuiteRun, ...] = Field(
        min_length=1,
        description="list of runs, each with scenario, mode and optional controller, set, label",
    )


@dataclass(frozen=True)
class PlannedRun:
    """A validated run: its scenario, mode and output folder name."""

    scenario: Scenario
    mode: Literal["plan", "simulate"]
    folder: str


def load_suite(path: Path) -> tuple[str, list[PlannedRun]]:
    """Read a suite file and validate every scenario in it (fails before anything runs).

    The file is read by :func:`dynarm_cli.config.read_yaml`; scenario paths in the suite are
    relative to the suite file's folder.

    Raises:
        ScenarioError: the suite file or one of its scenarios is missing or invalid (one line).
    """
    doc = read_yaml(Path(path), kind="suite", error=ScenarioError)
    data = require_mapping(doc.data, doc.source, SuiteSpec, error=ScenarioError)
    spec = validate_model(SuiteSpec, data, doc.source, error=ScenarioError, label_key="scenario")
    base_dir = doc.path.resolve().parent
    runs = []
    for i, run in enumerate(spec.runs):
        s = load_scenario(base_dir / run.scenario)
        if run.set:
            s = with_edits(s, run.set, label=f" (set by {doc.source} runs[{i}])")
        if run.controller is not None:
            s = with_overrides(s, controller=run.controller)
        folder = f"{i:02d}_{s.name}_{run.mode}" + (f"_{run.controller}" if run.controller else "")
        folder += f"_{run.label}" if run.label else ""
        runs.append(PlannedRun(s, run.mode, folder))
    return spec.name, runs


def submission_order(runs: list[PlannedRun]) -> list[int]:
    """The order a pool starts the runs in: the ``base: floating`` runs first, then the others,
    each in suite order (the results stay in suite order).

    The flight closed loop and plan are by far the slowest per step (0.4–0.7× real time on the
    development VM, against about 15× for the fixed-base loop, whose runs take well under a
    second each): started first, they run while the short fixed-base runs fill the other cores,
    instead of starting last and leaving the other cores idle at the end.
    """
    return sorted(range(len(runs)), key=lambda i: (not _flies(runs[i].scenario), i))


def flight_runs(runs: Sequence[PlannedRun]) -> list[bool]:
    """Whether each run flies (``base: floating``), as the report will see it in its log: its
    figures are the flight figures, whose PDF pages the report saves first."""
    return [_flies(run.scenario) for run in runs]


def _flies(s: Scenario) -> bool:
    """The run's base is floating: the scenario's ``base``, else its robot file's (read as a
    spec only, no model is built)."""
    if s.base is not None:
        return s.base == "floating"
    from dynarm_cli.errors import DynarmError
    from dynarm_cli.model.robot_spec import load_robot_spec

    try:
        return load_robot_spec(s.robot_file).base == "floating"
    except DynarmError:  # the run itself reports it
        return False


def scenario_suite(s: Scenario) -> tuple[str, list[PlannedRun]]:
    """Plan and simulate one scenario."""
    return s.name, [PlannedRun(s, "plan", "plan"), PlannedRun(s, "simulate", "sim")]


def report_groups(runs: Sequence[PlannedRun]) -> list[str]:
    """Each run's figure group as its log will tell the report: the canonical JSON of its
    scenario's ``task`` as the log stores it (the report groups logs by robot and task,
    :attr:`~dynarm_cli.report.select.LogInfo.group_key`; runs of one task on two robots share a
    label here, which only makes the report wait for both)."""
    out = []
    for run in runs:
        doc = yaml.safe_load(scenario_to_yaml(run.scenario))
        task = doc.get("task") if isinstance(doc, dict) else None
        out.append(json.dumps(task, sort_keys=True, default=str) if task is not None else "")
    return out


def run_suite(
    runs: list[PlannedRun],
    out_dir: Path,
    progress: Callable[[int, int, str], None] | None = None,
    on_result: Callable[[int, RunFiles], None] | None = None,
) -> list[RunFiles]:
    """Run every run of the suite into ``out_dir/<folder>/``; returns their files in order
    (``on_result(i, files)`` is called after run ``i``)."""
    files = []
    for i, run in enumerate(runs):
        if progress is not None:
            progress(i, len(runs), run.folder)
        target = out_dir / run.folder
        fn = plan_to_files if run.mode == "plan" else simulate_to_files
        files.append(fn(run.scenario, target))
        if on_result is not None:
            on_result(i, files[-1])
    if progress is not None:
        progress(len(runs), len(runs), "done")
    return files
