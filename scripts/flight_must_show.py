#!/usr/bin/env python3
"""The must-show numbers of issue #15 that slice 5 covers, from the shipped scenarios.

1. Planned flight (``scenarios/flight_swing.yaml``, ``dynarm plan``'s code): the dynamics residual
   on all rows (base rows included), the limits, and the cone (Clarabel) against the polyhedral
   form (daqp): largest thrust and torque differences.
2. Hover in DART for 10 s (``scenarios/flight_hover.yaml``): base drift and attitude error.
3. The aerial swing in DART (``scenarios/flight_swing.yaml``), the whole-body flight controller
   and the multirotor baseline side by side: end-effector error, base deviation, thrust and
   joint-torque peaks against their limits.

Usage: ``python scripts/flight_must_show.py [--skip-hover]``. Takes a few minutes (the 10 s hover
is 10 000 DART steps with two QPs each).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    """Run the three measurements and print them."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-hover", action="store_true", help="skip the 10 s hover")
    args = parser.parse_args()
    from dynarm_cli.log.records import StepRecord
    from dynarm_cli.pipeline.flight_plan import run_flight_plan
    from dynarm_cli.pipeline.flight_sim import run_flight_simulation
    from dynarm_cli.scenario import load_scenario

    swing = load_scenario(ROOT / "scenarios" / "flight_swing.yaml")
    plans: dict[str, list[StepRecord]] = {}
    for solver in ("clarabel", "daqp"):
        s = swing.model_copy(update={"id": swing.id.model_copy(update={"solver": solver})})
        records: list[StepRecord] = []
        out = run_flight_plan(s, records.append)
        plans[solver] = records
        tau = np.array([r.tau for r in records])
        thrust = np.array([r.thrust for r in records])
        lo, hi = out.meta.torque_min, out.meta.torque_max
        print(
            f"plan flight_swing [{solver}]: {out.steps} steps, max residual (all rows) "
            f"{out.max_residual:.1e} N·m, base {out.max_base_position_error * 1e3:.3f} mm / "
            f"{np.degrees(out.max_base_attitude_error):.4f} deg, ee {out.max_ee_error * 1e3:.2f} "
            f"mm, torque within limits {bool(np.all((tau >= lo - 1e-9) & (tau <= hi + 1e-9)))}, "
            f"peak thrust {thrust.max():.2f} N of {out.meta.thrust_max.max():g} N"
        )
    d_thrust = max(
        float(np.abs(a.thrust - b.thrust).max())
        for a, b in zip(plans["clarabel"], plans["daqp"], strict=True)
    )
    d_tau = max(
        float(np.abs(a.tau - b.tau).max())
        for a, b in zip(plans["clarabel"], plans["daqp"], strict=True)
    )
    print(f"backends agree: max |Δthrust| {d_thrust:.1e} N, max |Δτ| {d_tau:.1e} N·m")
    runs = [("flight_swing", "whole_body"), ("flight_swing", "multirotor")]
    if not args.skip_hover:
        runs.insert(0, ("flight_hover", "whole_body"))
    for name, controller in runs:
        s = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
        s = s.model_copy(update={"flight": s.flight.model_copy(update={"controller": controller})})
        start = time.perf_counter()
        o = run_flight_simulation(s, lambda rec: None)
        print(
            f"DART {name} [{controller}] {o.sim_time:g} s: base {o.max_base_position_error * 1e3:.2f}"
            f" mm / {np.degrees(o.max_base_attitude_error):.3f} deg, ee "
            f"{o.max_ee_error * 1e3:.2f} mm, peak thrust {o.max_thrust_ratio:.2f} x max, peak "
            f"skeleton torque {o.max_torque_ratio:.3f} x peak, wall "
            f"{time.perf_counter() - start:.0f} s"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
