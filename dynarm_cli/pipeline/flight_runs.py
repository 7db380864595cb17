"""Run a ``base: floating`` scenario into files (the flight branch of :mod:`~dynarm_cli.pipeline.runs`).

The same rules as fixed-base runs (``plan.mcap`` / ``sim.mcap`` + ``summary.json``, partial logs,
atomic writes), with the flight channels (:mod:`dynarm_cli.log.flight_channels`) in the log and
the flight numbers in ``flight.json``: the worst base position [m] and attitude [rad] errors, the
worst end-effector error [m], the same three at the last step (``final_*``), the worst dynamics
residual over all rows [N, N·m] (plan) and the largest thrust and joint-torque ratios to their
limits (simulation). ``summary.json`` carries the same numbers in its ``flight_metrics`` section
(:mod:`dynarm_cli.metrics.flight`), the metrics a sweep's table and gates read.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import asdict, replace
from pathlib import Path
from typing import TYPE_CHECKING

from dynarm_cli.log.atomic import atomic_write
from dynarm_cli.log.flight_channels import FlightLogWriter, FlightStepRecord
from dynarm_cli.log.records import StepRecord
from dynarm_cli.metrics.flight import final_errors, flight_metrics
from dynarm_cli.metrics.summary import RunTiming, summarize, write_summary
from dynarm_cli.runs.sources.dynarm import load_log
from dynarm_cli.scenario import Scenario

if TYPE_CHECKING:
    from dynarm_cli.pipeline.runs import RunFiles

Progress = Callable[[int, int], None]
FLIGHT_JSON = "flight.json"


def flight_to_files(
    s: Scenario, out_dir: Path, kind: str, progress: Progress | None = None
) -> RunFiles:
    """Plan (``kind="plan"``) or simulate (``"sim"``) the flight scenario ``s`` into ``out_dir``."""
    from dynarm_cli.pipeline.flight_plan import run_flight_plan
    from dynarm_cli.pipeline.flight_setup import flight_setup
    from dynarm_cli.pipeline.flight_sim import flight_sim_setup, run_flight_simulation
    from dynarm_cli.pipeline.runs import PLAN_LOG, SIM_LOG, SUMMARY, RunFiles, remove_superseded

    # built once: its metadata heads the log, and the run uses it (not built again)
    setup = flight_setup(s, "plan") if kind == "plan" else flight_sim_setup(s)
    meta = setup.meta
    out_dir.mkdir(parents=True, exist_ok=True)
    log_path = out_dir / (PLAN_LOG if kind == "plan" else SIM_LOG)
    last: list[FlightStepRecord] = []

    def sink(rec: StepRecord) -> None:
        writer.write_step(rec)
        if isinstance(rec, FlightStepRecord):
            last[:] = [rec]

    with FlightLogWriter(
        log_path,
        meta,
        sim=kind == "sim",
        keep_partial=True,
        compression=s.log.compression,
        compression_level=s.log.compression_level,
    ) as writer:
        if kind == "plan":
            outcome: object = run_flight_plan(s, sink, progress, setup=setup)
        else:
            outcome = run_flight_simulation(s, sink, progress, setup=setup)
        remove_superseded(out_dir, log_path)
        (out_dir / FLIGHT_JSON).unlink(missing_ok=True)
    numbers = {k: v for k, v in asdict(outcome).items() if k != "meta"}  # type: ignore[call-overload]
    if last:
        r = last[0]
        numbers.update(final_errors(r.base_pose, r.base_pose_target, r.ee_pos, r.ee_pos_target))
    timing = None
    if kind == "sim":
        rtf = numbers["sim_time"] / numbers["wall_time"] if numbers["wall_time"] > 0 else None
        timing = RunTiming(numbers["wall_time"], rtf)
    dataset = load_log(log_path)
    summary = replace(summarize(dataset, timing), flight_metrics=flight_metrics(numbers))
    write_summary(summary, out_dir / SUMMARY)
    with atomic_write(out_dir / FLIGHT_JSON) as tmp:
        tmp.write_text(json.dumps(numbers, indent=2) + "\n", encoding="utf-8")
    return RunFiles(log_path, out_dir / SUMMARY, summary, dataset)
