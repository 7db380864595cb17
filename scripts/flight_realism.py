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

A second table runs the mass-mismatch conditions (10 % heavier; all together) with the base PD
alone and with the base task's integral action (``flight.base_ki``, :data:`INTEGRAL_GAIN`): the
worst and the final (last cycle) base drift and end-effector error.

Usage: ``python scripts/flight_realism.py [--hover-seconds 3] [--table realism|integrator|both]``.
Takes a few minutes.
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


#: ``flight.base_ki`` [1/s³] of the integrator table, per task: near the fastest slowest pole of
#: s³ + kd s² + kp s + ki at each task's base gains (hover 25, 10: poles −6.7, −1.6 ± 0.6j;
#: swing 100, 20: −13.8, −3.1 ± 2.2j).
INTEGRAL_GAIN = {"hover": 20.0, "swing": 200.0}
INTEGRATOR_CONDITIONS = ("10 % mass mismatch", "all together")


def main() -> int:
    """Run every scenario under every condition and print the table(s)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--hover-seconds", type=float, default=3.0, help="hover length [s]")
    parser.add_argument(
        "--table",
        choices=("realism", "integrator", "both"),
        default="both",
        help="the realism table, the integrator table (flight.base_ki on vs off), or both",
    )
    args = parser.parse_args()
    from dynarm_cli.scenario import load_scenario
    from dynarm_cli.scenario.edit import with_edits

    hover = load_scenario(ROOT / "scenarios" / "flight_hover.yaml")
    hold = args.hover_seconds - hover.task.duration
    tasks = {
        f"hover {args.hover_seconds:g} s": with_edits(hover, {"task.hold_after": hold}),
        "swing": load_scenario(ROOT / "scenarios" / "flight_swing.yaml"),
    }
    if args.table in ("realism", "both"):
        _realism_table(tasks)
    if args.table in ("integrator", "both"):
        if args.table == "both":
            print()
        _integrator_table(tasks)
    return 0


def _run(s: Any) -> tuple[Any, Any]:
    """(outcome, last record) of one flight simulation, or (None, the divergence message)."""
    from dynarm_cli.errors import SimulationDivergedError
    from dynarm_cli.pipeline.flight_sim import run_flight_simulation

    last: list[Any] = [None]

    def keep(rec: Any) -> None:
        last[0] = rec

    try:
        return run_flight_simulation(s, keep), last[0]
    except SimulationDivergedError as exc:
        return None, str(exc)


def _outcome(o: Any) -> str:
    within = o.max_thrust_ratio <= 1.0 + 1e-9 and o.max_torque_ratio <= 1.0 + 1e-9
    outcome = "within limits" if within else "LIMITS EXCEEDED"
    if within and o.max_thrust_ratio >= 1.0 - 1e-6:
        outcome += " (thrust saturates)"
    return outcome


def _realism_table(tasks: dict[str, Any]) -> None:
    from dynarm_cli.scenario.edit import with_edits

    print(
        "| task | realism | base drift [mm] (measured) | attitude [deg] | ee error [mm] "
        "| peak thrust / max | peak torque / peak | outcome |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for task, base in tasks.items():
        for condition, edits in CONDITIONS.items():
            s = with_edits(base, {"sim.seed": 0, **edits})
            start = time.perf_counter()
            o, _ = _run(s)
            if o is None:
                print(f"| {task} | {condition} | – | – | – | – | – | diverged: {_} |")
                continue
            print(
                f"| {task} | {condition} | {o.max_base_position_error * 1e3:.2f} "
                f"({o.max_base_position_error_meas * 1e3:.2f}) "
                f"| {np.degrees(o.max_base_attitude_error):.3f} | {o.max_ee_error * 1e3:.2f} "
                f"| {o.max_thrust_ratio:.3f} | {o.max_torque_ratio:.3f} "
                f"| {_outcome(o)} |",
                flush=True,
            )
            print(f"  ({task}, {condition}: {time.perf_counter() - start:.0f} s)", file=sys.stderr)


def _integrator_table(tasks: dict[str, Any]) -> None:
    """The mass-mismatch conditions with the base PD alone and with ``flight.base_ki``: worst
    and final (last cycle) base drift of the true state, attitude, ee error, peak thrust."""
    from dynarm_cli.scenario.edit import with_edits

    print(
        "| task | realism | base_ki [1/s³] | base drift [mm] worst / final | attitude [deg] "
        "| ee error [mm] worst / final | peak thrust / max | outcome |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for task, base in tasks.items():
        ki_on = INTEGRAL_GAIN[task.split()[0]]
        for condition in INTEGRATOR_CONDITIONS:
            for ki in (0.0, ki_on):
                edits = {"sim.seed": 0, **CONDITIONS[condition], "flight.base_ki": ki}
                s = with_edits(base, edits)
                start = time.perf_counter()
                o, last = _run(s)
                if o is None:
                    print(f"| {task} | {condition} | {ki:g} | – | – | – | – | diverged: {last} |")
                    continue
                p0 = np.asarray(s.flight.base_position, dtype=float)
                drift = float(np.linalg.norm(last.base_pose[:3] - p0))
                ee = float(np.linalg.norm(last.ee_pos - last.ee_pos_target))
                print(
                    f"| {task} | {condition} | {ki:g} "
                    f"| {o.max_base_position_error * 1e3:.2f} / {drift * 1e3:.2f} "
                    f"| {np.degrees(o.max_base_attitude_error):.3f} "
                    f"| {o.max_ee_error * 1e3:.2f} / {ee * 1e3:.2f} "
                    f"| {o.max_thrust_ratio:.3f} | {_outcome(o)} |",
                    flush=True,
                )
                print(
                    f"  ({task}, {condition}, ki {ki:g}: {time.perf_counter() - start:.0f} s)",
                    file=sys.stderr,
                )


if __name__ == "__main__":
    sys.exit(main())
