"""Run a scenario into files: the log, its summary, atomically (shared by the CLI and sweeps).

The summary is that of the run as every consumer reads it: the log just written, loaded through
the dynarm adapter (:func:`~dynarm_cli.runs.sources.dynarm.load_log`) and summarised by
:func:`~dynarm_cli.metrics.summary.summarize`, the call ``dynarm analyze`` makes too.

* :func:`plan_to_files` — ``plan.mcap`` + ``summary.json``.
* :func:`simulate_to_files` — ``sim.mcap`` + ``summary.json`` (with the wall time and real-time
  factor in ``timing``).

One rule for a run that does not finish (docs/simulation.md, "Runs that do not finish"):

* it stops after its first logged step (diverged, infeasible, any error, SIGINT / SIGTERM): the
  steps logged so far are kept as ``plan.partial.mcap`` / ``sim.partial.mcap``, a valid closed log
  with ``complete = false`` and the reason in its metadata, and **no** ``summary.json`` is written
  (``dynarm analyze DIR/sim.partial.mcap`` summarises it); the error propagates with the note
  ``partial log kept: PATH (N steps)``;
* it stops before (bad input, an interrupt during the set-up or the plan's first pass): nothing
  is written.

Only a finished run writes ``<kind>.mcap``; just before it is renamed into place, the directory's
stale ``summary.json`` and ``<kind>.partial.mcap`` (an earlier run's) are removed, so a summary
never sits next to a log it does not describe. An interrupt after that (while the summary is
computed) keeps the complete log without a summary.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from dynarm_cli.log import McapLogWriter, partial_log_path
from dynarm_cli.log.records import LogMeta
from dynarm_cli.log.scene import RobotScene
from dynarm_cli.metrics.summary import RunSummary, RunTiming, summarize, write_summary
from dynarm_cli.model.tf_tree import robot_scene
from dynarm_cli.pipeline.build import load_robot
from dynarm_cli.pipeline.flight_runs import flight_to_files
from dynarm_cli.pipeline.flight_setup import is_flight
from dynarm_cli.pipeline.plan import prepare_plan, run_plan
from dynarm_cli.pipeline.simulate import SimOutcome, prepare_simulation, run_simulation
from dynarm_cli.runs.dataset import Dataset
from dynarm_cli.runs.sources.dynarm import load_log
from dynarm_cli.scenario import Scenario

Progress = Callable[[int, int], None]
PLAN_LOG = "plan.mcap"
SIM_LOG = "sim.mcap"
SUMMARY = "summary.json"


@dataclass(frozen=True)
class RunFiles:
    """Where a run wrote its results, and its summary."""

    log: Path
    summary_path: Path
    summary: RunSummary
    #: the log as read back for the summary (what :func:`load_log` of ``log`` returns)
    dataset: Dataset | None = None


def prepare_run(s: Scenario, mode: str) -> LogMeta:
    """Build and check everything a ``plan`` or ``simulate`` run of ``s`` needs, without running
    it (fixed or floating base); its log metadata. The checks a sweep makes of every point."""
    if is_flight(s):  # base: floating (docs/flight.md)
        from dynarm_cli.pipeline.flight_plan import prepare_flight_plan
        from dynarm_cli.pipeline.flight_sim import prepare_flight_simulation

        return prepare_flight_simulation(s) if mode == "simulate" else prepare_flight_plan(s)
    return prepare_simulation(s) if mode == "simulate" else prepare_plan(s)


def remove_superseded(out_dir: Path, log_path: Path) -> None:
    """Remove what a finished run's new log supersedes: ``summary.json`` and the partial log."""
    (out_dir / SUMMARY).unlink(missing_ok=True)
    partial_log_path(log_path).unlink(missing_ok=True)


def log_scene(s: Scenario) -> RobotScene:
    """The robot the log draws (``/robot_description``, ``/tf``, thrust markers)."""
    return robot_scene(load_robot(s))


def _writer(s: Scenario, log_path: Path, meta: LogMeta) -> McapLogWriter:
    """The run's log writer, drawing the robot at the scenario's ``log.tf_rate_hz``, compressed
    as ``log.compression`` / ``log.compression_level`` say."""
    return McapLogWriter(
        log_path,
        meta,
        keep_partial=True,
        scene=log_scene(s),
        tf_rate_hz=s.log.tf_rate_hz,
        compression=s.log.compression,
        compression_level=s.log.compression_level,
    )


def _summarize_to_file(log_path: Path, out_dir: Path, timing: RunTiming | None) -> RunFiles:
    dataset = load_log(log_path)
    summary = summarize(dataset, timing)
    write_summary(summary, out_dir / SUMMARY)
    return RunFiles(log_path, out_dir / SUMMARY, summary, dataset)


def plan_to_files(s: Scenario, out_dir: Path, progress: Progress | None = None) -> RunFiles:
    """Plan ``s`` into ``out_dir/plan.mcap`` and ``out_dir/summary.json`` (module docstring)."""
    if is_flight(s):  # base: floating (docs/flight.md)
        return flight_to_files(s, out_dir, "plan", progress)
    meta = prepare_plan(s)
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / PLAN_LOG
    with _writer(s, log_path, meta) as writer:
        run_plan(s, writer.write_step, progress)
        remove_superseded(out_dir, log_path)
    return _summarize_to_file(log_path, out_dir, None)


def simulate_to_files(s: Scenario, out_dir: Path, progress: Progress | None = None) -> RunFiles:
    """Simulate ``s`` into ``out_dir/sim.mcap`` and ``out_dir/summary.json`` (module docstring)."""
    if is_flight(s):  # base: floating (docs/flight.md)
        return flight_to_files(s, out_dir, "sim", progress)
    meta = prepare_simulation(s)
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / SIM_LOG
    outcome: SimOutcome
    with _writer(s, log_path, meta) as writer:
        outcome = run_simulation(s, writer.write_step, progress)
        remove_superseded(out_dir, log_path)
    rtf = outcome.real_time_factor
    timing = RunTiming(outcome.wall_time, rtf if rtf != float("inf") else None)
    return _summarize_to_file(log_path, out_dir, timing)
