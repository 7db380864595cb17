"""The flight controller's step alone (issue #15, "Speed"): both flight ID stages and the rest.

Run: ``python benchmarks/bench_flight_controller.py [--repeat N] [--hover-s S]``. Records the
inputs of every :meth:`FlightController.step` of one closed-loop run (DART, the shipped hover
shortened to ``--hover-s`` seconds and the swing, each with the shipped solver and with
polyhedral/daqp), then replays them into fresh controllers with the unconstrained shortcut on
(the default) and off (every step through the backends), interleaved step by step so a busy
phase of the shared machine hits both alike. Prints the median µs per step over N replays, the
steps the shortcut answered, and the largest difference of the commands between the two.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import sys
import time
import warnings
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from _results import emit
from bench_flight_loop import scenarios

from dynarm_cli.control.flight_controller import FlightCommand, FlightController
from dynarm_cli.pipeline.flight_sim import run_flight_simulation
from dynarm_cli.scenario import Scenario

Call = tuple[Any, ...]


def record(s: Scenario) -> tuple[tuple[Any, ...], list[Call]]:
    """(the controller's constructor arguments, the inputs of each step) of one run of ``s``."""
    init, step = FlightController.__init__, FlightController.step
    built: list[tuple[Any, ...]] = []
    calls: list[Call] = []

    def recording_init(self: FlightController, *a: Any, **k: Any) -> None:
        built.append(copy.deepcopy((a, k)))
        init(self, *a, **k)

    def recording_step(
        self: FlightController, q: Any, v: Any, t: float = 0.0, terms: Any = None, **k: Any
    ) -> FlightCommand:
        refs = (self.joint_reference, self.joint_velocity_reference)
        calls.append((q.copy(), v.copy(), t, terms, k, *(r.copy() for r in refs)))
        calls[-1] += (self.joint_acceleration_reference.copy(),)
        return step(self, q, v, t, terms, **k)

    FlightController.__init__ = recording_init  # type: ignore[method-assign]
    FlightController.step = recording_step  # type: ignore[method-assign]
    try:
        run_flight_simulation(s, lambda _r: None)
    finally:
        FlightController.__init__ = init  # type: ignore[method-assign]
        FlightController.step = step  # type: ignore[method-assign]
    return built[0], calls


def replay(
    built: tuple[Any, ...], calls: list[Call], shortcut: tuple[bool, ...]
) -> tuple[list[list[float]], list[list[FlightCommand]]]:
    """Step times [s] and commands of fresh controllers (one per ``shortcut`` flag), stepped
    interleaved through the recorded inputs."""
    ctrls = []
    for flag in shortcut:
        a, k = copy.deepcopy(built)
        ctrl = FlightController(*a, **k)
        ctrl.direction_id.skip_qp_when_inactive = flag
        ctrl.applied_id.skip_qp_when_inactive = flag
        ctrls.append(ctrl)
    times: list[list[float]] = [[] for _ in ctrls]
    commands: list[list[FlightCommand]] = [[] for _ in ctrls]
    for i, (q, v, t, terms, kw, q_ref, qd_ref, qdd_ref) in enumerate(calls):
        for j, ctrl in enumerate(ctrls):
            ctrl.joint_reference[:] = q_ref
            ctrl.joint_velocity_reference[:] = qd_ref
            ctrl.joint_acceleration_reference[:] = qdd_ref
            start = time.perf_counter()
            cmd = ctrl.step(q, v, t, terms, **kw)
            times[j].append(time.perf_counter() - start)
            commands[j].append(cmd)
            if i == 0 and ctrl.base_integrator is not None:
                ctrl.base_integrator.reset()  # as run_flight_simulation after its first step
    return times, commands


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--hover-s", type=float, default=2.0, help="hover length [s]")
    args = parser.parse_args()
    warnings.simplefilter("ignore")
    runs = {k: s for k, s in scenarios(args.hover_s).items() if "multirotor" not in k}
    print(f"{'controller step':16s} {'shortcut':>9s} {'backends':>9s} {'saved':>7s} "
          f"{'answered':>9s} {'max |Δλ| N':>11s} {'max |Δτ| N·m':>13s}")  # fmt: skip
    for name, s in runs.items():
        built, calls = record(s)
        on: list[float] = []
        off: list[float] = []
        for _ in range(args.repeat):
            (t_on, t_off), (c_on, c_off) = replay(built, calls, (True, False))
            on += t_on
            off += t_off
        answered = sum(
            c.applied.status == "unconstrained" and c.direction.status == "unconstrained"
            for c in c_on
        )
        d_thrust = max(
            float(np.abs(a.thrust - b.thrust).max()) for a, b in zip(c_on, c_off, strict=True)
        )
        d_tau = max(float(np.abs(a.tau - b.tau).max()) for a, b in zip(c_on, c_off, strict=True))
        us_on, us_off = statistics.median(on) * 1e6, statistics.median(off) * 1e6
        print(
            f"{name:16s} {us_on:9.1f} {us_off:9.1f} {us_off - us_on:7.1f} "
            f"{answered:4d}/{len(c_on):<4d} {d_thrust:11.2g} {d_tau:13.2g}"
        )
        emit(f"flight_controller_step_us_{name.replace(' ', '_')}", us_on)
    print(
        f"(µs per step, medians of {args.repeat} interleaved replays; load {os.getloadavg()[0]:.2f})"
    )


if __name__ == "__main__":
    main()
