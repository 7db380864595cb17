"""Plan benchmark: the 1 s Fig. 5 task at 1 kHz, per backend and form; prints medians.

Run: ``python benchmarks/bench_plan.py [--repeat N]``. Figures: end-to-end plan time [ms] (IK +
references + dynamics terms + ID for 1001 steps, no log I/O) and the ID solve median per step [µs].
"""

from __future__ import annotations

import argparse
import statistics
import time
import warnings

from dynarm_cli.control.solvers import installed_solvers
from dynarm_cli.log.records import StepRecord
from dynarm_cli.pipeline.plan import run_plan
from dynarm_cli.scenario import default_scenario, with_overrides


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    base = default_scenario()
    print(f"{'solver':10s} {'form':8s} {'plan [ms]':>10s} {'ID median [us]':>15s}")
    for solver in installed_solvers():
        for form in ("reduced", "full"):
            s = with_overrides(base, solver=solver, form=form)
            totals, solves = [], []
            for _ in range(args.repeat):
                recs: list[StepRecord] = []
                start = time.perf_counter()
                run_plan(s, recs.append)
                totals.append(time.perf_counter() - start)
                solves.extend(r.solve_time for r in recs)
            print(
                f"{solver:10s} {form:8s} {1e3 * statistics.median(totals):10.1f} "
                f"{1e6 * statistics.median(solves):15.1f}"
            )


if __name__ == "__main__":
    main()
