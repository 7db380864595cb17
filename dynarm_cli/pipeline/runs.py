"""Run a scenario into files: the log, its summary, atomically (shared by the CLI and sweeps).

The summary is that of the run as every consumer reads it: the log just written, loaded through
the dynarm adapter (:func:`~dynarm_cli.runs.sources.dynarm.load_log`) and summarised by
:func:`~dynarm_cli.metrics.summary.summarize`, the call ``dynarm analyze`` makes too.

* :func:`plan_to_files` — ``plan.mcap`` + ``summary.json``; a failing plan leaves neither.
* :func:`simulate_to_files` — ``sim.mcap`` + ``summary.json`` (with the wall time and real-time
  factor in ``timing``); a
  diverged simulation leaves a valid, closed partial log marked incomplete and its summary, and
  the error propagates.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

from dynarm_cli.log import McapLogWriter
from dynarm_cli.metrics.summary import RunSummary, RunTiming, summarize, write_summary
from dynarm_cli.pipeline.plan import prepare_plan, run_plan
from dynarm_cli.pipeline.simulate import SimOutcome, prepare_simulation, run_simulation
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


def plan_to_files(s: Scenario, out_dir: Path, progress: Progress | None = None) -> RunFiles:
    """Plan ``s`` into ``out_dir/plan.mcap`` and ``out_dir/summary.json``."""
    meta = prepare_plan(s)
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / PLAN_LOG
    with McapLogWriter(log_path, meta) as writer:
        run_plan(s, writer.write_step, progress)
    summary = summarize(load_log(log_path))
    write_summary(summary, out_dir / SUMMARY)
    return RunFiles(log_path, out_dir / SUMMARY, summary)


def simulate_to_files(s: Scenario, out_dir: Path, progress: Progress | None = None) -> RunFiles:
    """Simulate ``s`` into ``out_dir/sim.mcap`` and ``out_dir/summary.json``."""
    meta = prepare_simulation(s)
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / SIM_LOG
    outcome: SimOutcome | None = None
    writer = McapLogWriter(log_path, meta, keep_partial=True)
    try:
        with writer:
            outcome = run_simulation(s, writer.write_step, progress)
    finally:
        if writer.written:  # not a log of an earlier run left in out_dir
            timing = None
            if outcome is not None:
                rtf = outcome.real_time_factor
                timing = RunTiming(outcome.wall_time, rtf if rtf != float("inf") else None)
            summary = summarize(load_log(log_path), timing)
            write_summary(summary, out_dir / SUMMARY)
    return RunFiles(log_path, out_dir / SUMMARY, summary)
