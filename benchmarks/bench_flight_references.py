"""The flight's joint references planned ahead (issue #15): the compiled block plan against the
planner stepped cycle by cycle, side by side in one process.

Run: ``python benchmarks/bench_flight_references.py [--repeat N]``. For the shipped hover (10 s)
and aerial swing (1.5 s), plans every cycle's references (q_des, q̇_des, q̈_ff) the way
``run_flight_simulation`` does (:class:`~dynarm_cli.pipeline.flight_setup.JointReferencePlan`,
blocks of 500), once with ``compiled=False`` (``JointPlanner.step`` per cycle, the path before)
and once compiled, interleaved run by run, and prints the median µs per cycle of each (the plan's
own ``plan_time``: the blocks, not the set-up) and the largest difference between the two.
The first run of each (numba's cache load, the planner's first solve) is not counted.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from dynarm_cli.pipeline.flight_setup import JointReferencePlan, flight_setup
from dynarm_cli.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def plan_once(name: str, compiled: bool) -> tuple[float, float, np.ndarray]:
    """(wall µs per cycle of the blocks, CPU µs per cycle of the whole plan incl. ``at``,
    references (N, 3, Nq)) of one plan of the scenario."""
    setup = flight_setup(load_scenario(ROOT / "scenarios" / f"{name}.yaml"), "sim")
    pos, vel, acc = setup.trajectory.sample_many(setup.times)
    plan = JointReferencePlan(
        setup.planner, setup.base_position, pos, vel, acc, setup.times, compiled=compiled
    )
    n = len(setup.times)
    rows = []
    cpu = time.thread_time()
    for k in range(n):
        rows.append(plan.at(k))
    cpu = time.thread_time() - cpu
    refs = np.array([np.stack(r) for r in rows])
    return plan.plan_time / n * 1e6, cpu / n * 1e6, refs


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5, help="runs of each, interleaved")
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f}; median of {args.repeat} interleaved runs")
    for name in ("flight_hover", "flight_swing"):
        plan_once(name, False), plan_once(name, True)  # warm-up
        old, new, old_cpu, new_cpu, worst, exact = [], [], [], [], 0.0, True
        for _ in range(args.repeat):
            t_old, c_old, r_old = plan_once(name, False)
            t_new, c_new, r_new = plan_once(name, True)
            old.append(t_old)
            new.append(t_new)
            old_cpu.append(c_old)
            new_cpu.append(c_new)
            worst = max(worst, float(np.abs(r_old - r_new).max()))
            exact = exact and bool(np.array_equal(r_old.view(np.uint64), r_new.view(np.uint64)))
        o, c = statistics.median(old), statistics.median(new)
        print(
            f"{name:13s} plan_time: per-cycle planner {o:6.2f} µs/cycle (min {min(old):6.2f}), "
            f"compiled {c:5.2f} (min {min(new):5.2f}), {o / c:4.1f}×; CPU incl. at(): "
            f"{statistics.median(old_cpu):6.2f} vs {statistics.median(new_cpu):5.2f} µs/cycle; "
            f"max |Δ| {worst:.3g}{' (bit for bit)' if exact else ' (zeros may differ in sign)'}"
        )
    sys.stdout.flush()


if __name__ == "__main__":
    main()
