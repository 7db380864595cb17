"""Flight closed-loop benchmark (issue #15, "Speed"): real-time factors side by side in one run.

Run: ``python benchmarks/bench_flight_loop.py [--repeat N] [--hover-s S]``. Prints the median over
N runs, interleaved run by run so a busy phase of the shared machine hits every row alike, of

* **flight closed loop** (``dynarm simulate`` of a ``base: floating`` scenario, whole-body
  controller: the terms, both flight ID stages, the gimbal steering, DART, and the log written
  to an MCAP file in a temporary folder — everything but the set-up) on the hover (shortened to
  ``--hover-s`` seconds, default 2; the shipped one is 10 s) and the aerial swing, each with the
  shipped scenario's solver (``clarabel``: the cone form) and with the polyhedral form through
  daqp (``--solver daqp``), and the multirotor baseline on the swing; the swing with both
  solvers and ``flight.qp_shortcut: false`` (every step through the backends, as when a limit
  binds); the same without the log;
  and with the joint references planned ahead of the cycles counted in;
* **DART alone, flyer**: ``DartFlyer.apply`` + ``step`` replaying the hover's applied commands
  from its initial state;
* **fixed-base closed loop**: ``bench_sim.py``'s integrated controller on Fig. 5 case C (no log);

then where the time of one flight step goes (one instrumented hover run, shipped solver, with
the log). Target: the flight closed loop ≥ 5× real time on this machine.
"""

from __future__ import annotations

import argparse
import math
import os
import statistics
import sys
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import emit

from dynarm_cli.log.flight_channels import FlightLogWriter
from dynarm_cli.log.records import StepRecord
from dynarm_cli.pipeline.flight_sim import FlightSimOutcome, run_flight_simulation
from dynarm_cli.pipeline.simulate import run_simulation
from dynarm_cli.scenario import Scenario, load_scenario
from dynarm_cli.scenario.edit import with_edits

ROOT = Path(__file__).resolve().parents[1]
TARGET_RTF = 5.0


def _discard(_record: StepRecord) -> None:
    """A sink that keeps nothing."""


def logged_run(s: Scenario, folder: Path) -> FlightSimOutcome:
    """One flight simulation writing its log (``FlightLogWriter``, as ``dynarm simulate``)."""
    from dynarm_cli.pipeline.flight_sim import prepare_flight_simulation

    meta = prepare_flight_simulation(s)
    path = folder / "sim.mcap"
    path.unlink(missing_ok=True)
    with FlightLogWriter(path, meta, sim=True, keep_partial=True) as writer:
        out = run_flight_simulation(s, writer.write_step)
    return out


def _with_plan(out: FlightSimOutcome) -> float:
    """The RTF with the plan ahead counted (an older tree has no plan ahead: the RTF)."""
    return float(getattr(out, "real_time_factor_with_plan", out.real_time_factor))


def scenarios(hover_s: float) -> dict[str, Scenario]:
    """The flight tasks, shipped solver and polyhedral/daqp."""
    hover = load_scenario(ROOT / "scenarios" / "flight_hover.yaml")
    hover = with_edits(hover, {"task.hold_after": hover_s - hover.task.duration}, label="")
    swing = load_scenario(ROOT / "scenarios" / "flight_swing.yaml")
    out = {}
    for name, s in (("hover", hover), ("swing", swing)):
        out[f"{name} {s.id.solver}"] = s
        out[f"{name} daqp"] = with_edits(s, {"id.solver": "daqp"}, label="")
    out["swing multirotor"] = with_edits(swing, {"flight.controller": "multirotor"}, label="")
    if "qp_shortcut" in type(swing.flight).model_fields:  # an older tree has no shortcut
        for solver in (swing.id.solver, "daqp"):
            out[f"swing {solver} no shortcut"] = with_edits(
                swing, {"id.solver": solver, "flight.qp_shortcut": False}, label=""
            )
    return out


#: The direction stage's rates of the multi-rate rows [Hz] (``flight.direction_rate_hz``).
DIRECTION_RATES_HZ = (1000.0, 500.0, 250.0, 100.0)


def direction_rate_scenarios() -> dict[str, Scenario]:
    """The swing (shipped solver) with the direction stage at :data:`DIRECTION_RATES_HZ`."""
    swing = load_scenario(ROOT / "scenarios" / "flight_swing.yaml")
    if "direction_rate_hz" not in type(swing.flight).model_fields:  # an older tree
        return {}
    return {
        f"swing dir {rate:g} Hz": with_edits(swing, {"flight.direction_rate_hz": rate}, label="")
        for rate in DIRECTION_RATES_HZ
    }


#: The parts of a flight step timed by :func:`breakdown` (module, dotted name, label).
PARTS = (
    ("dynarm_cli.pipeline.flight_setup", "JointReferencePlan._plan_block", "references (ahead)"),
    ("dynarm_cli.model.floating", "FlightModel.compute", "terms (M, h, B, axes, ee)"),
    ("dynarm_cli.control.flight_qp", "FlightID.solve", "flight ID solves (both stages)"),
    ("dynarm_cli.control.flight_controller", "FlightController.step", "controller (incl. solves)"),
    ("dynarm_cli.sim.dart_flyer", "DartFlyer.state", "DART state read"),
    ("dynarm_cli.sim.dart_flyer", "DartFlyer.apply", "DART apply"),
    ("dynarm_cli.sim.dart_flyer", "DartFlyer.step", "DART step"),
    ("dynarm_cli.log.flight_channels", "FlightLogWriter.write_step", "log write"),
)


def breakdown(s: Scenario, folder: Path) -> tuple[float, dict[str, float]]:
    """(µs per step of the logged loop, µs per step of each part) from one instrumented run."""
    import importlib

    spent: dict[str, float] = {}
    restore = []
    for module_name, dotted, label in PARTS:
        module = importlib.import_module(module_name)
        cls_name, attr = dotted.split(".")
        holder = getattr(module, cls_name, None)
        if holder is None or not hasattr(holder, attr):  # an older tree (a "before" run)
            continue
        original = holder.__dict__.get(attr) or getattr(holder, attr)
        spent[label] = 0.0

        def timed(*a: Any, _f: Callable[..., Any] = original, _label: str = label, **k: Any) -> Any:
            t0 = time.perf_counter()
            out = _f(*a, **k)
            spent[_label] += time.perf_counter() - t0
            return out

        setattr(holder, attr, timed)
        restore.append((holder, attr, original))
    try:
        out = logged_run(s, folder)
    finally:
        for holder, attr, original in restore:
            setattr(holder, attr, original)
    n = out.steps
    return out.wall_time / n * 1e6, {k: v / n * 1e6 for k, v in spent.items()}


def dart_alone_us(s: Scenario, commands: list[tuple[Any, Any]], first: StepRecord) -> float:
    """µs per step of ``DartFlyer.apply`` + ``step`` replaying ``commands`` from the run's start."""
    import numpy as np

    from dynarm_cli.model.robot import RobotModel
    from dynarm_cli.sim.dart_flyer import DartFlyer

    robot = RobotModel.from_file(s.robot_file)
    flyer = DartFlyer(robot, s.rate_hz)
    q0 = np.concatenate([first.base_pose, first.q_true])
    v0 = np.concatenate([first.base_twist, first.qd_true])
    flyer.set_state(q0, v0)
    t0 = time.perf_counter()
    for tau, lam in commands:
        flyer.apply(tau, lam)
        flyer.step()
    return (time.perf_counter() - t0) / len(commands) * 1e6


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--hover-s", type=float, default=2.0, help="hover length [s]")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    runs = scenarios(args.hover_s)
    rated = direction_rate_scenarios()
    fixed = load_scenario(ROOT / "scenarios" / "fig5_case_C.yaml")
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        records: list[StepRecord] = []
        hover_name = next(iter(runs))
        run_flight_simulation(runs[hover_name], records.append)  # warm-up: compiled kernels
        for s in runs.values():
            run_flight_simulation(s, _discard)
        run_simulation(fixed, _discard)
        commands = [(r.tau_applied, r.thrust_applied) for r in records]
        logged: dict[str, list[FlightSimOutcome]] = {k: [] for k in runs}
        bare: dict[str, list[FlightSimOutcome]] = {k: [] for k in runs}
        dart_us: list[float] = []
        fixed_rtf: list[float] = []
        rated_runs: dict[str, list[FlightSimOutcome]] = {k: [] for k in rated}
        for _ in range(args.repeat):
            for name, s in runs.items():
                logged[name].append(logged_run(s, folder))
                bare[name].append(run_flight_simulation(s, _discard))
            for name, s in rated.items():
                rated_runs[name].append(logged_run(s, folder))
            dart_us.append(dart_alone_us(runs[hover_name], commands, records[0]))
            fixed_rtf.append(run_simulation(fixed, _discard).real_time_factor)
        load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
        dart_med = statistics.median(dart_us)
        dart_rtf = 1e6 / (dart_med * runs[hover_name].rate_hz)
        fixed_med = statistics.median(fixed_rtf)
        print(
            f"(medians of {args.repeat} interleaved runs; load {load:.2f}; hover {args.hover_s:g} s)"
        )
        print(
            f"{'flight closed loop':22s} {'RTF':>7s} {'µs/step':>8s} {'no log':>7s} "
            f"{'w/ plan':>8s} {'/ DART':>7s} {'/ fixed':>8s}  target ≥ {TARGET_RTF:g}×"
        )
        for name in runs:
            rtf = statistics.median(o.real_time_factor for o in logged[name])
            rtf_bare = statistics.median(o.real_time_factor for o in bare[name])
            rtf_plan = statistics.median(_with_plan(o) for o in logged[name])
            us = 1e6 / (rtf * runs[name].rate_hz)
            met = "yes" if rtf >= TARGET_RTF else "NO"
            print(
                f"{name:22s} {rtf:7.2f} {us:8.1f} {rtf_bare:7.2f} {rtf_plan:8.2f} "
                f"{rtf / dart_rtf:7.3f} {rtf / fixed_med:8.3f}  {met}"
            )
            key = name.replace(" ", "_")
            emit(f"flight_loop_rtf_{key}", rtf)
            emit(f"flight_loop_rtf_plan_{key}", rtf_plan)
        print(f"{'DART alone, flyer':22s} {dart_rtf:7.2f} {dart_med:8.1f}")
        if rated:
            print(
                f"\n{'multi-rate direction':22s} {'RTF':>7s} {'µs/step':>8s} {'ee mm':>7s} "
                f"{'base mm':>8s} {'base °':>7s}  (swing, logged; flight.direction_rate_hz)"
            )
        for name, outs in rated_runs.items():
            rtf = statistics.median(o.real_time_factor for o in outs)
            o = outs[0]  # the errors are the same in every run
            print(
                f"{name:22s} {rtf:7.2f} {1e6 / (rtf * rated[name].rate_hz):8.1f} "
                f"{o.max_ee_error * 1e3:7.2f} {o.max_base_position_error * 1e3:8.2f} "
                f"{math.degrees(o.max_base_attitude_error):7.3f}"
            )
            emit(f"flight_loop_rtf_{name.replace(' ', '_')}", rtf)
        print(f"{'fixed-base loop, Fig.5':22s} {fixed_med:7.2f} {1e6 / (fixed_med * 1000):8.1f}")
        emit("flight_dart_rtf", dart_rtf)
        emit("flight_fixed_loop_rtf", fixed_med)
        total, parts = breakdown(runs[hover_name], folder)
    print(f"\nWhere a flight step goes ({hover_name}, logged, one instrumented run), µs per step:")
    for label, us in parts.items():
        print(f"  {label:34s} {us:7.1f}")
    print(f"  {'loop total (references excluded)':34s} {total:7.1f}")


if __name__ == "__main__":
    main()
