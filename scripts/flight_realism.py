#!/usr/bin/env python3
"""How hover and the aerial swing degrade under the realism options (issue #15, "Realism").

``scenarios/flight_hover.yaml`` shortened to 3 s and ``scenarios/flight_swing.yaml`` (1.5 s), the
whole-body flight controller in DART (``dynarm simulate``'s code), under:

* nominal;
* a 30 ms first-order rotor thrust lag (``sim.rotor_time_constant: 0.03``);
* noise: 0.5 N thrust, 0.001 rad / 0.01 rad/s on the joints, 1 mm / 0.001 rad on the base pose
  (``sim.thrust_noise``, ``sim.sensor_noise.{q, qd, base_position, base_attitude}``);
* a 10 % heavier simulated robot (``sim.model_mismatch.mass_scale: 1.1``);
* all together —

the same levels as ``scenarios/fig8_realism.yaml`` for the fixed base, seed 0. Prints a Markdown
table: worst base drift and attitude error, end-effector error (the true DART state; the
measured drift alongside), the peak thrust and joint-torque ratios to their limits, and whether
the run stayed within the limits or diverged.

Usage: ``python scripts/flight_realism.py [--hover-seconds 3]``. Takes a few minutes.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

ROOT = Path(__file__).resolve().parents[1]

CONDITIONS: dict[str, dict[str, Any]] = {
    "nominal": {},
    "30 ms rotor lag": {"sim.rotor_time_constant": 0.03},
    "noise": {
        "sim.thrust_noise": 0.5,
        "sim.sensor_noise.q": 0.001,
        "sim.sensor_noise.qd": 0.01,
        "sim.sensor_noise.base_position": 0.001,
        "sim.sensor_noise.base_attitude": 0.001,
    },
    "10 % mass mismatch": {"sim.model_mismatch.mass_scale": 1.1},
}
CONDITIONS["all together"] = {k: v for c in CONDITIONS.values() for k, v in c.items()}


def main() -> int:
    """Run every scenario under every condition and print the table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hover-seconds", type=float, default=3.0, help="hover length [s]")
    args = parser.parse_args()
    from dynarm_cli.errors import SimulationDivergedError
    from dynarm_cli.pipeline.flight_sim import run_flight_simulation
    from dynarm_cli.scenario import load_scenario
    from dynarm_cli.scenario.edit import with_edits

    hover = load_scenario(ROOT / "scenarios" / "flight_hover.yaml")
    hold = args.hover_seconds - hover.task.duration
    tasks = {
        f"hover {args.hover_seconds:g} s": with_edits(hover, {"task.hold_after": hold}),
        "swing": load_scenario(ROOT / "scenarios" / "flight_swing.yaml"),
    }
    print(
        "| task | realism | base drift [mm] (measured) | attitude [deg] | ee error [mm] "
        "| peak thrust / max | peak torque / peak | outcome |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for task, base in tasks.items():
        for condition, edits in CONDITIONS.items():
            s = with_edits(base, {"sim.seed": 0, **edits})
            start = time.perf_counter()
            try:
                o = run_flight_simulation(s, lambda rec: None)
            except SimulationDivergedError as exc:
                print(f"| {task} | {condition} | – | – | – | – | – | diverged: {exc} |")
                continue
            within = o.max_thrust_ratio <= 1.0 + 1e-9 and o.max_torque_ratio <= 1.0 + 1e-9
            outcome = "within limits" if within else "LIMITS EXCEEDED"
            if within and o.max_thrust_ratio >= 1.0 - 1e-6:
                outcome += " (thrust saturates)"
            print(
                f"| {task} | {condition} | {o.max_base_position_error * 1e3:.2f} "
                f"({o.max_base_position_error_meas * 1e3:.2f}) "
                f"| {np.degrees(o.max_base_attitude_error):.3f} | {o.max_ee_error * 1e3:.2f} "
                f"| {o.max_thrust_ratio:.3f} | {o.max_torque_ratio:.3f} "
                f"| {outcome} |",
                flush=True,
            )
            print(f"  ({task}, {condition}: {time.perf_counter() - start:.0f} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
